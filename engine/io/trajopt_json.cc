#include "engine/io/trajopt_json.h"

#include <algorithm>
#include <cmath>
#include <initializer_list>
#include <vector>

#include <fmt/format.h>
#include <fmt/ranges.h>
#include <nlohmann/json.hpp>

#include "engine/io/text_file.h"

namespace trajopt::io {
namespace {

using nlohmann::json;

constexpr char kParseError[] = "TRAJOPT_JSON_PARSE_ERROR";
constexpr char kInvalidField[] = "TRAJOPT_JSON_INVALID_FIELD";
constexpr char kUnsupported[] = "TRAJOPT_JSON_UNSUPPORTED";

// A JSON value with its path from the root, for errors that say where.
class Field {
 public:
  Field(const json* value, std::string path, std::string_view source)
      : value_(value), path_(std::move(path)), source_(source) {}

  bool present() const { return value_ != nullptr && !value_->is_null(); }
  const json& value() const { return *value_; }
  const std::string& path() const { return path_; }

  Status Error(std::string_view what, std::string_view reason = kInvalidField) const {
    return InvalidArgument(reason, fmt::format("{}: {}: {}", source_, path_, what));
  }
  Status Unsupported(std::string_view what) const { return Error(what, kUnsupported); }

  Field Child(std::string_view key) const {
    std::string path = path_.empty() ? std::string(key) : fmt::format("{}.{}", path_, key);
    const json* child = nullptr;
    if (value_ != nullptr && value_->is_object()) {
      auto it = value_->find(key);
      if (it != value_->end()) child = &*it;
    }
    return Field(child, std::move(path), source_);
  }
  Field Element(size_t i) const {
    return Field(&(*value_)[i], fmt::format("{}[{}]", path_, i), source_);
  }

  StatusOr<Field> Required(std::string_view key) const {
    Field child = Child(key);
    if (!child.present()) return child.Error("missing");
    return child;
  }

  // Rejects every key outside `known`, naming the unknown ones.
  Status CheckKeys(std::initializer_list<std::string_view> known) const {
    if (!present() || !value_->is_object()) return Error("expected an object");
    std::vector<std::string> unknown;
    for (const auto& [key, value] : value_->items()) {
      if (std::find(known.begin(), known.end(), key) == known.end()) unknown.push_back(key);
    }
    if (unknown.empty()) return Status();
    if (unknown.size() == 1) return Child(unknown[0]).Error("unknown field");
    return Error(fmt::format("unknown fields '{}'", fmt::join(unknown, "', '")));
  }

  StatusOr<size_t> ArraySize() const {
    if (!present() || !value_->is_array()) return Error("expected an array");
    return value_->size();
  }
  StatusOr<double> Number() const {
    if (!present() || !value_->is_number() || !std::isfinite(value_->get<double>())) {
      return Error("expected a finite number");
    }
    return value_->get<double>();
  }
  StatusOr<int> Integer() const {
    if (!present() || !value_->is_number_integer()) return Error("expected an integer");
    return value_->get<int>();
  }
  StatusOr<bool> Bool() const {
    if (!present() || !value_->is_boolean()) return Error("expected true or false");
    return value_->get<bool>();
  }
  StatusOr<std::string> String() const {
    if (!present() || !value_->is_string()) return Error("expected a string");
    return value_->get<std::string>();
  }
  StatusOr<Eigen::VectorXd> Vector() const {
    TRAJOPT_ASSIGN_OR_RETURN(size_t size, ArraySize());
    Eigen::VectorXd values(size);
    for (size_t i = 0; i < size; ++i) {
      TRAJOPT_ASSIGN_OR_RETURN(values[i], Element(i).Number());
    }
    return values;
  }
  StatusOr<Eigen::VectorXd> Vector(int expected) const {
    auto values = Vector();
    if (!values.ok() || values->size() != expected) {
      return Error(fmt::format("expected {} numbers", expected));
    }
    return values;
  }

