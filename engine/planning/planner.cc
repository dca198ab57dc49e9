#include "engine/planning/planner.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <mutex>
#include <thread>

#include <fmt/format.h>

#include "engine/common/se3.h"
#include "engine/planning/collision_term.h"
#include "engine/planning/initialization.h"
#include "engine/planning/kinematic_terms.h"
#include "engine/planning/trajectory.h"

namespace trajopt::planning {
namespace {

using Clock = std::chrono::steady_clock;

// A plan counts as reaching its goal within this (rad, or m for pose goals).
constexpr double kGoalTolerance = 1e-3;
// Waypoint inits the multi-init portfolio tries after the straight line.
constexpr int kMaxWaypointInits = 16;
// When the optimizer's swept hulls say a trajectory is clear but the
// validator finds a contact between waypoints, the trajectory is re-optimized
// from there with swept sub-segments no longer than these (rad), in turn.
constexpr double kRefinementSubsteps[] = {0.1, 0.03};
// The same when the optimizer stalls with a violation up to this (m): the
// hull of a whole segment can penetrate a small obstacle with its deepest
// point at a fixed end (the goal), where no waypoint can move it; sub-segments
// give the inner states a say.
constexpr double kRefinableViolation = 0.05;

// The request after validation, in model terms.
struct Resolved {
  const kinematics::Group* group = nullptr;
  Eigen::VectorXd fixed_q;              // full configuration holding non-group DOFs
  std::optional<Eigen::VectorXd> goal;  // joint goal, group DOFs
  int pose_link = -1;
  std::vector<int> orientation_links, cartesian_links;
  Eigen::VectorXd lower, upper;  // group limits
  std::vector<double> margins;   // d_safe per link
};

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
  TRAJOPT_RETURN_IF_ERROR(sco::Validate(request.sco));
  return r;
}

// |q(t+1, k) - q(t, k)| <= step, as two linear inequalities.
void AddStepLimit(const TrajectoryLayout& layout, int t, int k, double step,
                  sco::Problem* problem) {
  sco::AffExpr upper, lower;
  upper.AddTerm(layout.var(t + 1, k), 1.0);
  upper.AddTerm(layout.var(t, k), -1.0);
  upper.constant = -step;  // dq - step <= 0
  lower.AddTerm(layout.var(t + 1, k), -1.0);
  lower.AddTerm(layout.var(t, k), 1.0);
  lower.constant = -step;  // -dq - step <= 0
  problem->AddLinearConstraint(std::move(upper), sco::ConstraintType::kInequality);
  problem->AddLinearConstraint(std::move(lower), sco::ConstraintType::kInequality);
}

// The trajectory optimization problem of one request (Sec. V): velocity and
// acceleration costs exact in the QP, limits and the fixed start (and joint
// goal) as bounds, everything else as penalized constraint terms.
sco::Problem BuildProblem(const kinematics::RobotModel& model, const PlanRequest& request,
                          const Resolved& r, const TrajectoryLayout& layout,
                          collision::RobotCollisionChecker* checker, double max_substep) {
  const int T = layout.num_steps();
  const int K = layout.num_group_dofs();
  sco::Problem problem;
  problem.AddVariables("q", T * K, r.lower.replicate(T, 1), r.upper.replicate(T, 1));
  for (int k = 0; k < K; ++k) {
    problem.SetBounds(layout.var(0, k), request.start(k), request.start(k));
    if (r.goal) problem.SetBounds(layout.var(T - 1, k), (*r.goal)(k), (*r.goal)(k));
  }
  for (int t = 0; t + 1 < T; ++t) {
    for (int k = 0; k < K; ++k) {
      sco::AffExpr dq;
      dq.AddTerm(layout.var(t + 1, k), 1.0);
      dq.AddTerm(layout.var(t, k), -1.0);
      if (request.joint_velocity_coeff > 0)
        problem.AddSquaredCost(request.joint_velocity_coeff, dq);
      const double v_max = model.velocity_limits()(r.group->dofs[k]);
      if (request.moving) {
        // A plan in time must keep every limit, so a joint without one gets
        // the default the time parameterization uses.
        const double step = (std::isfinite(v_max) ? v_max : kDefaultMaxVelocity) *
                            request.timing.velocity_scaling * request.moving->step_s;
        AddStepLimit(layout, t, k, step, &problem);
      } else if (request.max_step_time_s > 0 && std::isfinite(v_max)) {
        AddStepLimit(layout, t, k, v_max * request.max_step_time_s, &problem);
      }
    }
  }
  if (request.joint_acceleration_coeff > 0) {
    for (int t = 1; t + 1 < T; ++t) {
      for (int k = 0; k < K; ++k) {
        sco::AffExpr ddq;
        ddq.AddTerm(layout.var(t + 1, k), 1.0);
        ddq.AddTerm(layout.var(t, k), -2.0);
        ddq.AddTerm(layout.var(t - 1, k), 1.0);
        problem.AddSquaredCost(request.joint_acceleration_coeff, ddq);
      }
    }
  }
  if (request.collision.enabled) {
    // A fixed goal cannot move out of the others' way: where it parks is
    // the validator's to judge (and the cell's, before planning).
    problem.AddConstraint(MakeCollisionConstraint(model, layout, checker, request.collision,
                                                  r.margins, max_substep, request.moving.get(),
                                                  /*rest_contacts=*/!r.goal));
  }
  if (r.pose_link >= 0) {
    problem.AddConstraint(
        MakePoseConstraint(model, layout, r.pose_link, std::get<PoseGoal>(request.goal), T - 1));
  }
  for (size_t i = 0; i < r.orientation_links.size(); ++i) {
    problem.AddConstraint(MakeOrientationConstraint(model, layout, r.orientation_links[i],
                                                    request.orientation_constraints[i]));
  }
  for (size_t i = 0; i < r.cartesian_links.size(); ++i) {
    problem.AddConstraint(MakeCartesianVelocityLimit(model, layout, r.cartesian_links[i],
                                                     request.cartesian_velocity_limits[i]));
  }
  return problem;
}

// The distance of the last waypoint from the goal: joint error (rad) or the
// larger of position (m) and rotation (rad) errors.
double GoalError(const kinematics::RobotModel& model, const PlanRequest& request, const Resolved& r,
                 const TrajectoryLayout& layout, const Eigen::VectorXd& x) {
  const int T = layout.num_steps();
  Eigen::VectorXd last = layout.ToMatrix(x).row(T - 1).transpose();
  if (r.goal) return (last - *r.goal).cwiseAbs().maxCoeff();
  const auto& pose = std::get<PoseGoal>(request.goal);
  Eigen::VectorXd q;
  layout.FullConfiguration(x, T - 1, &q);
  kinematics::KinematicsState state(model);
  kinematics::ForwardKinematics(model, q, &state);
  const Eigen::Isometry3d& X_WL = state.X_WL(r.pose_link);
  const double position = (X_WL.translation() - pose.X_WT.translation()).norm();
  const double rotation = So3Log(pose.X_WT.linear().transpose() * X_WL.linear()).norm();
  return std::max(position, rotation);
}

// SCO iterations, QP solves and Newton steps, summed over optimizations.
struct Effort {
  int iterations = 0;
  int qp_solves = 0;
  int qp_iterations = 0;
  Effort& operator+=(const Effort& other) {
    iterations += other.iterations;
    qp_solves += other.qp_solves;
    qp_iterations += other.qp_iterations;
    return *this;
  }
};

// One optimization from one initial trajectory, validated.
struct Attempt {
  sco::ScoResult sco;
  PlanResult result;  // trajectory and checks; timing filled by the caller
  Effort effort;      // over the optimization and its refinements
};

// How far the result's blends may cut its waypoints' corners (rad): 0.01 is
// within the optimizer's default safety margin of 0.01 m for links up to a
// metre from their joints.
constexpr double kMaxBlendDeviation = 0.01;
// Along a blend the validator is given a configuration this often (rad); it
// checks between them at its own step.
constexpr double kBlendSampleStep = 0.005;

}  // namespace

