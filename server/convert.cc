#include "server/convert.h"

#include <fmt/format.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <map>
#include <set>
#include <string>
#include <tuple>
#include <vector>

#include "engine/common/convex_hull.h"
#include "engine/io/trajopt_json.h"
#include "server/status_mapping.h"

namespace trajopt::server {
namespace {

using google::protobuf::RepeatedField;

std::string Field(std::string_view parent, std::string_view child) {
  return parent.empty() ? std::string(child) : fmt::format("{}.{}", parent, child);
}

std::string Indexed(std::string_view parent, int i) { return fmt::format("{}[{}]", parent, i); }

Status CheckFinite(double value, std::string_view field) {
  if (std::isfinite(value)) return absl::OkStatus();
  return InvalidField(field, "NON_FINITE_VALUE",
                      fmt::format("{} = {}; must be finite", field, value));
}

StatusOr<Eigen::Vector3d> VectorFromProto(const v1::Vector3& v, std::string_view field) {
  TRAJOPT_RETURN_IF_ERROR(CheckFinite(v.x(), Field(field, "x")));
  TRAJOPT_RETURN_IF_ERROR(CheckFinite(v.y(), Field(field, "y")));
  TRAJOPT_RETURN_IF_ERROR(CheckFinite(v.z(), Field(field, "z")));
  return Eigen::Vector3d(v.x(), v.y(), v.z());
}

// Unset weight vectors mean "all ones" (the engine's default).
StatusOr<Eigen::Vector3d> WeightsFromProto(bool has, const v1::Vector3& v, std::string_view field) {
  if (!has) return Eigen::Vector3d::Ones().eval();
  return VectorFromProto(v, field);
}

StatusOr<Eigen::Quaterniond> QuaternionFromProto(const v1::Quaternion& q, std::string_view field) {
  TRAJOPT_RETURN_IF_ERROR(CheckFinite(q.x(), Field(field, "x")));
  TRAJOPT_RETURN_IF_ERROR(CheckFinite(q.y(), Field(field, "y")));
  TRAJOPT_RETURN_IF_ERROR(CheckFinite(q.z(), Field(field, "z")));
  TRAJOPT_RETURN_IF_ERROR(CheckFinite(q.w(), Field(field, "w")));
  Eigen::Quaterniond quat(q.w(), q.x(), q.y(), q.z());
  // stableNorm: the plain norm of (1e300, 0, 0, 0) overflows to infinity and
  // would "normalize" it to zero.
  const double norm = quat.coeffs().stableNorm();
  if (norm == 0.0) return Eigen::Quaterniond::Identity();
  quat.coeffs() /= norm;
  return quat;
}

StatusOr<std::vector<Eigen::Vector3d>> PointsFromProto(const RepeatedField<double>& coords,
                                                       std::string_view field) {
  if (coords.size() % 3 != 0) {
    return InvalidField(
        field, "INVALID_MESH",
        fmt::format("{} has {} values; expected x y z per vertex", field, coords.size()));
  }
  std::vector<Eigen::Vector3d> points;
  points.reserve(coords.size() / 3);
  for (int i = 0; i < coords.size(); ++i) {
    TRAJOPT_RETURN_IF_ERROR(CheckFinite(coords[i], Indexed(field, i)));
  }
  for (int i = 0; i + 2 < coords.size(); i += 3) {
    points.emplace_back(coords[i], coords[i + 1], coords[i + 2]);
  }
  return points;
}

StatusOr<Shape> ShapeFromProto(const v1::SceneObject& object, std::string_view field) {
  switch (object.shape_case()) {
    case v1::SceneObject::kBox: {
      TRAJOPT_ASSIGN_OR_RETURN(Eigen::Vector3d size,
                               VectorFromProto(object.box().size_m(), Field(field, "box.size_m")));
      return Shape(Box{size});
    }
    case v1::SceneObject::kSphere:
      TRAJOPT_RETURN_IF_ERROR(
          CheckFinite(object.sphere().radius_m(), Field(field, "sphere.radius_m")));
      return Shape(Sphere{object.sphere().radius_m()});
    case v1::SceneObject::kCylinder:
      TRAJOPT_RETURN_IF_ERROR(
          CheckFinite(object.cylinder().radius_m(), Field(field, "cylinder.radius_m")));
      TRAJOPT_RETURN_IF_ERROR(
          CheckFinite(object.cylinder().length_m(), Field(field, "cylinder.length_m")));
      return Shape(Cylinder{object.cylinder().radius_m(), object.cylinder().length_m()});
    case v1::SceneObject::kCapsule:
      TRAJOPT_RETURN_IF_ERROR(
          CheckFinite(object.capsule().radius_m(), Field(field, "capsule.radius_m")));
      TRAJOPT_RETURN_IF_ERROR(
          CheckFinite(object.capsule().length_m(), Field(field, "capsule.length_m")));
      return Shape(Capsule{object.capsule().radius_m(), object.capsule().length_m()});
    case v1::SceneObject::kConvexMesh: {
      const std::string f = Field(field, "convex_mesh.vertices_m");
      TRAJOPT_ASSIGN_OR_RETURN(auto points, PointsFromProto(object.convex_mesh().vertices_m(), f));
      auto hull = ComputeConvexHull(points, 0, f);
      if (!hull.ok()) return WithField(hull.status(), f);
      return Shape(ConvexMesh{std::make_shared<const ConvexHull>(*std::move(hull))});
    }
    case v1::SceneObject::kTriangleMesh: {
      const v1::TriangleMesh& wire = object.triangle_mesh();
      const std::string f = Field(field, "triangle_mesh.vertices_m");
      auto mesh = std::make_shared<TriangleMesh>();
      TRAJOPT_ASSIGN_OR_RETURN(mesh->vertices, PointsFromProto(wire.vertices_m(), f));
      const std::string fi = Field(field, "triangle_mesh.triangle_vertex_indices");
      const auto& indices = wire.triangle_vertex_indices();
      if (indices.empty() || indices.size() % 3 != 0) {
        return InvalidField(fi, "INVALID_MESH",
                            fmt::format("{} has {} values; expected 3 per triangle, at least one "
                                        "triangle",
                                        fi, indices.size()));
      }
      for (int i = 0; i < indices.size(); ++i) {
        if (indices[i] >= mesh->vertices.size()) {
          return InvalidField(fi, "INVALID_MESH",
                              fmt::format("{}[{}] = {}; the mesh has {} vertices", fi, i,
                                          indices[i], mesh->vertices.size()));
        }
      }
      for (int i = 0; i + 2 < indices.size(); i += 3) {
        mesh->triangles.push_back({static_cast<int>(indices[i]), static_cast<int>(indices[i + 1]),
                                   static_cast<int>(indices[i + 2])});
      }
      auto hull = ComputeConvexHull(mesh->vertices, 0, f);
      if (!hull.ok()) return WithField(hull.status(), f);
      return Shape(Mesh{std::move(mesh), std::make_shared<const ConvexHull>(*std::move(hull)),
                        std::string(field)});
    }
    case v1::SceneObject::SHAPE_NOT_SET:
      break;
  }
  return InvalidField(field, "MISSING_SHAPE", fmt::format("{}: no shape set", field));
}

// A joint the URDF declares fixed has one position: 0, its child where the
// URDF's origin puts it. (MoveIt requests may list such joints, e.g. the
// Panda's fingers.)
constexpr double kFixedJointPosition = 0.0;
constexpr double kFixedJointTolerance = 1e-9;

bool IsUrdfFixedJoint(const kinematics::RobotModel& model, std::string_view name) {
  for (const kinematics::Joint& joint : model.joints()) {
    if (joint.name == name) return joint.type == kinematics::JointType::kFixed && !joint.is_virtual;
  }
  return false;
}

Status CheckFinitePositions(const v1::JointState& state, std::string_view positions_field) {
  for (int i = 0; i < state.positions_size(); ++i) {
    TRAJOPT_RETURN_IF_ERROR(CheckFinite(state.positions(i), Indexed(positions_field, i)));
  }
  return absl::OkStatus();
}

// Writes the positions `state` names onto `values` (one per DOF of `dofs`, in
// that order) and returns which slots it named; the others keep their
// values. Positions need names here.
StatusOr<std::vector<bool>> AssignNamedJoints(const v1::JointState& state,
                                              const std::vector<int>& dofs,
                                              const kinematics::RobotModel& model,
                                              std::string_view what, std::string_view names_field,
                                              std::string_view positions_field,
                                              Eigen::VectorXd* values) {
  TRAJOPT_RETURN_IF_ERROR(CheckFinitePositions(state, positions_field));
  if (state.joint_names_size() != state.positions_size()) {
    return InvalidField(positions_field, "JOINT_COUNT_MISMATCH",
                        fmt::format("{} has {} values for {} joint names", positions_field,
                                    state.positions_size(), state.joint_names_size()));
  }
  std::map<std::string, int> slot;  // joint name -> index into dofs
  for (size_t i = 0; i < dofs.size(); ++i) slot[model.dof_name(dofs[i])] = static_cast<int>(i);
  std::vector<bool> named(dofs.size(), false);
  for (int i = 0; i < state.joint_names_size(); ++i) {
    const std::string& name = state.joint_names(i);
    auto it = slot.find(name);
    if (it == slot.end()) {
      return InvalidField(
          Indexed(names_field, i), "UNKNOWN_JOINT",
          fmt::format("{}[{}] = '{}' is not a joint of {}", names_field, i, name, what));
    }
    if (named[it->second]) {
      return InvalidField(Indexed(names_field, i), "DUPLICATE_JOINT",
                          fmt::format("{}[{}]: joint '{}' is listed twice", names_field, i, name));
    }
    named[it->second] = true;
    (*values)[it->second] = state.positions(i);
  }
  return named;
}

// Maps a JointState onto the DOFs `dofs` (in that order). Without names,
// positions are taken in order and must match in count.
StatusOr<Eigen::VectorXd> JointValues(const v1::JointState& state, const std::vector<int>& dofs,
                                      const kinematics::RobotModel& model, std::string_view what,
                                      std::string_view field) {
  const int n = static_cast<int>(dofs.size());
  const std::string positions_field = Field(field, "positions");
  Eigen::VectorXd values(n);
  if (state.joint_names().empty()) {
    TRAJOPT_RETURN_IF_ERROR(CheckFinitePositions(state, positions_field));
    if (state.positions_size() != n) {
      return InvalidField(positions_field, "JOINT_COUNT_MISMATCH",
                          fmt::format("{} has {} values; {} has {} joints", positions_field,
                                      state.positions_size(), what, n));
    }
    for (int i = 0; i < n; ++i) values[i] = state.positions(i);
    return values;
  }
  const std::string names_field = Field(field, "joint_names");
  TRAJOPT_ASSIGN_OR_RETURN(
      const std::vector<bool> named,
      AssignNamedJoints(state, dofs, model, what, names_field, positions_field, &values));
  for (int i = 0; i < n; ++i) {
    if (!named[i]) {
      return InvalidField(
          names_field, "MISSING_JOINT",
          fmt::format("{} lacks joint '{}' of {}", names_field, model.dof_name(dofs[i]), what));
    }
  }
  return values;
}

std::vector<int> AllDofs(const kinematics::RobotModel& model) {
  std::vector<int> dofs(model.num_dofs());
  for (int d = 0; d < model.num_dofs(); ++d) dofs[d] = d;
  return dofs;
}

// The longest Duration protobuf defines (10,000 years).
constexpr int64_t kMaxDurationSeconds = 315'576'000'000;

// A request's Duration in seconds: INVALID_DURATION unless it is a valid,
// non-negative google.protobuf.Duration.
StatusOr<double> Seconds(const google::protobuf::Duration& d, std::string_view field) {
  if (d.seconds() < 0 || d.seconds() > kMaxDurationSeconds || d.nanos() < 0 ||
      d.nanos() > 999'999'999) {
    return InvalidField(field, "INVALID_DURATION",
                        fmt::format("{} = {} s {} ns; must be a non-negative Duration (seconds in "
                                    "[0, {}], nanos in [0, 999999999])",
                                    field, d.seconds(), d.nanos(), kMaxDurationSeconds));
  }
  return d.seconds() + d.nanos() * 1e-9;
}

void SetDuration(std::chrono::nanoseconds t, google::protobuf::Duration* d) {
  d->set_seconds(t.count() / 1'000'000'000);
  d->set_nanos(static_cast<int>(t.count() % 1'000'000'000));
}

template <typename Rep, typename Period>
void SetDuration(std::chrono::duration<Rep, Period> t, google::protobuf::Duration* d) {
  SetDuration(std::chrono::duration_cast<std::chrono::nanoseconds>(t), d);
}

// Copies a wrapper double when set, checking it is finite.
Status SetIfPresent(bool has, const google::protobuf::DoubleValue& value, std::string_view field,
                    double* target) {
  if (!has) return absl::OkStatus();
  TRAJOPT_RETURN_IF_ERROR(CheckFinite(value.value(), field));
  *target = value.value();
  return absl::OkStatus();
}

Status ApplyScoOptions(const v1::ScoOptions& wire, sco::ScoOptions* sco) {
  if (wire.has_max_iterations()) sco->max_iterations = wire.max_iterations().value();
  if (wire.has_max_penalty_increases()) {
    sco->max_penalty_increases = wire.max_penalty_increases().value();
  }
  TRAJOPT_RETURN_IF_ERROR(
      SetIfPresent(wire.has_penalty_increase_factor(), wire.penalty_increase_factor(),
                   "sco.penalty_increase_factor", &sco->penalty_increase_factor));
  TRAJOPT_RETURN_IF_ERROR(
      SetIfPresent(wire.has_improve_ratio_threshold(), wire.improve_ratio_threshold(),
                   "sco.improve_ratio_threshold", &sco->improve_ratio_threshold));
  TRAJOPT_RETURN_IF_ERROR(SetIfPresent(wire.has_initial_trust_region(), wire.initial_trust_region(),
                                       "sco.initial_trust_region", &sco->initial_trust_region));
  TRAJOPT_RETURN_IF_ERROR(SetIfPresent(wire.has_min_trust_region(), wire.min_trust_region(),
                                       "sco.min_trust_region", &sco->min_trust_region));
  TRAJOPT_RETURN_IF_ERROR(SetIfPresent(wire.has_constraint_tolerance(), wire.constraint_tolerance(),
                                       "sco.constraint_tolerance", &sco->constraint_tolerance));
  TRAJOPT_RETURN_IF_ERROR(SetIfPresent(wire.has_initial_penalty(), wire.initial_penalty(),
                                       "sco.initial_penalty", &sco->initial_penalty));
  TRAJOPT_RETURN_IF_ERROR(SetIfPresent(wire.has_function_tolerance(), wire.function_tolerance(),
                                       "sco.function_tolerance", &sco->ftol));
  TRAJOPT_RETURN_IF_ERROR(SetIfPresent(wire.has_step_tolerance(), wire.step_tolerance(),
                                       "sco.step_tolerance", &sco->xtol));
  TRAJOPT_RETURN_IF_ERROR(SetIfPresent(wire.has_trust_expand(), wire.trust_expand(),
                                       "sco.trust_expand", &sco->trust_expand));
  TRAJOPT_RETURN_IF_ERROR(SetIfPresent(wire.has_trust_shrink(), wire.trust_shrink(),
                                       "sco.trust_shrink", &sco->trust_shrink));
  if (wire.has_time_limit()) {
    TRAJOPT_ASSIGN_OR_RETURN(const double seconds, Seconds(wire.time_limit(), "sco.time_limit"));
    sco->time_limit = std::chrono::milliseconds(std::llround(seconds * 1e3));
  }
  return absl::OkStatus();
}

// MoveIt's convention: a scaling factor of 0 (unset) means 1. Range checks
// are planning::ValidatePlanRequest's.
Status ApplyTimingOptions(const v1::TimingOptions& wire, const kinematics::Group& group,
                          const kinematics::RobotModel& model,
                          const Eigen::VectorXd& robot_max_acceleration,
                          planning::TimingRequest* timing) {
  for (const auto& [value, field, target] :
       {std::tuple{wire.max_velocity_scaling_factor(), "timing.max_velocity_scaling_factor",
                   &timing->velocity_scaling},
        std::tuple{wire.max_acceleration_scaling_factor(), "timing.max_acceleration_scaling_factor",
                   &timing->acceleration_scaling}}) {
    TRAJOPT_RETURN_IF_ERROR(CheckFinite(value, field));
    *target = value == 0 ? 1.0 : value;
  }
  // The request's limits, else the robot's, else the default.
  const int K = static_cast<int>(group.dofs.size());
  timing->max_acceleration = planning::GroupAccelerationLimits(robot_max_acceleration, group.dofs);
  for (const auto& [name, value] : wire.max_acceleration()) {
    const std::string field = fmt::format("timing.max_acceleration[{}]", name);
    TRAJOPT_RETURN_IF_ERROR(CheckFinite(value, field));
    int slot = -1;
    for (int k = 0; k < K; ++k) {
      if (model.dof_name(group.dofs[k]) == name) slot = k;
    }
    if (slot < 0) {
      return InvalidField(
          field, "UNKNOWN_JOINT",
          fmt::format("{}: '{}' is not a joint of group '{}'", field, name, group.name));
    }
    timing->max_acceleration(slot) = value;
  }
  if (wire.has_control_period()) {
    TRAJOPT_ASSIGN_OR_RETURN(timing->control_period_s,
                             Seconds(wire.control_period(), "timing.control_period"));
  }
  return absl::OkStatus();
}

Status ApplyCollisionOptions(const v1::CollisionOptions& wire, planning::CollisionOptions* c) {
  if (wire.has_enabled()) c->enabled = wire.enabled().value();
  if (wire.has_continuous()) c->continuous = wire.continuous().value();
  if (wire.has_self_collision()) c->self_collision = wire.self_collision().value();
  TRAJOPT_RETURN_IF_ERROR(SetIfPresent(wire.has_safety_margin_m(), wire.safety_margin_m(),
                                       "collision.safety_margin_m", &c->safety_margin_m));
  TRAJOPT_RETURN_IF_ERROR(SetIfPresent(wire.has_check_distance_m(), wire.check_distance_m(),
                                       "collision.check_distance_m", &c->check_distance_m));
  TRAJOPT_RETURN_IF_ERROR(
      SetIfPresent(wire.has_coeff(), wire.coeff(), "collision.coeff", &c->coeff));
  for (const auto& [link, margin] : wire.link_safety_margins_m()) {
    TRAJOPT_RETURN_IF_ERROR(
        CheckFinite(margin, fmt::format("collision.link_safety_margins_m[{}]", link)));
    c->link_safety_margins_m[link] = margin;
  }
  return absl::OkStatus();
}

StatusOr<planning::Goal> GoalFromProto(const v1::Goal& goal, const std::vector<int>& dofs,
                                       const kinematics::RobotModel& model, std::string_view what) {
  switch (goal.kind_case()) {
    case v1::Goal::kJoint: {
      TRAJOPT_ASSIGN_OR_RETURN(Eigen::VectorXd q, JointValues(goal.joint().state(), dofs, model,
                                                              what, "goal.joint.state"));
      return planning::Goal(planning::JointGoal{std::move(q)});
    }
    case v1::Goal::kPose: {
      const v1::PoseGoal& wire = goal.pose();
      planning::PoseGoal pose;
      pose.link = wire.link();
      TRAJOPT_ASSIGN_OR_RETURN(pose.X_WT, FromProto(wire.target_pose(), "goal.pose.target_pose"));
      TRAJOPT_ASSIGN_OR_RETURN(
          pose.position_weights,
          WeightsFromProto(wire.has_position_weights(), wire.position_weights(),
                           "goal.pose.position_weights"));
      TRAJOPT_ASSIGN_OR_RETURN(
          pose.rotation_weights,
          WeightsFromProto(wire.has_rotation_weights(), wire.rotation_weights(),
                           "goal.pose.rotation_weights"));
      return planning::Goal(std::move(pose));
    }
    case v1::Goal::kOrientation: {
      const v1::OrientationGoal& wire = goal.orientation();
      planning::PoseGoal pose;
      pose.link = wire.link();
      TRAJOPT_ASSIGN_OR_RETURN(
          Eigen::Quaterniond R,
          QuaternionFromProto(wire.target_orientation(), "goal.orientation.target_orientation"));
      pose.X_WT = Eigen::Isometry3d(R);
      pose.position_weights = Eigen::Vector3d::Zero();
      TRAJOPT_ASSIGN_OR_RETURN(
          pose.rotation_weights,
          WeightsFromProto(wire.has_rotation_weights(), wire.rotation_weights(),
                           "goal.orientation.rotation_weights"));
      return planning::Goal(std::move(pose));
    }
    case v1::Goal::KIND_NOT_SET:
      break;
  }
  return InvalidField("goal", "MISSING_GOAL", "goal: none of joint, pose, orientation is set");
}

}  // namespace

StatusOr<Eigen::Isometry3d> FromProto(const v1::Pose& pose, std::string_view field) {
  TRAJOPT_ASSIGN_OR_RETURN(Eigen::Vector3d p,
                           VectorFromProto(pose.position_m(), Field(field, "position_m")));
  TRAJOPT_ASSIGN_OR_RETURN(Eigen::Quaterniond R,
                           QuaternionFromProto(pose.orientation(), Field(field, "orientation")));
  Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
  X.linear() = R.toRotationMatrix();
  X.translation() = p;
  return X;
}

StatusOr<collision::Scene> SceneFromProto(
    const google::protobuf::RepeatedPtrField<v1::SceneObject>& objects,
    const Eigen::Isometry3d& X_WF, std::string_view field) {
  collision::Scene scene;
  for (int i = 0; i < objects.size(); ++i) {
    TRAJOPT_ASSIGN_OR_RETURN(collision::SceneObject object,
                             FromProto(objects[i], X_WF, fmt::format("{}objects[{}]", field, i)));
    scene.objects.push_back(std::move(object));
  }
  Status valid = collision::ValidateScene(scene);
  if (!valid.ok()) return WithField(valid, fmt::format("{}objects", field));
  return scene;
}

StatusOr<collision::SceneObject> FromProto(const v1::SceneObject& object,
                                           const Eigen::Isometry3d& X_WF, std::string_view field) {
  collision::SceneObject out;
  out.id = object.id();
  TRAJOPT_ASSIGN_OR_RETURN(out.shape, ShapeFromProto(object, field));
  TRAJOPT_ASSIGN_OR_RETURN(Eigen::Isometry3d X_FO, FromProto(object.pose(), Field(field, "pose")));
  out.X_WO = X_WF * X_FO;
  return out;
}

StatusOr<planning::PlanRequest> FromProto(const v1::PlanRequest& request,
                                          const kinematics::RobotModel& model,
                                          const Eigen::VectorXd& max_acceleration,
                                          const Eigen::VectorXd* configuration) {
  planning::PlanRequest out;
  // The robot's configuration, when given, places the group's start and the
  // joints outside it.
  const auto start_at_configuration = [&](const kinematics::Group& group) {
    out.start.resize(static_cast<int>(group.dofs.size()));
    for (size_t k = 0; k < group.dofs.size(); ++k) {
      out.start[static_cast<int>(k)] = (*configuration)[group.dofs[k]];
    }
    out.fixed_positions = *configuration;
  };
  if (!request.trajopt_json_problem().empty()) {
    io::TrajOptJsonOptions options;
    options.group = request.group();
    if (configuration == nullptr && !request.group().empty() &&
        request.start().positions_size() > 0) {
      const kinematics::Group* group = model.FindGroup(request.group());
      if (group == nullptr) {
        return InvalidField(
            "group", "UNKNOWN_GROUP",
            fmt::format("group '{}' is not a group of robot '{}'", request.group(), model.name()));
      }
      TRAJOPT_ASSIGN_OR_RETURN(options.start,
                               JointValues(request.start(), group->dofs, model,
                                           fmt::format("group '{}'", group->name), "start"));
    }
    auto parsed = io::ParseTrajOptJson(request.trajopt_json_problem(), "trajopt_json_problem",
                                       model, options);
    if (!parsed.ok()) return WithField(parsed.status(), "trajopt_json_problem");
    out = *std::move(parsed);
    if (configuration != nullptr) {
      if (const kinematics::Group* group = model.FindGroup(out.group))
        start_at_configuration(*group);
    }
    TRAJOPT_RETURN_IF_ERROR(ApplyScoOptions(request.sco(), &out.sco));
    return out;
  }

  const kinematics::Group* group = model.FindGroup(request.group());
  if (group == nullptr) {
    return InvalidField(
        "group", "UNKNOWN_GROUP",
        fmt::format("group '{}' is not a group of robot '{}'", request.group(), model.name()));
  }
  const std::string what = fmt::format("group '{}'", group->name);
  out.group = group->name;
  if (configuration != nullptr) {
    start_at_configuration(*group);
  } else {
    TRAJOPT_ASSIGN_OR_RETURN(out.start,
                             JointValues(request.start(), group->dofs, model, what, "start"));
  }

  if (configuration == nullptr && (request.fixed_joints().positions_size() > 0 ||
                                   request.fixed_joints().joint_names_size() > 0)) {
    const v1::JointState& fixed_joints = request.fixed_joints();
    if (fixed_joints.positions_size() != fixed_joints.joint_names_size()) {
      return InvalidField(
          "fixed_joints.positions", "JOINT_COUNT_MISMATCH",
          fmt::format("fixed_joints has {} joint_names and {} positions",
                      fixed_joints.joint_names_size(), fixed_joints.positions_size()));
    }
    TRAJOPT_RETURN_IF_ERROR(CheckFinitePositions(fixed_joints, "fixed_joints.positions"));
    // The joints that hold a DOF; joints the URDF declares fixed (MoveIt
    // requests list the Panda's fingers) are only checked.
    v1::JointState held_joints;
    std::vector<int> dofs;
    std::set<std::string> listed;
    for (int i = 0; i < fixed_joints.joint_names_size(); ++i) {
      const std::string& name = fixed_joints.joint_names(i);
      if (!listed.insert(name).second) {
        return InvalidField(
            Indexed("fixed_joints.joint_names", i), "DUPLICATE_JOINT",
            fmt::format("fixed_joints.joint_names[{}]: joint '{}' is listed twice", i, name));
      }
      std::optional<int> dof = model.FindDof(name);
      if (!dof && IsUrdfFixedJoint(model, name)) {
        const double value = fixed_joints.positions(i);
        if (std::abs(value - kFixedJointPosition) > kFixedJointTolerance) {
          return InvalidField(Indexed("fixed_joints.positions", i), "FIXED_JOINT_POSITION",
                              fmt::format("fixed_joints.positions[{}] = {}: joint '{}' is fixed "
                                          "in the URDF of robot '{}', at {}",
                                          i, value, name, model.name(), kFixedJointPosition));
        }
        continue;
      }
      if (!dof) {
        return InvalidField(Indexed("fixed_joints.joint_names", i), "UNKNOWN_JOINT",
                            fmt::format("fixed_joints.joint_names[{}] = '{}' is not a joint of "
                                        "robot '{}'",
                                        i, name, model.name()));
      }
      if (std::find(group->dofs.begin(), group->dofs.end(), *dof) != group->dofs.end()) {
        return InvalidField(Indexed("fixed_joints.joint_names", i), "FIXED_JOINT_IN_GROUP",
                            fmt::format("fixed_joints.joint_names[{}] = '{}' is a joint of {}, "
                                        "which the plan moves",
                                        i, name, what));
      }
      dofs.push_back(*dof);
      held_joints.add_joint_names(name);
      held_joints.add_positions(fixed_joints.positions(i));
    }
    if (fixed_joints.joint_names_size() == 0) {
      return InvalidField("fixed_joints.joint_names", "MISSING_JOINT",
                          "fixed_joints.joint_names: positions of held joints need their names");
    }
    if (!dofs.empty()) {
      TRAJOPT_ASSIGN_OR_RETURN(Eigen::VectorXd held,
                               JointValues(held_joints, dofs, model, "the robot", "fixed_joints"));
      out.fixed_positions = model.default_configuration();
      for (size_t i = 0; i < dofs.size(); ++i)
        out.fixed_positions[dofs[i]] = held[static_cast<int>(i)];
    }
  }

  TRAJOPT_ASSIGN_OR_RETURN(out.goal, GoalFromProto(request.goal(), group->dofs, model, what));
  // 0 is proto3's unset: the planner's default (planning::PlanRequest).
  if (request.num_steps() != 0) out.num_steps = request.num_steps();

  const v1::Costs& costs = request.costs();
  TRAJOPT_RETURN_IF_ERROR(SetIfPresent(costs.has_joint_velocity_coeff(),
                                       costs.joint_velocity_coeff(), "costs.joint_velocity_coeff",
                                       &out.joint_velocity_coeff));
  TRAJOPT_RETURN_IF_ERROR(
      SetIfPresent(costs.has_joint_acceleration_coeff(), costs.joint_acceleration_coeff(),
                   "costs.joint_acceleration_coeff", &out.joint_acceleration_coeff));
  if (costs.has_max_step_time()) {
    TRAJOPT_ASSIGN_OR_RETURN(out.max_step_time_s,
                             Seconds(costs.max_step_time(), "costs.max_step_time"));
  }
  if (costs.has_length_scale_m()) out.length_scale_m = costs.length_scale_m().value();

  for (int i = 0; i < request.orientation_constraints_size(); ++i) {
    const v1::OrientationConstraint& wire = request.orientation_constraints(i);
    const std::string f = Indexed("orientation_constraints", i);
    planning::OrientationConstraint c;
    c.link = wire.link();
    TRAJOPT_ASSIGN_OR_RETURN(c.axis_L, VectorFromProto(wire.axis_l(), Field(f, "axis_l")));
    TRAJOPT_ASSIGN_OR_RETURN(c.direction_W,
                             VectorFromProto(wire.direction_w(), Field(f, "direction_w")));
    TRAJOPT_RETURN_IF_ERROR(CheckFinite(wire.tolerance_rad(), Field(f, "tolerance_rad")));
    c.tolerance_rad = wire.tolerance_rad();
    out.orientation_constraints.push_back(std::move(c));
  }
  for (int i = 0; i < request.cartesian_velocity_limits_size(); ++i) {
    const v1::CartesianVelocityLimit& wire = request.cartesian_velocity_limits(i);
    TRAJOPT_RETURN_IF_ERROR(CheckFinite(
        wire.max_step_m(), Field(Indexed("cartesian_velocity_limits", i), "max_step_m")));
    out.cartesian_velocity_limits.push_back({wire.link(), wire.max_step_m()});
  }
  TRAJOPT_RETURN_IF_ERROR(ApplyCollisionOptions(request.collision(), &out.collision));
  TRAJOPT_RETURN_IF_ERROR(
      ApplyTimingOptions(request.timing(), *group, model, max_acceleration, &out.timing));
  if (request.has_workspace()) {
    TRAJOPT_ASSIGN_OR_RETURN(
        const Eigen::Vector3d min_corner,
        VectorFromProto(request.workspace().min_corner(), "workspace.min_corner"));
    TRAJOPT_ASSIGN_OR_RETURN(
        const Eigen::Vector3d max_corner,
        VectorFromProto(request.workspace().max_corner(), "workspace.max_corner"));
    out.workspace = Eigen::AlignedBox3d(min_corner, max_corner);
  }

  switch (request.init_strategy()) {
    case v1::INIT_STRATEGY_STATIONARY:
      out.init = planning::InitKind::kStationary;
      break;
    case v1::INIT_STRATEGY_STRAIGHT_LINE:
      out.init = planning::InitKind::kStraightLine;
      break;
    case v1::INIT_STRATEGY_GIVEN: {
      out.init = planning::InitKind::kGiven;
      const v1::JointTrajectory& traj = request.initial_trajectory();
      const int T = traj.points_size();
      out.initial_trajectory.resize(T, static_cast<int>(group->dofs.size()));
      for (int t = 0; t < T; ++t) {
        v1::JointState state;
        *state.mutable_joint_names() = traj.joint_names();
        *state.mutable_positions() = traj.points(t).positions();
        TRAJOPT_ASSIGN_OR_RETURN(
            Eigen::VectorXd row,
            JointValues(state, group->dofs, model, what, Indexed("initial_trajectory.points", t)));
        out.initial_trajectory.row(t) = row.transpose();
      }
      break;
    }
    case v1::INIT_STRATEGY_UNSPECIFIED:
    case v1::INIT_STRATEGY_MULTI_INIT:
      out.init = planning::InitKind::kMultiInit;
      break;
    default:
      return InvalidField("init_strategy", "UNKNOWN_INIT_STRATEGY",
                          fmt::format("init_strategy = {} is not a known value",
                                      static_cast<int>(request.init_strategy())));
  }
  TRAJOPT_RETURN_IF_ERROR(ApplyScoOptions(request.sco(), &out.sco));
  return out;
}

std::string WireField(const std::string& field, const v1::PlanRequest& request) {
  if (!request.trajopt_json_problem().empty()) return "trajopt_json_problem";
  const char* goal = request.goal().has_orientation() ? "goal.orientation" : "goal.pose";
  const std::map<std::string, std::string> renamed = {
      {"start", "start.positions"},
      {"fixed_positions", "fixed_joints.positions"},
      {"goal.positions", "goal.joint.state.positions"},
      {"goal.link", fmt::format("{}.link", goal)},
      {"goal.X_WT", request.goal().has_orientation() ? "goal.orientation.target_orientation"
                                                     : "goal.pose.target_pose"},
      {"goal.position_weights", "goal.pose.position_weights"},
      {"goal.rotation_weights", fmt::format("{}.rotation_weights", goal)},
      {"joint_velocity_coeff", "costs.joint_velocity_coeff"},
      {"joint_acceleration_coeff", "costs.joint_acceleration_coeff"},
      {"max_step_time_s", "costs.max_step_time"},
      {"length_scale_m", "costs.length_scale_m"},
      {"initial_trajectory", "initial_trajectory.points"},
      {"timing.velocity_scaling", "timing.max_velocity_scaling_factor"},
      {"timing.acceleration_scaling", "timing.max_acceleration_scaling_factor"},
      {"timing.control_period_s", "timing.control_period"},
      {"sco.ftol", "sco.function_tolerance"},
      {"sco.xtol", "sco.step_tolerance"},
  };
  if (auto it = renamed.find(field); it != renamed.end()) return it->second;
  // The QP's and the other SCO settings the wire does not carry one by one.
  if (field.rfind("sco.", 0) == 0 && field.find('.', 4) != std::string::npos) return "sco";
  return field;
}

std::string WireField(const std::string& field, const v1::PlanInCellRequest& request) {
  if (field.empty() || field == "robot" || field == "start_time" || field == "end_by") return field;
  return "plan." + WireField(field, request.plan());
}

void ToProto(const kinematics::RobotModel& model, const Eigen::VectorXd& q, v1::JointState* out) {
  for (int d = 0; d < model.num_dofs(); ++d) {
    out->add_joint_names(model.dof_name(d));
    out->add_positions(q[d]);
  }
}

StatusOr<planning::CellRobot> FromProto(const v1::CellRobot& robot,
                                        std::shared_ptr<const collision::RobotGeometry> geometry,
                                        std::string_view field) {
  planning::CellRobot out;
  out.name = robot.name();
  TRAJOPT_ASSIGN_OR_RETURN(out.X_WB, FromProto(robot.base_pose(), Field(field, "base_pose")));
  const kinematics::RobotModel& model = *geometry->model;
  out.start = model.default_configuration();
  TRAJOPT_RETURN_IF_ERROR(AssignNamedJoints(robot.start(), AllDofs(model), model,
                                            fmt::format("cell robot '{}'", robot.name()),
                                            Field(field, "start.joint_names"),
                                            Field(field, "start.positions"), &out.start)
                              .status());
  out.geometry = std::move(geometry);
  return out;
}

StatusOr<JointTimeline> FromProto(const v1::TimedMotion& motion, const planning::CellRobot& robot,
                                  const JointTimeline& current, std::string_view field) {
  const kinematics::RobotModel& model = *robot.geometry->model;
  TRAJOPT_ASSIGN_OR_RETURN(const double start_s,
                           Seconds(motion.start_time(), Field(field, "start_time")));
  const v1::JointTrajectory& trajectory = motion.trajectory();
  const std::string names_field = Field(field, "trajectory.joint_names");
  const std::string points_field = Field(field, "trajectory.points");
  const std::string what = fmt::format("cell robot '{}'", robot.name);
  const std::vector<int> dofs = AllDofs(model);
  const Eigen::VectorXd resting = current.At(start_s);
  std::vector<double> times_s;
  std::vector<Eigen::VectorXd> positions;
  for (int i = 0; i < trajectory.points_size(); ++i) {
    const std::string point_field = Indexed(points_field, i);
    const v1::TrajectoryPoint& point = trajectory.points(i);
    TRAJOPT_ASSIGN_OR_RETURN(
        const double t, Seconds(point.time_from_start(), Field(point_field, "time_from_start")));
    if (i == 0 && t != 0) {
      return InvalidField(
          Field(point_field, "time_from_start"), "FIRST_TIME_NOT_ZERO",
          fmt::format("{}.time_from_start = {} s; a motion's first point is at 0", point_field, t));
    }
    v1::JointState state;
    *state.mutable_joint_names() = trajectory.joint_names();
    *state.mutable_positions() = point.positions();
    Eigen::VectorXd q = resting;
    TRAJOPT_RETURN_IF_ERROR(AssignNamedJoints(state, dofs, model, what, names_field,
                                              Field(point_field, "positions"), &q)
                                .status());
    times_s.push_back(start_s + t);
    positions.push_back(std::move(q));
  }
  auto timeline = JointTimeline::Create(std::move(times_s), std::move(positions));
  if (!timeline.ok()) return WithField(timeline.status(), points_field);
  return timeline;
}

void ToProto(const JointTimeline& motion, const planning::CellRobot& robot, v1::TimedMotion* out) {
  // To the nearest nanosecond, so that the wire form reads back as the motion.
  const auto set = [](double seconds, google::protobuf::Duration* d) {
    SetDuration(
        std::chrono::round<std::chrono::nanoseconds>(std::chrono::duration<double>(seconds)), d);
  };
  const kinematics::RobotModel& model = *robot.geometry->model;
  out->set_robot(robot.name);
  set(motion.begin_s(), out->mutable_start_time());
  v1::JointTrajectory* trajectory = out->mutable_trajectory();
  for (int d = 0; d < model.num_dofs(); ++d) trajectory->add_joint_names(model.dof_name(d));
  for (size_t i = 0; i < motion.times_s().size(); ++i) {
    v1::TrajectoryPoint* point = trajectory->add_points();
    for (int d = 0; d < model.num_dofs(); ++d) point->add_positions(motion.positions()[i][d]);
    set(motion.times_s()[i] - motion.begin_s(), point->mutable_time_from_start());
  }
}

std::string CommitWireField(const Status& status) {
  if (ReasonOf(status) == "MOTION_IN_PROGRESS") return "motion.start_time";
  const std::string field = FieldOf(status);
  return field == "motion" ? "motion.trajectory.points" : field;
}

StatusOr<planning::CellTask> FromProto(const v1::PlanInCellRequest& request,
                                       const planning::Cell& cell, int r) {
  const v1::PlanRequest& plan = request.plan();
  const auto set_by_cell = [](std::string_view field, std::string_view what) {
    return InvalidField(field, "FIELD_SET_BY_CELL",
                        fmt::format("{} is set; a plan in a cell takes {} from the cell, so it "
                                    "must be unset",
                                    field, what));
  };
  if (!plan.robot_id().empty()) return set_by_cell("plan.robot_id", "its robot");
  if (plan.has_scene()) return set_by_cell("plan.scene", "its obstacles");
  if (plan.has_inline_scene()) return set_by_cell("plan.inline_scene", "its obstacles");
  if (plan.has_start()) return set_by_cell("plan.start", "its start (where the robot is then)");
  if (plan.has_fixed_joints()) {
    return set_by_cell("plan.fixed_joints", "the joints outside the group (where they are then)");
  }
  planning::CellTask task;
  task.robot = cell.robots()[r].name;
  TRAJOPT_ASSIGN_OR_RETURN(task.start_time_s, Seconds(request.start_time(), "start_time"));
  if (request.has_end_by()) {
    TRAJOPT_ASSIGN_OR_RETURN(const double end_by_s, Seconds(request.end_by(), "end_by"));
    task.end_by_s = end_by_s;
  }
  const Eigen::VectorXd configuration = cell.timeline(r).At(task.start_time_s);
  // The cell's schedule times the motion, so no acceleration limits apply.
  auto converted =
      FromProto(plan, *cell.robots()[r].geometry->model, Eigen::VectorXd(), &configuration);
  if (!converted.ok()) {
    const std::string field = FieldOf(converted.status());
    return WithField(converted.status(), field.empty() ? "plan" : "plan." + field);
  }
  task.request = *std::move(converted);
  return task;
}

v1::Termination ToProto(sco::Termination termination) {
  switch (termination) {
    case sco::Termination::kConverged:
      return v1::TERMINATION_CONVERGED;
    case sco::Termination::kIterationLimit:
      return v1::TERMINATION_ITERATION_LIMIT;
    case sco::Termination::kPenaltyLimit:
      return v1::TERMINATION_PENALTY_LIMIT;
    case sco::Termination::kTimeLimit:
      return v1::TERMINATION_TIME_LIMIT;
    case sco::Termination::kQpFailure:
      return v1::TERMINATION_QP_FAILURE;
    case sco::Termination::kCancelled:
      return v1::TERMINATION_CANCELLED;
  }
  return v1::TERMINATION_UNSPECIFIED;
}

void ToProto(const sco::IterationSummary& summary, v1::IterationProgress* progress) {
  progress->set_iteration(summary.iteration);
  progress->set_penalty_round(summary.penalty_round);
  progress->set_penalty(summary.penalty);
  progress->set_merit(summary.merit);
  progress->set_max_violation(summary.max_violation);
  progress->set_trust_region(summary.trust_region);
  progress->set_accepted(summary.accepted);
  SetDuration(summary.elapsed, progress->mutable_elapsed());
}

void ToProto(const planning::PlanResult& result, v1::PlanResult* out) {
  v1::JointTrajectory* traj = out->mutable_trajectory();
  for (const std::string& name : result.joint_names) traj->add_joint_names(name);
  const planning::TimedPoints& timed = result.timed;
  for (size_t i = 0; i < timed.time_from_start_s.size(); ++i) {
    const int t = static_cast<int>(i);
    v1::TrajectoryPoint* point = traj->add_points();
    for (int k = 0; k < timed.positions.cols(); ++k) {
      point->add_positions(timed.positions(t, k));
      point->add_velocities(timed.velocities(t, k));
      point->add_accelerations(timed.accelerations(t, k));
    }
    SetDuration(std::chrono::duration<double>(timed.time_from_start_s[i]),
                point->mutable_time_from_start());
  }
  SetDuration(std::chrono::duration<double>(result.duration_s), out->mutable_duration());
  out->set_success(result.success);
  out->set_collision_free(result.collision_free);
  out->set_within_limits(result.within_limits);
  if (result.first_contact) {
    v1::Contact* contact = out->mutable_first_contact();
    contact->set_time(result.first_contact->time);
    contact->set_link(result.first_contact->link);
    contact->set_other(result.first_contact->other);
    contact->set_depth_m(result.first_contact->depth_m);
  }
  out->set_goal_error(result.goal_error);
  out->set_path_length_rad(result.path_length_rad);
  out->set_path_length_m(result.path_length_m);
  out->set_termination(ToProto(result.termination));
  out->set_message(result.message);
  out->set_iteration_count(result.iterations);
  out->set_qp_solve_count(result.qp_solves);
  out->set_narrowphase_call_count(result.narrowphase_calls);
  out->set_init_count(result.inits_tried);
  for (const auto& [term, value] : result.violations) {
    v1::Violation* violation = out->add_violations();
    violation->set_term(term);
    violation->set_value(value);
  }
  v1::Timings* timings = out->mutable_timings();
  SetDuration(result.optimize_time, timings->mutable_optimize_time());
  SetDuration(result.validate_time, timings->mutable_validate_time());
  SetDuration(result.total_time, timings->mutable_total_time());
  SetDuration(result.timing_time, timings->mutable_timing_time());
}

void Describe(const kinematics::RobotModel& model, v1::Robot* robot) {
  robot->set_name(model.name());
  robot->set_dof_count(model.num_dofs());
  for (int dof = 0; dof < model.num_dofs(); ++dof) {
    v1::JointInfo* joint = robot->add_joints();
    joint->set_name(model.dof_name(dof));
    joint->set_lower_limit(model.lower_limits()[dof]);
    joint->set_upper_limit(model.upper_limits()[dof]);
    joint->set_velocity_limit(model.velocity_limits()[dof]);
  }
  for (const kinematics::Group& group : model.groups()) {
    v1::GroupInfo* info = robot->add_groups();
    info->set_name(group.name);
    for (int dof : group.dofs) info->add_joint_names(model.dof_name(dof));
    info->set_tip_link(group.tip_link);
  }
  for (const kinematics::Link& link : model.links()) robot->add_link_names(link.name);
}

}  // namespace trajopt::server