 private:
  const json* value_;
  std::string path_;
  std::string_view source_;
};

// A coefficient given once, or per DOF / per step with equal values (the
// PlanRequest has one per term). `sizes` are the accepted lengths.
StatusOr<double> UniformValue(const Field& field, std::initializer_list<int> sizes) {
  TRAJOPT_ASSIGN_OR_RETURN(Eigen::VectorXd values, field.Vector());
  const bool size_ok = std::find(sizes.begin(), sizes.end(), values.size()) != sizes.end();
  if (!size_ok || values.size() == 0) {
    std::vector<int> expected(sizes);
    return field.Error(fmt::format("expected {} numbers", fmt::join(expected, " or ")));
  }
  if ((values.array() != values[0]).any()) {
    return field.Unsupported("values must all be equal (one coefficient per term)");
  }
  return values[0];
}

// first_step / last_step / timestep / gap: only the values that make a
// term act on the whole trajectory (or the goal on the last step) are
// expressible.
Status RequireDefault(const Field& params, std::string_view key, int expected,
                      std::string_view meaning) {
  Field field = params.Child(key);
  if (!field.present()) return Status();
  TRAJOPT_ASSIGN_OR_RETURN(int value, field.Integer());
  if (value != expected) {
    return field.Unsupported(
        fmt::format("{} given; only {} ({}) is supported", value, expected, meaning));
  }
  return Status();
}

class Importer {
 public:
  Importer(std::string_view source, const kinematics::RobotModel& model,
           const TrajOptJsonOptions& options)
      : source_(source), model_(model), options_(options) {}

  StatusOr<planning::PlanRequest> Import(const json& root_value) {
    Field root(&root_value, "", source_);
    TRAJOPT_RETURN_IF_ERROR(root.CheckKeys({"basic_info", "costs", "constraints", "init_info"}));
    TRAJOPT_RETURN_IF_ERROR(BasicInfo(root));
    request_.joint_velocity_coeff = 0;
    request_.collision.enabled = false;
    for (const auto& [section, is_constraint] :
         {std::pair{"costs", false}, std::pair{"constraints", true}}) {
      Field terms = root.Child(section);
      if (!terms.present()) continue;
      TRAJOPT_ASSIGN_OR_RETURN(size_t count, terms.ArraySize());
      for (size_t i = 0; i < count; ++i) {
        TRAJOPT_RETURN_IF_ERROR(Term(terms.Element(i), is_constraint));
      }
    }
    if (!has_goal_) {
      return root.Child("constraints")
          .Error("no goal: give a joint, joint_pos or pose constraint at the last step");
    }
    TRAJOPT_RETURN_IF_ERROR(InitInfo(root.Child("init_info")));
    return std::move(request_);
  }

 private:
  Status BasicInfo(const Field& root) {
    TRAJOPT_ASSIGN_OR_RETURN(Field info, root.Required("basic_info"));
    TRAJOPT_RETURN_IF_ERROR(
        info.CheckKeys({"n_steps", "manip", "start_fixed", "robot", "dofs_fixed"}));
    if (Field start_fixed = info.Child("start_fixed"); start_fixed.present()) {
      TRAJOPT_ASSIGN_OR_RETURN(bool fixed, start_fixed.Bool());
      if (!fixed) {
        return start_fixed.Unsupported("false is not supported (the start is always fixed)");
      }
    }
    TRAJOPT_ASSIGN_OR_RETURN(Field n_steps, info.Required("n_steps"));
    TRAJOPT_ASSIGN_OR_RETURN(request_.num_steps, n_steps.Integer());
    // Refused before any per-step work: a longer trajectory would be
    // interpolated, written and read again before the plan's check refused it.
    if (request_.num_steps < 2 || request_.num_steps > planning::kMaxNumSteps) {
      return n_steps.Unsupported(
          fmt::format("{} steps; a trajectory has from 2 (start and goal) to {}",
                      request_.num_steps, planning::kMaxNumSteps));
    }
    TRAJOPT_ASSIGN_OR_RETURN(Field manip, info.Required("manip"));
    TRAJOPT_ASSIGN_OR_RETURN(std::string manip_name, manip.String());
    request_.group = options_.group.empty() ? manip_name : options_.group;
    const kinematics::Group* group = model_.FindGroup(request_.group);
    if (group == nullptr) {
      return manip.Error(
          fmt::format("robot '{}' has no group '{}'", model_.name(), request_.group));
    }
    group_ = group;
    dofs_ = static_cast<int>(group->dofs.size());
    if (Field robot = info.Child("robot"); robot.present()) {
      TRAJOPT_ASSIGN_OR_RETURN(std::string name, robot.String());
      if (name != model_.name()) {
        return robot.Error(
            fmt::format("'{}' given, but the loaded robot is '{}'", name, model_.name()));
      }
    }
    if (Field dofs_fixed = info.Child("dofs_fixed"); dofs_fixed.present()) {
      return dofs_fixed.Unsupported("not supported (plan a smaller group instead)");
    }
    return Status();
  }