Eigen::VectorXd GroupAccelerationLimits(const Eigen::VectorXd& per_dof,
                                        const std::vector<int>& dofs) {
  const int K = static_cast<int>(dofs.size());
  Eigen::VectorXd limits = Eigen::VectorXd::Constant(K, kDefaultMaxAcceleration);
  for (int k = 0; k < K && per_dof.size() > 0; ++k) {
    if (!std::isnan(per_dof(dofs[k]))) limits(k) = per_dof(dofs[k]);
  }
  return limits;
}

StatusOr<TimedPath> TimeGroupPath(const kinematics::RobotModel& model, const std::vector<int>& dofs,
                                  const Eigen::MatrixXd& waypoints, const TimingRequest& timing,
                                  double max_deviation) {
  const int K = static_cast<int>(dofs.size());
  TimingLimits limits;
  limits.max_velocity.resize(K);
  for (int k = 0; k < K; ++k) {
    const double v = model.velocity_limits()(dofs[k]);
    limits.max_velocity(k) = std::isfinite(v) ? v : kDefaultMaxVelocity;
  }
  limits.max_acceleration = timing.max_acceleration.size() == K
                                ? timing.max_acceleration
                                : Eigen::VectorXd::Constant(K, kDefaultMaxAcceleration);
  limits.velocity_scaling = timing.velocity_scaling;
  limits.acceleration_scaling = timing.acceleration_scaling;
  TimingOptions options;
  options.max_deviation = max_deviation;
  return TimeParameterize(waypoints, limits, options);
}

