// The one validation of a plan request (ValidatePlanRequest), and its
// resolution into model terms.

#include <cmath>
#include <string>

#include <fmt/format.h>

#include "engine/planning/resolved_request.h"
#include "engine/planning/trajectory.h"

namespace trajopt::planning {
namespace {

// An error marked with the request field at fault (its PlanRequest path).
Status BadField(std::string_view field, std::string_view reason, const std::string& message) {
  return InvalidField(field, reason, fmt::format("PlanRequest.{}: {}", field, message));
}

Status CheckWeight(double weight, std::string_view field, bool may_be_zero = true) {
  if (!((may_be_zero ? weight >= 0 : weight > 0) && weight <= kMaxWeight)) {
    return BadField(
        field, "INVALID_WEIGHT",
        fmt::format("is {}; must be in {}0, {:g}]", weight, may_be_zero ? "[" : "(", kMaxWeight));
  }
  return absl::OkStatus();
}

Status CheckVector(const Eigen::VectorXd& v, int size, std::string_view field) {
  if (v.size() != size) {
    return BadField(field, "JOINT_COUNT_MISMATCH",
                    fmt::format("has {} values; the group has {} joints", v.size(), size));
  }
  if (!v.allFinite()) return BadField(field, "NON_FINITE_VALUE", "has a non-finite value");
  return absl::OkStatus();
}

Status CheckWithinLimits(const Eigen::VectorXd& v, const Resolved& r,
                         const kinematics::RobotModel& model, std::string_view field) {
  constexpr double kTolerance = 1e-6;
  // Joints without limits (continuous, a base's x and y) are still held to
  // values the optimizer's arithmetic can take.
  constexpr double kMaxJointValue = 1e6;
  for (int k = 0; k < v.size(); ++k) {
    const double lower = std::max(r.lower(k), -kMaxJointValue);
    const double upper = std::min(r.upper(k), kMaxJointValue);
    if (v(k) < lower - kTolerance || v(k) > upper + kTolerance) {
      return BadField(field, "OUTSIDE_JOINT_LIMITS",
                      fmt::format("joint '{}' = {} is outside [{}, {}]",
                                  model.dof_name(r.group->dofs[k]), v(k), lower, upper));
    }
  }
  return absl::OkStatus();
}

StatusOr<int> FindLink(const kinematics::RobotModel& model, const std::string& name,
                       std::string_view field) {
  auto link = model.FindLink(name);
  if (!link) return BadField(field, "UNKNOWN_LINK", fmt::format("no link named '{}'", name));
  return *link;
}

}  // namespace

StatusOr<Resolved> Resolve(const kinematics::RobotModel& model, const PlanRequest& request) {
  Resolved r;
  r.group = model.FindGroup(request.group);
  if (r.group == nullptr) {
    return BadField("group", "UNKNOWN_GROUP",
                    fmt::format("robot '{}' has no group '{}'", model.name(), request.group));
  }
  const int K = static_cast<int>(r.group->dofs.size());
  if (request.num_steps < 2 || request.num_steps > kMaxNumSteps) {
    return BadField("num_steps", "NUM_STEPS_OUT_OF_RANGE",
                    fmt::format("= {}; must be in [2, {}]", request.num_steps, kMaxNumSteps));
  }
  if (int64_t{request.num_steps} * K > kMaxTrajectoryVariables) {
    return BadField("num_steps", "TRAJECTORY_TOO_LARGE",
                    fmt::format("= {} for group '{}' of {} joints is {} trajectory variables; at "
                                "most {}",
                                request.num_steps, request.group, K, request.num_steps * K,
                                kMaxTrajectoryVariables));
  }
  r.lower.resize(K);
  r.upper.resize(K);
  for (int k = 0; k < K; ++k) {
    r.lower(k) = model.lower_limits()(r.group->dofs[k]);
    r.upper(k) = model.upper_limits()(r.group->dofs[k]);
  }
  if (request.workspace) {
    const Eigen::AlignedBox3d& box = *request.workspace;
    if (!box.min().allFinite() || !box.max().allFinite() ||
        (box.min().array() > box.max().array()).any()) {
      return BadField("workspace", "INVALID_WORKSPACE",
                      fmt::format("[{}, {}, {}] to [{}, {}, {}]: corners must be finite, min <= "
                                  "max",
                                  box.min().x(), box.min().y(), box.min().z(), box.max().x(),
                                  box.max().y(), box.max().z()));
    }
    // The base's translation DOFs come first: x, y (planar), x, y, z (floating).
    const int translations = model.base_joint() == kinematics::BaseJoint::kPlanar     ? 2
                             : model.base_joint() == kinematics::BaseJoint::kFloating ? 3
                                                                                      : 0;
    for (int k = 0; k < K; ++k) {
      const int axis = r.group->dofs[k];
      if (axis >= translations) continue;
      r.lower(k) = std::max(r.lower(k), box.min()(axis));
      r.upper(k) = std::min(r.upper(k), box.max()(axis));
    }
  }
  if (request.fixed_positions.size() == 0) {
    r.fixed_q = model.default_configuration();
  } else {
    if (request.fixed_positions.size() != model.num_dofs()) {
      return BadField("fixed_positions", "JOINT_COUNT_MISMATCH",
                      fmt::format("has {} values; the robot has {} DOFs",
                                  request.fixed_positions.size(), model.num_dofs()));
    }
    if (!request.fixed_positions.allFinite()) {
      return BadField("fixed_positions", "NON_FINITE_VALUE", "has a non-finite value");
    }
    r.fixed_q = request.fixed_positions;
  }
  TRAJOPT_RETURN_IF_ERROR(CheckVector(request.start, K, "start"));
  TRAJOPT_RETURN_IF_ERROR(CheckWithinLimits(request.start, r, model, "start"));
  if (const auto* joint = std::get_if<JointGoal>(&request.goal)) {
    TRAJOPT_RETURN_IF_ERROR(CheckVector(joint->positions, K, "goal.positions"));
    TRAJOPT_RETURN_IF_ERROR(CheckWithinLimits(joint->positions, r, model, "goal.positions"));
    r.goal = joint->positions;
    // As MoveIt compares continuous joints, modulo 2 pi: the goal is the turn
    // of the given angle nearest the start.
    for (int k = 0; k < K; ++k) {
      const int joint_index = model.dof_joint(r.group->dofs[k]);
      if (model.joints()[joint_index].type == kinematics::JointType::kContinuous) {
        (*r.goal)(k) = request.start(k) + std::remainder((*r.goal)(k)-request.start(k), 2 * M_PI);
      }
    }
  } else {
    const auto& pose = std::get<PoseGoal>(request.goal);
    TRAJOPT_ASSIGN_OR_RETURN(r.pose_link, FindLink(model, pose.link, "goal.link"));
    TRAJOPT_RETURN_IF_ERROR(
        WithField(ValidatePose(pose.X_WT, "PlanRequest.goal.X_WT"), "goal.X_WT"));
    for (int k = 0; k < 3; ++k) {
      TRAJOPT_RETURN_IF_ERROR(CheckWeight(pose.position_weights(k), "goal.position_weights"));
      TRAJOPT_RETURN_IF_ERROR(CheckWeight(pose.rotation_weights(k), "goal.rotation_weights"));
    }
  }
  for (const auto& [list, field] :
       {std::pair{request.orientation_constraints.size(), "orientation_constraints"},
        std::pair{request.cartesian_velocity_limits.size(), "cartesian_velocity_limits"}}) {
    if (list > static_cast<size_t>(kMaxPathConstraints)) {
      return BadField(field, "TOO_MANY_CONSTRAINTS",
                      fmt::format("has {} entries; at most {}", list, kMaxPathConstraints));
    }
  }
  for (const auto& c : request.orientation_constraints) {
    TRAJOPT_ASSIGN_OR_RETURN(int link, FindLink(model, c.link, "orientation_constraints.link"));
    if (!c.axis_L.allFinite() || !c.direction_W.allFinite() || c.axis_L.norm() < 1e-9 ||
        c.direction_W.norm() < 1e-9 || !std::isfinite(c.tolerance_rad) || c.tolerance_rad < 0) {
      return BadField("orientation_constraints", "INVALID_ORIENTATION_CONSTRAINT",
                      "axes must be finite and non-zero, tolerance finite and >= 0");
    }
    r.orientation_links.push_back(link);
  }
  for (const auto& c : request.cartesian_velocity_limits) {
    TRAJOPT_ASSIGN_OR_RETURN(int link, FindLink(model, c.link, "cartesian_velocity_limits.link"));
    if (!std::isfinite(c.max_step_m) || c.max_step_m <= 0) {
      return BadField("cartesian_velocity_limits.max_step_m", "INVALID_LIMIT", "must be > 0");
    }
    r.cartesian_links.push_back(link);
  }
  const CollisionOptions& col = request.collision;
  auto valid_margin = [](double m) { return std::isfinite(m) && m >= 0 && m < 1.0; };
  if (!valid_margin(col.safety_margin_m)) {
    return BadField("collision.safety_margin_m", "INVALID_MARGIN", "must be in [0, 1) m");
  }
  if (!std::isfinite(col.check_distance_m) || col.check_distance_m <= 0 ||
      col.check_distance_m >= 1.0) {
    return BadField("collision.check_distance_m", "INVALID_MARGIN", "must be in (0, 1) m");
  }
  TRAJOPT_RETURN_IF_ERROR(CheckWeight(col.coeff, "collision.coeff", /*may_be_zero=*/false));
  r.margins.assign(model.links().size(), col.safety_margin_m);
  for (const auto& [name, margin] : col.link_safety_margins_m) {
    TRAJOPT_ASSIGN_OR_RETURN(int link, FindLink(model, name, "collision.link_safety_margins_m"));
    if (!valid_margin(margin)) {
      return BadField("collision.link_safety_margins_m", "INVALID_MARGIN",
                      fmt::format("'{}' must be in [0, 1) m", name));
    }
    r.margins[link] = margin;
  }
  TRAJOPT_RETURN_IF_ERROR(CheckWeight(request.joint_velocity_coeff, "joint_velocity_coeff"));
  TRAJOPT_RETURN_IF_ERROR(
      CheckWeight(request.joint_acceleration_coeff, "joint_acceleration_coeff"));
  r.translation = TranslationDofs(model, r.group->dofs);
  if (request.length_scale_m) {
    if (!(std::isfinite(*request.length_scale_m) && *request.length_scale_m > 0)) {
      return BadField("length_scale_m", "INVALID_LENGTH_SCALE",
                      fmt::format("= {} m; must be finite and > 0", *request.length_scale_m));
    }
    r.length_scale_m = *request.length_scale_m;
  } else {
    r.length_scale_m = DefaultLengthScale(model, r.group->dofs);
  }
  if (!std::isfinite(request.max_step_time_s)) {
    return BadField("max_step_time_s", "NON_FINITE_VALUE", "must be finite");
  }
  if (request.init == InitKind::kGiven) {
    const Eigen::MatrixXd& m = request.initial_trajectory;
    if (m.rows() != request.num_steps || m.cols() != K) {
      return BadField("initial_trajectory", "WRONG_TRAJECTORY_SHAPE",
                      fmt::format("is {} x {}; expected num_steps x joints = {} x {}", m.rows(),
                                  m.cols(), request.num_steps, K));
    }
    if (!m.allFinite()) {
      return BadField("initial_trajectory", "NON_FINITE_VALUE", "has a non-finite value");
    }
    for (int t = 0; t < m.rows(); ++t) {
      TRAJOPT_RETURN_IF_ERROR(
          CheckWithinLimits(m.row(t).transpose(), r, model, "initial_trajectory"));
    }
  }
  const TimingRequest& timing = request.timing;
  if (timing.max_acceleration.size() != 0) {
    if (timing.max_acceleration.size() != K) {
      return BadField(
          "timing.max_acceleration", "JOINT_COUNT_MISMATCH",
          fmt::format("has {} values; the group has {} joints", timing.max_acceleration.size(), K));
    }
    for (int k = 0; k < K; ++k) {
      const double a = timing.max_acceleration(k);
      if (!(a > 0 && std::isfinite(a))) {
        return BadField("timing.max_acceleration", "INVALID_ACCELERATION_LIMIT",
                        fmt::format("joint '{}' = {}; must be positive and finite",
                                    model.dof_name(r.group->dofs[k]), a));
      }
    }
  }
  for (const auto& [scaling, field] :
       {std::pair{timing.velocity_scaling, "timing.velocity_scaling"},
        std::pair{timing.acceleration_scaling, "timing.acceleration_scaling"}}) {
    if (!(scaling > 0 && scaling <= 1)) {
      return BadField(field, "INVALID_SCALING_FACTOR",
                      fmt::format("= {}; must be in (0, 1]", scaling));
    }
  }
  if (!(timing.control_period_s == 0 ||
        (timing.control_period_s >= 1e-3 && timing.control_period_s <= 10))) {
    return BadField("timing.control_period_s", "INVALID_CONTROL_PERIOD",
                    fmt::format("= {} s; must be 0 (a point per waypoint) or in [0.001, 10] s",
                                timing.control_period_s));
  }
  if (request.moving) {
    const MovingObstacles& m = *request.moving;
    if (!(m.step_s > 0 && std::isfinite(m.step_s) && std::isfinite(m.start_time_s) &&
          m.rest_until_s >= m.start_time_s && std::isfinite(m.rest_until_s))) {
      return BadField("moving", "INVALID_SCHEDULE",
                      fmt::format("start {} s, step {} s, rest until {} s: the step must be "
                                  "positive and every time finite",
                                  m.start_time_s, m.step_s, m.rest_until_s));
    }
    if (!request.collision.enabled || !request.collision.continuous) {
      return BadField("collision.continuous", "MOVING_OBSTACLES_NEED_CONTINUOUS",
                      "other robots move between waypoints: collision must be enabled and "
                      "continuous");
    }
    for (const MovingRobot& other : m.robots) {
      if (other.geometry == nullptr ||
          other.motion.num_dofs() != other.geometry->model->num_dofs()) {
        return BadField(
            "moving", "INVALID_MOVING_ROBOT",
            fmt::format("robot '{}': no geometry, or a motion of the wrong size", other.name));
      }
    }
  }
  if (request.threads < 1) return BadField("threads", "INVALID_THREADS", "must be >= 1");
  if (const Status sco = sco::Validate(request.sco); !sco.ok()) {
    return BadField(FieldOf(sco), ReasonOf(sco), std::string(sco.message()));
  }
  return r;
}

Status ValidatePlanRequest(const kinematics::RobotModel& model, const PlanRequest& request) {
  return Resolve(model, request).status();
}

}  // namespace trajopt::planning