  Status Term(const Field& term, bool is_constraint) {
    TRAJOPT_RETURN_IF_ERROR(term.CheckKeys({"type", "name", "params"}));
    TRAJOPT_ASSIGN_OR_RETURN(Field type_field, term.Required("type"));
    TRAJOPT_ASSIGN_OR_RETURN(std::string type, type_field.String());
    if (Field name = term.Child("name"); name.present()) {
      TRAJOPT_RETURN_IF_ERROR(name.String().status());
    }
    TRAJOPT_ASSIGN_OR_RETURN(Field params, term.Required("params"));
    const std::string where = fmt::format("a {} {}", type, is_constraint ? "constraint" : "cost");
    if (type == "joint_vel") {
      if (is_constraint)
        return type_field.Unsupported(where + " is not supported (use joint_vel_limits)");
      return JointVelocity(params);
    }
    if (type == "collision") return Collision(params);
    if (type == "joint" || type == "joint_pos" || type == "pose") {
      if (!is_constraint) {
        return type_field.Unsupported(
            where + " (a soft goal) is not supported; give the goal as a constraint");
      }
      return type == "pose" ? PoseGoal(params) : JointGoal(params, type == "joint_pos");
    }
    if (type == "joint_vel_limits" || type == "cart_vel") {
      if (!is_constraint)
        return type_field.Unsupported(where + " is not supported (it is a constraint)");
      return type == "cart_vel" ? CartesianVelocity(params) : JointVelocityLimits(params);
    }
    return type_field.Unsupported(fmt::format("unsupported term type '{}'", type));
  }

  Status JointVelocity(const Field& params) {
    TRAJOPT_RETURN_IF_ERROR(params.CheckKeys({"coeffs"}));
    if (has_joint_vel_) return params.Error("joint_vel given twice");
    has_joint_vel_ = true;
    TRAJOPT_ASSIGN_OR_RETURN(Field coeffs, params.Required("coeffs"));
    TRAJOPT_ASSIGN_OR_RETURN(request_.joint_velocity_coeff, UniformValue(coeffs, {1, dofs_}));
    return Status();
  }

  Status Collision(const Field& params) {
    TRAJOPT_RETURN_IF_ERROR(
        params.CheckKeys({"coeffs", "dist_pen", "continuous", "first_step", "last_step", "gap"}));
    if (request_.collision.enabled) return params.Error("collision given twice");
    planning::CollisionOptions& collision = request_.collision;
    collision.enabled = true;
    TRAJOPT_ASSIGN_OR_RETURN(Field coeffs, params.Required("coeffs"));
    TRAJOPT_ASSIGN_OR_RETURN(collision.coeff, UniformValue(coeffs, {1, request_.num_steps}));
    TRAJOPT_ASSIGN_OR_RETURN(Field dist_pen, params.Required("dist_pen"));
    TRAJOPT_ASSIGN_OR_RETURN(collision.safety_margin_m,
                             UniformValue(dist_pen, {1, request_.num_steps}));
    collision.continuous = true;  // the original's default
    if (Field continuous = params.Child("continuous"); continuous.present()) {
      TRAJOPT_ASSIGN_OR_RETURN(collision.continuous, continuous.Bool());
    }
    TRAJOPT_RETURN_IF_ERROR(RequireDefault(params, "first_step", 0, "the first step"));
    TRAJOPT_RETURN_IF_ERROR(
        RequireDefault(params, "last_step", request_.num_steps - 1, "the last step"));
    TRAJOPT_RETURN_IF_ERROR(RequireDefault(params, "gap", 1, "every step"));
    return Status();
  }

  Status SetGoal(const Field& params, planning::Goal goal) {
    if (has_goal_) return params.Error("a second goal term; only one goal is supported");
    has_goal_ = true;
    request_.goal = std::move(goal);
    return RequireDefault(params, "timestep", request_.num_steps - 1, "the last step");
  }