namespace {

// The waypoints of a plan in time as a timeline on its schedule.
JointTimeline ScheduledTimeline(const MovingObstacles& moving,
                                std::vector<Eigen::VectorXd> waypoints) {
  std::vector<double> times(waypoints.size());
  for (size_t t = 0; t < times.size(); ++t) times[t] = moving.start_time_s + t * moving.step_s;
  return *JointTimeline::Create(std::move(times), std::move(waypoints));
}

// Validates the waypoints of a plan in time (full configurations) against the
// scene and the other robots over the motion and the rest at its goal;
// first_contact.time is in seconds.
StatusOr<collision::ValidationResult> ValidateAmongMoving(
    const collision::RobotGeometry& robot, const PreparedScene& scene,
    const MovingObstacles& moving, const std::vector<Eigen::VectorXd>& waypoints) {
  const JointTimeline mine = ScheduledTimeline(moving, waypoints);
  std::vector<collision::PlacedRobot> placed{
      {moving.name, robot.validator.get(), Eigen::Isometry3d::Identity(), &mine}};
  for (const MovingRobot& other : moving.robots) {
    placed.push_back({other.name, other.geometry->validator.get(), other.X_WB, &other.motion});
  }
  return collision::ValidateInTime(placed, 0, *scene.validator, mine.begin_s(),
                                   std::max(mine.end_s(), moving.rest_until_s));
}

// A plan in time runs on its schedule, linear in joint space between
// waypoints: the velocity at a point is that of the segment after it (0 at
// the last), and accelerations are impulses at the waypoints, reported as 0.
void TimeOnSchedule(const MovingObstacles& moving, PlanResult* result) {
  const Eigen::MatrixXd& q = result->trajectory;
  const int T = static_cast<int>(q.rows());
  TimedPoints& timed = result->timed;
  timed.time_from_start_s.resize(T);
  for (int t = 0; t < T; ++t) timed.time_from_start_s[t] = t * moving.step_s;
  timed.positions = q;
  timed.velocities = Eigen::MatrixXd::Zero(T, q.cols());
  for (int t = 0; t + 1 < T; ++t)
    timed.velocities.row(t) = (q.row(t + 1) - q.row(t)) / moving.step_s;
  timed.accelerations = Eigen::MatrixXd::Zero(T, q.cols());
  result->duration_s = (T - 1) * moving.step_s;
}

// Times `result` (PlanRequest::timing). A collision-free result's blends are
// validated too, since the motion leaves the validated segments there; where
// one would touch, the motion stops at the waypoints instead (no blends), so
// it runs exactly along what was validated. Returns the time spent
// validating blends.
StatusOr<Clock::duration> TimeResult(const collision::RobotGeometry& robot,
                                     const PreparedScene& scene, const PlanRequest& request,
                                     const Resolved& r, PlanResult* result) {
  if (request.moving) {
    TimeOnSchedule(*request.moving, result);
    return Clock::duration{0};
  }
  const kinematics::RobotModel& model = *robot.model;
  const std::vector<int>& dofs = r.group->dofs;
  Clock::duration validating{0};
  StatusOr<TimedPath> path =
      TimeGroupPath(model, dofs, result->trajectory, request.timing, kMaxBlendDeviation);
  if (path.ok() && result->collision_free) {
    const Clock::time_point start = Clock::now();
    for (const auto& [begin, end] : path->BlendIntervals()) {
      const int n = std::max(2, static_cast<int>(std::ceil((end - begin) / kBlendSampleStep)) + 1);
      std::vector<Eigen::VectorXd> full(n, r.fixed_q);
      Eigen::VectorXd q;
      for (int i = 0; i < n; ++i) {
        path->PathPosition(begin + (end - begin) * i / (n - 1), &q);
        for (size_t k = 0; k < dofs.size(); ++k) full[i](dofs[k]) = q(static_cast<int>(k));
      }
      TRAJOPT_ASSIGN_OR_RETURN(
          collision::ValidationResult v,
          collision::ValidateTrajectory(*robot.validator, *scene.validator, full));
      if (!v.collision_free || !v.within_limits) {
        path = TimeGroupPath(model, dofs, result->trajectory, request.timing, 0.0);
        break;
      }
    }
    validating = Clock::now() - start;
  }
  if (!path.ok()) return path.status();
  result->duration_s = path->duration_s();
  if (request.timing.control_period_s > 0) {
    TRAJOPT_ASSIGN_OR_RETURN(result->timed, SampleAtPeriod(*path, request.timing.control_period_s));
    return validating;
  }
  const std::vector<double> times = path->WaypointTimes();
  const int T = static_cast<int>(times.size());
  const int K = static_cast<int>(dofs.size());
  TimedPoints& timed = result->timed;
  timed.time_from_start_s = times;
  timed.positions.resize(T, K);
  timed.velocities.resize(T, K);
  timed.accelerations.resize(T, K);
  Eigen::VectorXd q, qd, qdd;
  for (int t = 0; t < T; ++t) {
    path->Sample(times[t], &q, &qd, &qdd);
    timed.positions.row(t) = q.transpose();
    timed.velocities.row(t) = qd.transpose();
    timed.accelerations.row(t) = qdd.transpose();
  }
  return validating;
}

}  // namespace