  Status JointGoal(const Field& params, bool with_coeffs) {
    if (with_coeffs) {
      TRAJOPT_RETURN_IF_ERROR(params.CheckKeys({"vals", "coeffs", "timestep"}));
    } else {
      TRAJOPT_RETURN_IF_ERROR(params.CheckKeys({"vals", "timestep"}));
    }
    TRAJOPT_ASSIGN_OR_RETURN(Field vals, params.Required("vals"));
    TRAJOPT_ASSIGN_OR_RETURN(Eigen::VectorXd positions, vals.Vector(dofs_));
    // For an equality constraint the coefficients scale the penalty, not the
    // solution: the goal is met to 1e-3 rad either way. They must be sane.
    if (Field coeffs = params.Child("coeffs"); coeffs.present()) {
      TRAJOPT_ASSIGN_OR_RETURN(Eigen::VectorXd c, coeffs.Vector());
      if ((c.size() != 1 && c.size() != dofs_) || (c.array() <= 0).any()) {
        return coeffs.Error(fmt::format("expected 1 or {} positive numbers", dofs_));
      }
    }
    return SetGoal(params, planning::JointGoal{positions});
  }

  Status PoseGoal(const Field& params) {
    TRAJOPT_RETURN_IF_ERROR(
        params.CheckKeys({"xyz", "wxyz", "link", "pos_coeffs", "rot_coeffs", "timestep"}));
    planning::PoseGoal goal;
    TRAJOPT_ASSIGN_OR_RETURN(Field link, params.Required("link"));
    TRAJOPT_ASSIGN_OR_RETURN(goal.link, link.String());
    if (!model_.FindLink(goal.link)) {
      return link.Error(fmt::format("robot '{}' has no link '{}'", model_.name(), goal.link));
    }
    TRAJOPT_ASSIGN_OR_RETURN(Field xyz, params.Required("xyz"));
    TRAJOPT_ASSIGN_OR_RETURN(Eigen::VectorXd p, xyz.Vector(3));
    TRAJOPT_ASSIGN_OR_RETURN(Field wxyz, params.Required("wxyz"));
    TRAJOPT_ASSIGN_OR_RETURN(Eigen::VectorXd q, wxyz.Vector(4));
    if (std::abs(q.norm() - 1.0) > 1e-3) {
      return wxyz.Error(fmt::format("quaternion norm is {}, expected 1", q.norm()));
    }
    goal.X_WT.linear() = Eigen::Quaterniond(q[0], q[1], q[2], q[3]).normalized().toRotationMatrix();
    goal.X_WT.translation() = p;
    for (const auto& [key, weights] : {std::pair{"pos_coeffs", &goal.position_weights},
                                       std::pair{"rot_coeffs", &goal.rotation_weights}}) {
      Field field = params.Child(key);
      if (!field.present()) continue;
      TRAJOPT_ASSIGN_OR_RETURN(Eigen::VectorXd w, field.Vector(3));
      if ((w.array() < 0).any()) return field.Error("weights must be >= 0");
      *weights = w;
    }
    return SetGoal(params, goal);
  }

  Status JointVelocityLimits(const Field& params) {
    TRAJOPT_RETURN_IF_ERROR(params.CheckKeys({"vals", "first_step", "last_step"}));
    if (request_.max_step_time_s > 0) return params.Error("joint_vel_limits given twice");
    TRAJOPT_ASSIGN_OR_RETURN(Field vals, params.Required("vals"));
    TRAJOPT_ASSIGN_OR_RETURN(Eigen::VectorXd steps, vals.Vector(dofs_));
    // PlanRequest caps |q(t+1) - q(t)| at velocity_limit * max_step_time_s,
    // so the file's caps must be one step time times the URDF limits.
    double step_time = 0;
    for (int i = 0; i < dofs_; ++i) {
      const double limit = model_.velocity_limits()[group_->dofs[i]];
      if (!(steps[i] > 0)) return vals.Error("caps must be positive");
      if (!std::isfinite(limit)) {
        return vals.Unsupported(fmt::format("joint '{}' has no URDF velocity limit to scale",
                                            model_.dof_name(group_->dofs[i])));
      }
      const double t = steps[i] / limit;
      if (i == 0) {
        step_time = t;
      } else if (std::abs(t - step_time) > 1e-6 * step_time) {
        return vals.Unsupported(
            "caps must be proportional to the URDF velocity limits (one step time for all joints)");
      }
    }
    request_.max_step_time_s = step_time;
    TRAJOPT_RETURN_IF_ERROR(RequireDefault(params, "first_step", 0, "the first step"));
    return RequireDefault(params, "last_step", request_.num_steps - 1, "the last step");
  }

  Status CartesianVelocity(const Field& params) {
    TRAJOPT_RETURN_IF_ERROR(
        params.CheckKeys({"link", "max_displacement", "first_step", "last_step"}));
    planning::CartesianVelocityLimit limit;
    TRAJOPT_ASSIGN_OR_RETURN(Field link, params.Required("link"));
    TRAJOPT_ASSIGN_OR_RETURN(limit.link, link.String());
    if (!model_.FindLink(limit.link)) {
      return link.Error(fmt::format("robot '{}' has no link '{}'", model_.name(), limit.link));
    }
    TRAJOPT_ASSIGN_OR_RETURN(Field max_displacement, params.Required("max_displacement"));
    TRAJOPT_ASSIGN_OR_RETURN(limit.max_step_m, max_displacement.Number());
    if (limit.max_step_m <= 0) return max_displacement.Error("must be positive");
    TRAJOPT_RETURN_IF_ERROR(RequireDefault(params, "first_step", 0, "the first step"));
    TRAJOPT_RETURN_IF_ERROR(
        RequireDefault(params, "last_step", request_.num_steps - 1, "the last step"));
    request_.cartesian_velocity_limits.push_back(std::move(limit));
    return Status();
  }

  StatusOr<Eigen::VectorXd> StartFromOptions(const Field& type) const {
    if (!options_.start) {
      return type.Error(
          "the start configuration is not in the file; pass it (TrajOptJsonOptions::start)");
    }
    if (options_.start->size() != dofs_) {
      return type.Error(fmt::format("the start passed has {} values; group '{}' has {} DOFs",
                                    options_.start->size(), request_.group, dofs_));
    }
    return *options_.start;
  }

  Status InitInfo(const Field& init) {
    std::string type = "stationary";  // the original's default when init_info is absent
    Field type_field = init.Child("type");
    if (init.present()) {
      TRAJOPT_RETURN_IF_ERROR(init.CheckKeys({"type", "data", "endpoint"}));
      TRAJOPT_ASSIGN_OR_RETURN(type_field, init.Required("type"));
      TRAJOPT_ASSIGN_OR_RETURN(type, type_field.String());
    }
    const int steps = request_.num_steps;
    const auto reject_key = [&init](std::string_view key, std::string_view for_type) -> Status {
      if (Field field = init.Child(key); field.present()) {
        return field.Error(fmt::format("not used by init type '{}'", for_type));
      }
      return Status();
    };
    if (type == "given_traj") {
      TRAJOPT_RETURN_IF_ERROR(reject_key("endpoint", type));
      TRAJOPT_ASSIGN_OR_RETURN(Field data, init.Required("data"));
      TRAJOPT_ASSIGN_OR_RETURN(size_t rows, data.ArraySize());
      if (static_cast<int>(rows) != steps) {
        return data.Error(fmt::format("{} rows for n_steps {}", rows, steps));
      }
      request_.initial_trajectory.resize(steps, dofs_);
      for (int t = 0; t < steps; ++t) {
        TRAJOPT_ASSIGN_OR_RETURN(Eigen::VectorXd row, data.Element(t).Vector(dofs_));
        request_.initial_trajectory.row(t) = row.transpose();
      }
      request_.init = planning::InitKind::kGiven;
      request_.start = request_.initial_trajectory.row(0).transpose();
      return Status();
    }
    if (type == "stationary") {
      TRAJOPT_RETURN_IF_ERROR(reject_key("data", type));
      TRAJOPT_RETURN_IF_ERROR(reject_key("endpoint", type));
      TRAJOPT_ASSIGN_OR_RETURN(request_.start, StartFromOptions(type_field));
      request_.init = planning::InitKind::kStationary;
      return Status();
    }
    if (type == "straight_line") {
      TRAJOPT_RETURN_IF_ERROR(reject_key("data", type));
      TRAJOPT_ASSIGN_OR_RETURN(Field endpoint_field, init.Required("endpoint"));
      TRAJOPT_ASSIGN_OR_RETURN(Eigen::VectorXd endpoint, endpoint_field.Vector(dofs_));
      TRAJOPT_ASSIGN_OR_RETURN(request_.start, StartFromOptions(type_field));
      const auto* joint_goal = std::get_if<planning::JointGoal>(&request_.goal);
      if (joint_goal != nullptr && joint_goal->positions == endpoint) {
        request_.init = planning::InitKind::kStraightLine;
        return Status();
      }
      // A line to somewhere other than the joint goal is a given trajectory.
      request_.init = planning::InitKind::kGiven;
      request_.initial_trajectory.resize(steps, dofs_);
      for (int t = 0; t < steps; ++t) {
        const double s = static_cast<double>(t) / (steps - 1);
        request_.initial_trajectory.row(t) = ((1 - s) * request_.start + s * endpoint).transpose();
      }
      return Status();
    }
    return type_field.Unsupported(
        fmt::format("unsupported init type '{}' (stationary, straight_line, given_traj)", type));
  }