Status ValidatePlanRequest(const kinematics::RobotModel& model, const PlanRequest& request) {
  return Resolve(model, request).status();
}

sco::ScoOptions PlanningScoOptions() {
  sco::ScoOptions options;
  options.ftol = 3e-2;
  options.initial_trust_region = 0.4;
  options.penalty_dominance_stop = 100;
  options.qp.eps_abs = 1e-6;
  options.qp.eps_rel = 1e-6;
  return options;
}

Planner::Planner(std::shared_ptr<const collision::RobotGeometry> robot)
    : robot_(std::move(robot)) {}

StatusOr<std::shared_ptr<const PreparedScene>> PreparedScene::Build(const collision::Scene& scene) {
  auto prepared = std::make_shared<PreparedScene>();
  TRAJOPT_ASSIGN_OR_RETURN(prepared->world, collision::CollisionWorld::FromScene(scene));
  TRAJOPT_ASSIGN_OR_RETURN(prepared->validator, collision::ValidatorScene::Build(scene));
  return std::shared_ptr<const PreparedScene>(std::move(prepared));
}

StatusOr<PlanResult> Planner::Plan(const collision::Scene& scene, const PlanRequest& request,
                                   const ProgressCallback& progress) const {
  const Clock::time_point start_time = Clock::now();
  TRAJOPT_ASSIGN_OR_RETURN(std::shared_ptr<const PreparedScene> prepared,
                           PreparedScene::Build(scene));
  const Clock::duration prepare_time = Clock::now() - start_time;
  TRAJOPT_ASSIGN_OR_RETURN(PlanResult result, Plan(*prepared, request, progress));
  result.total_time += prepare_time;
  return result;
}