  std::string_view source_;
  const kinematics::RobotModel& model_;
  const TrajOptJsonOptions& options_;
  planning::PlanRequest request_;
  const kinematics::Group* group_ = nullptr;
  int dofs_ = 0;
  bool has_goal_ = false;
  bool has_joint_vel_ = false;
};

json VectorJson(const Eigen::VectorXd& v) {
  return json(std::vector<double>(v.data(), v.data() + v.size()));
}

Status ExportUnsupported(std::string_view field, std::string_view why) {
  return InvalidArgument(
      kUnsupported, fmt::format("PlanRequest.{}: {} has no TrajOpt JSON counterpart", field, why));
}

}  // namespace

StatusOr<planning::PlanRequest> ParseTrajOptJson(std::string_view text, std::string_view source,
                                                 const kinematics::RobotModel& model,
                                                 const TrajOptJsonOptions& options) {
  json root;
  try {
    root = json::parse(text);
  } catch (const json::exception& e) {
    return InvalidArgument(kParseError, fmt::format("{}: {}", source, e.what()));
  }
  return Importer(source, model, options).Import(root);
}

StatusOr<planning::PlanRequest> LoadTrajOptJson(const std::string& path,
                                                const kinematics::RobotModel& model,
                                                const TrajOptJsonOptions& options) {
  TRAJOPT_ASSIGN_OR_RETURN(std::string text, ReadTextFile(path));
  return ParseTrajOptJson(text, FileName(path), model, options);
}

StatusOr<std::string> ToTrajOptJson(const planning::PlanRequest& request,
                                    const kinematics::RobotModel& model) {
  const kinematics::Group* group = model.FindGroup(request.group);
  if (group == nullptr) {
    return InvalidArgument(
        kInvalidField, fmt::format("PlanRequest.group: robot '{}' has no group '{}'", model.name(),
                                   request.group));
  }
  const planning::CollisionOptions defaults;
  if (!request.orientation_constraints.empty()) {
    return ExportUnsupported("orientation_constraints", "an orientation constraint");
  }
  if (request.joint_acceleration_coeff != 0) {
    return ExportUnsupported("joint_acceleration_coeff", "a joint acceleration cost");
  }
  if (request.init == planning::InitKind::kMultiInit) {
    return ExportUnsupported("init", "multi-init");
  }
  if (request.collision.enabled) {
    if (!request.collision.self_collision) {
      return ExportUnsupported("collision.self_collision", "turning self-collision off");
    }
    if (!request.collision.link_safety_margins_m.empty()) {
      return ExportUnsupported("collision.link_safety_margins_m", "a per-link margin");
    }
    if (request.collision.check_distance_m != defaults.check_distance_m) {
      return ExportUnsupported("collision.check_distance_m", "a non-default check distance");
    }
  }
  if (request.fixed_positions.size() > 0) {
    if (request.fixed_positions.size() != model.num_dofs()) {
      return InvalidArgument(kInvalidField,
                             fmt::format("PlanRequest.fixed_positions: {} values for {} DOFs",
                                         request.fixed_positions.size(), model.num_dofs()));
    }
    for (int dof = 0; dof < model.num_dofs(); ++dof) {
      const bool in_group =
          std::find(group->dofs.begin(), group->dofs.end(), dof) != group->dofs.end();
      if (!in_group && request.fixed_positions[dof] != model.default_configuration()[dof]) {
        return ExportUnsupported(
            fmt::format("fixed_positions[{}]", dof),
            fmt::format("holding '{}' off the model default", model.dof_name(dof)));
      }
    }
  }

  json root;
  root["basic_info"] = {
      {"n_steps", request.num_steps}, {"manip", request.group}, {"start_fixed", true}};
  json costs = json::array();
  json constraints = json::array();
  if (request.joint_velocity_coeff != 0) {
    costs.push_back({{"type", "joint_vel"},
                     {"name", "joint_vel"},
                     {"params", {{"coeffs", {request.joint_velocity_coeff}}}}});
  }
  if (request.collision.enabled) {
    costs.push_back({{"type", "collision"},
                     {"name", "collision"},
                     {"params",
                      {{"continuous", request.collision.continuous},
                       {"coeffs", {request.collision.coeff}},
                       {"dist_pen", {request.collision.safety_margin_m}}}}});
  }
  if (const auto* joint = std::get_if<planning::JointGoal>(&request.goal)) {
    constraints.push_back({{"type", "joint"},
                           {"name", "goal"},
                           {"params", {{"vals", VectorJson(joint->positions)}}}});
  } else {
    const auto& pose = std::get<planning::PoseGoal>(request.goal);
    const Eigen::Quaterniond q(pose.X_WT.rotation());
    constraints.push_back({{"type", "pose"},
                           {"name", "goal"},
                           {"params",
                            {{"link", pose.link},
                             {"xyz", VectorJson(pose.X_WT.translation())},
                             {"wxyz", {q.w(), q.x(), q.y(), q.z()}},
                             {"pos_coeffs", VectorJson(pose.position_weights)},
                             {"rot_coeffs", VectorJson(pose.rotation_weights)}}}});
  }
  if (request.max_step_time_s > 0) {
    Eigen::VectorXd caps(group->dofs.size());
    for (size_t i = 0; i < group->dofs.size(); ++i) {
      const double limit = model.velocity_limits()[group->dofs[i]];
      if (!std::isfinite(limit)) {
        return ExportUnsupported("max_step_time_s",
                                 fmt::format("a step cap for '{}' (no URDF velocity limit)",
                                             model.dof_name(group->dofs[i])));
      }
      caps[i] = limit * request.max_step_time_s;
    }
    constraints.push_back({{"type", "joint_vel_limits"},
                           {"name", "joint_vel_limits"},
                           {"params", {{"vals", VectorJson(caps)}}}});
  }
  for (const planning::CartesianVelocityLimit& limit : request.cartesian_velocity_limits) {
    constraints.push_back(
        {{"type", "cart_vel"},
         {"name", "cart_vel_" + limit.link},
         {"params", {{"link", limit.link}, {"max_displacement", limit.max_step_m}}}});
  }
  root["costs"] = std::move(costs);
  root["constraints"] = std::move(constraints);

  json init;
  switch (request.init) {
    case planning::InitKind::kStationary:
      init["type"] = "stationary";
      break;
    case planning::InitKind::kStraightLine: {
      const auto* joint = std::get_if<planning::JointGoal>(&request.goal);
      if (joint == nullptr) return ExportUnsupported("init", "a straight line to a pose goal");
      init = {{"type", "straight_line"}, {"endpoint", VectorJson(joint->positions)}};
      break;
    }
    case planning::InitKind::kGiven: {
      if (request.initial_trajectory.rows() == 0 ||
          request.initial_trajectory.row(0).transpose() != request.start) {
        // The file's start is the first row of the given trajectory.
        return ExportUnsupported("start", "a start other than initial_trajectory's first row");
      }
      json data = json::array();
      for (int t = 0; t < request.initial_trajectory.rows(); ++t) {
        data.push_back(VectorJson(request.initial_trajectory.row(t).transpose()));
      }
      init = {{"type", "given_traj"}, {"data", std::move(data)}};
      break;
    }
    case planning::InitKind::kMultiInit:
      break;  // rejected above
  }
  root["init_info"] = std::move(init);
  return root.dump(2);
}

}  // namespace trajopt::io