StatusOr<PlanResult> Planner::Plan(const PreparedScene& scene, const PlanRequest& request,
                                   const ProgressCallback& progress) const {
  const Clock::time_point start_time = Clock::now();
  const kinematics::RobotModel& model = *robot_->model;
  TRAJOPT_ASSIGN_OR_RETURN(Resolved r, Resolve(model, request));
  const collision::CollisionWorld& world = scene.world;

  const int T = request.num_steps;
  const TrajectoryLayout layout(T, r.group->dofs, r.fixed_q);
  const std::vector<int> active_links = collision::LinksMovedBy(model, r.group->dofs);

  // The portfolio of initial trajectories, in the order they are tried.
  std::vector<Eigen::MatrixXd> inits;
  switch (request.init) {
    case InitKind::kStationary:
      inits.push_back(StationaryTrajectory(request.start, T));
      break;
    case InitKind::kGiven:
      inits.push_back(request.initial_trajectory);
      break;
    case InitKind::kStraightLine:
    case InitKind::kMultiInit:
      inits.push_back(r.goal ? StraightLineTrajectory(request.start, *r.goal, T)
                             : StationaryTrajectory(request.start, T));
      break;
  }
  // Waypoints are sampled only when the first init fails (most problems stop there).
  bool waypoints_added = request.init != InitKind::kMultiInit;
  auto add_waypoint_inits = [&] {
    waypoints_added = true;
    collision::RobotCollisionChecker checker(robot_->collision, &world);
    checker.SetActiveLinks(active_links);
    kinematics::KinematicsState state(model);
    Eigen::VectorXd q;
    const Eigen::VectorXd goal = r.goal ? *r.goal : request.start;
    Eigen::VectorXd x_one(layout.num_group_dofs());
    const TrajectoryLayout single(1, r.group->dofs, r.fixed_q);
    auto collision_free = [&](const Eigen::VectorXd& w) {
      single.FullConfiguration(w, 0, &q);
      kinematics::ForwardKinematics(model, q, &state);
      collision::ContactQuery query;
      query.check_distance_m = request.collision.safety_margin_m + 1e-3;
      query.self = request.collision.self_collision;
      return !checker.InCollision(state, query);
    };
    for (Eigen::VectorXd& w : SampleWaypoints(request.start, goal, r.lower, r.upper,
                                              kMaxWaypointInits, collision_free)) {
      inits.push_back(WaypointTrajectory(request.start, w, goal, T));
    }
  };

  const Clock::time_point deadline = start_time + request.sco.time_limit;
  std::mutex progress_mutex;
  bool cancelled = false;
  long long narrowphase_calls = 0;
  // Summed over every optimization and validation of the portfolio.
  Clock::duration optimize_time{0}, validate_time{0};

  auto optimize = [&](const Eigen::MatrixXd& init, double max_substep) -> StatusOr<Attempt> {
    collision::RobotCollisionChecker checker(robot_->collision, &world);
    checker.SetActiveLinks(active_links);
    sco::Problem problem = BuildProblem(model, request, r, layout, &checker, max_substep);
    sco::ScoOptions options = request.sco;
    options.time_limit =
        std::max(std::chrono::milliseconds(0),
                 std::chrono::duration_cast<std::chrono::milliseconds>(deadline - Clock::now()));
    sco::IterationCallback callback;
    if (progress) {
      callback = [&](const sco::IterationSummary& s) {
        std::lock_guard lock(progress_mutex);
        if (!cancelled && !progress(s)) cancelled = true;
        return !cancelled;
      };
    }
    const Clock::time_point optimize_start = Clock::now();
    TRAJOPT_ASSIGN_OR_RETURN(sco::ScoResult sco_result,
                             sco::Optimize(problem, layout.FromMatrix(init), options, callback));
    const Clock::time_point validate_start = Clock::now();
    Attempt a;
    a.sco = std::move(sco_result);
    a.effort = {static_cast<int>(a.sco.iterations.size()), a.sco.qp_solves, a.sco.qp_iterations};
    PlanResult& out = a.result;
    out.trajectory = layout.ToMatrix(a.sco.x);
    std::vector<Eigen::VectorXd> full(T);
    for (int t = 0; t < T; ++t) layout.FullConfiguration(a.sco.x, t, &full[t]);
    TRAJOPT_ASSIGN_OR_RETURN(
        collision::ValidationResult v,
        request.moving ? ValidateAmongMoving(*robot_, scene, *request.moving, full)
                       : collision::ValidateTrajectory(*robot_->validator, *scene.validator, full));
    const Clock::time_point validate_end = Clock::now();
    out.collision_free = v.collision_free;
    out.within_limits = v.within_limits;
    if (v.first_contact) {
      double time = v.first_contact->time;
      if (request.moving) time = (time - request.moving->start_time_s) / request.moving->step_s;
      out.first_contact =
          Contact{time, v.first_contact->link, v.first_contact->other, v.first_contact->depth_m};
    }
    out.goal_error = GoalError(model, request, r, layout, a.sco.x);
    const bool start_exact = out.trajectory.row(0).transpose() == request.start;
    out.success =
        out.collision_free && out.within_limits && start_exact && out.goal_error <= kGoalTolerance;
    {
      std::lock_guard lock(progress_mutex);
      narrowphase_calls += checker.stats().narrowphase_calls;
      optimize_time += validate_start - optimize_start;
      validate_time += validate_end - validate_start;
    }
    return a;
  };
  auto run = [&](const Eigen::MatrixXd& init) -> StatusOr<Attempt> {
    TRAJOPT_ASSIGN_OR_RETURN(Attempt a, optimize(init, std::numeric_limits<double>::infinity()));
    for (double substep : kRefinementSubsteps) {
      const bool nearly_clear = a.sco.max_violation <= kRefinableViolation;
      const bool stopped = a.sco.termination == sco::Termination::kCancelled ||
                           a.sco.termination == sco::Termination::kTimeLimit;
      if (a.result.success || stopped || !request.collision.continuous || !a.result.first_contact ||
          !nearly_clear) {
        break;
      }
      TRAJOPT_ASSIGN_OR_RETURN(Attempt refined, optimize(a.result.trajectory, substep));
      refined.effort += a.effort;
      a = std::move(refined);
    }
    return a;
  };

  std::optional<Attempt> best;
  int tried = 0;
  Effort effort;
  auto better = [](const Attempt& a, const Attempt& b) {
    if (a.result.success != b.result.success) return a.result.success;
    if (a.result.collision_free != b.result.collision_free) return a.result.collision_free;
    return a.sco.max_violation < b.sco.max_violation;
  };
  size_t next = 0;
  while (true) {
    if (next >= inits.size()) {
      if (waypoints_added) break;
      add_waypoint_inits();
      if (next >= inits.size()) break;
    }
    // A batch of up to `threads` inits at once; the earliest success wins, so
    // the answer does not depend on thread timing.
    const size_t batch = std::min<size_t>(request.threads, inits.size() - next);
    std::vector<std::optional<StatusOr<Attempt>>> attempts(batch);
    if (batch == 1) {
      attempts[0] = run(inits[next]);
    } else {
      std::vector<std::thread> threads;
      for (size_t i = 0; i < batch; ++i) {
        threads.emplace_back([&, i] { attempts[i] = run(inits[next + i]); });
      }
      for (auto& th : threads) th.join();
    }
    next += batch;
    bool done = false;
    for (auto& attempt : attempts) {
      if (!attempt->ok()) return attempt->status();
      Attempt& a = **attempt;
      ++tried;
      effort += a.effort;
      const bool stop = a.result.success || a.sco.termination == sco::Termination::kCancelled ||
                        a.sco.termination == sco::Termination::kTimeLimit;
      if (!best || better(a, *best)) best = std::move(a);
      if (stop) {
        done = true;
        break;
      }
    }
    if (done || Clock::now() >= deadline) break;
  }

  PlanResult result = std::move(best->result);
  const Clock::time_point timing_start = Clock::now();
  TRAJOPT_ASSIGN_OR_RETURN(const Clock::duration blend_validation,
                           TimeResult(*robot_, scene, request, r, &result));
  validate_time += blend_validation;
  const sco::ScoResult& sco_result = best->sco;
  for (int k = 0; k < layout.num_group_dofs(); ++k) {
    result.joint_names.push_back(model.dof_name(r.group->dofs[k]));
  }
  result.path_length_rad = PathLength(result.trajectory);
  result.termination = sco_result.termination;
  result.message = sco_result.message;
  result.iterations = effort.iterations;
  result.qp_solves = effort.qp_solves;
  result.qp_iterations = effort.qp_iterations;
  result.inits_tried = tried;
  result.narrowphase_calls = narrowphase_calls;
  result.optimize_time = optimize_time;
  result.validate_time = validate_time;
  result.timing_time = Clock::now() - timing_start - blend_validation;
  for (const auto& v : sco_result.violations) result.violations[v.name] = v.max_violation;
  result.total_time = Clock::now() - start_time;
  return result;
}

}  // namespace trajopt::planning
