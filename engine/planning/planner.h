#pragma once
// The engine's facade: plan one trajectory for a planning group of a loaded
// robot among a scene's obstacles (the paper's arm planning, Sec. V-VII).
// Everything the service, the CLI and the benchmark need goes through here.
//
// A Planner holds only the robot's immutable geometry (built once, at
// registration: engine/collision/robot_geometry.h), and each plan makes its
// own workspaces (kinematics states, collision checkers, QP solvers), so
// one Planner may serve any number of plans at once.

#include <chrono>
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <variant>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "engine/collision/robot_checker.h"
#include "engine/collision/robot_geometry.h"
#include "engine/collision/scene.h"
#include "engine/collision/validator.h"
#include "engine/common/status.h"
#include "engine/kinematics/robot_model.h"
#include "engine/planning/moving_obstacles.h"
#include "engine/planning/time_parameterization.h"
#include "engine/sco/optimizer.h"

namespace trajopt::planning {

// Goal as a joint configuration, one value per group DOF.
struct JointGoal {
  Eigen::VectorXd positions;
};

// Goal as the pose of a link frame (Eq. 29: the log-map error of X_WT^-1 X_WL,
// weighted per axis), imposed at the last time step.
struct PoseGoal {
  std::string link;
  Eigen::Isometry3d X_WT = Eigen::Isometry3d::Identity();  // target pose in world
  Eigen::Vector3d position_weights = Eigen::Vector3d::Ones();
  Eigen::Vector3d rotation_weights = Eigen::Vector3d::Ones();
};

using Goal = std::variant<JointGoal, PoseGoal>;

// Keeps the body vector axis_L of `link` within tolerance_rad of the world
// direction direction_W at every step (Sec. VII-B, e.g. carrying a cup upright).
struct OrientationConstraint {
  std::string link;
  Eigen::Vector3d axis_L = Eigen::Vector3d::UnitZ();
  Eigen::Vector3d direction_W = Eigen::Vector3d::UnitZ();
  double tolerance_rad = 0.0;
};

// Caps the Cartesian speed of a link's origin: |p(t+1) - p(t)| <= max_step_m
// per time step (the original TrajOpt `cart_vel`).
struct CartesianVelocityLimit {
  std::string link;
  double max_step_m = 0.0;
};

struct CollisionOptions {
  bool enabled = true;
  // Swept-volume collision between consecutive steps (Eq. 21-27); false:
  // discrete collision at each step only (Eq. 16).
  bool continuous = true;
  bool self_collision = true;
  // With `continuous`: self pairs swept too. Off by default: the swept hulls
  // of two moving links overlap where the links never meet at the same time
  // (and their arc corrections add up), which leaves phantom violations that
  // stall the optimizer; self pairs are then checked at the waypoints and
  // the validator covers the motion between them.
  bool swept_self_collision = false;
  // d_safe: the hinge |d_safe - sd|+ is zero beyond this clearance.
  double safety_margin_m = 0.01;
  // Per-link d_safe overrides, by link name.
  std::map<std::string, double> link_safety_margins_m;
  // Pairs farther apart than safety margin + this are not linearized.
  double check_distance_m = 0.05;
  // Penalty coefficient of each collision hinge (multiplied by mu).
  double coeff = 20.0;
};

enum class InitKind {
  kStationary,    // every step at the start
  kStraightLine,  // linear interpolation in joint space, start to goal
  kGiven,         // PlanRequest::initial_trajectory
  kMultiInit,     // a portfolio: straight line, then start-waypoint-goal paths (Sec. VIII)
};

// The SCO settings of a plan: ScoOptions' (the paper's) except four measured
// on the MotionBenchMaker Panda problems:
// - stop polishing once a convexification promises less than 3% of the merit
//   (the collisions are resolved in the first few iterations; the remaining
//   ones shortened paths by ~1% at 1.6x the time);
// - QP tolerances of 1e-6 instead of 1e-9, which the ratio test does not need
//   (same successes, ~30% less time in one run);
// - no penalty rounds once the penalty is 100x the cost (an arm stuck through
//   an obstacle: 20% fewer iterations, the same successes);
// - an initial trust region of 0.4 rad instead of 0.1: a straight line
//   through an obstacle has to move about that far to clear it, and the ratio
//   test shrinks the box where the linearization is poor (all 350 problems:
//   17% fewer SCO iterations, 1% longer paths, no lost successes).
sco::ScoOptions PlanningScoOptions();

// The largest cost weight or penalty coefficient a request may set (weights,
// coeff). Weights only matter relative to each other and to the penalty mu
// (up to 1e6 with the defaults); measured on the demo arm, a pose weight of
// 1e8 already makes the first QP subproblem too badly scaled to solve (a
// false infeasibility certificate) and a collision coeff of 1e20 overflows
// it, while with every weight up to 1e7 plans ended converged or at a penalty
// limit.
inline constexpr double kMaxWeight = 1e6;

// The most orientation constraints, and the most Cartesian velocity limits,
// a request may carry. Each is a term at every step, and memory grows with
// terms times steps: 10,000 orientation constraints over 1,000 steps (a
// request of 390 KB) took a server to 10.5 GB before its deadline passed.
inline constexpr int kMaxPathConstraints = 32;

// The most waypoints a plan may have (num_steps in [2, kMaxNumSteps]).
inline constexpr int kMaxNumSteps = 1000;

// The most trajectory variables, num_steps x group joints, a plan may have:
// 1,000 steps of an 18-joint PR2, 588 of a 34-joint Atlas. Past it memory
// grows beyond what a server can give one plan: 1,000 steps of a 99-joint
// chain took 9.6 GB. (The QP subproblems have their own limit,
// qp::QpSettings::max_kkt_terms.)
inline constexpr int kMaxTrajectoryVariables = 20'000;

// Joints the URDF gives no velocity limit, and joints a request gives no
// acceleration limit (URDF has none), are timed with these (rad/s and
// rad/s^2, or m/s and m/s^2), as MoveIt's time parameterization does.
inline constexpr double kDefaultMaxVelocity = 1.0;
inline constexpr double kDefaultMaxAcceleration = 1.0;

// How the planned path becomes a motion in time: the time-optimal
// parameterization along it (time_parameterization.h), from rest to rest,
// within the URDF's velocity limits and these acceleration limits.
struct TimingRequest {
  // Per group DOF, > 0 (rad/s^2 or m/s^2); empty: kDefaultMaxAcceleration.
  Eigen::VectorXd max_acceleration;
  double velocity_scaling = 1.0;      // MoveIt's max_velocity_scaling_factor, in (0, 1]
  double acceleration_scaling = 1.0;  // MoveIt's max_acceleration_scaling_factor, in (0, 1]
  // > 0: the timed points are this far apart (in [1e-3, 10] s); 0: one point
  // per waypoint, at the time the motion passes it.
  double control_period_s = 0;
};

// A group's acceleration limits (TimingRequest::max_acceleration) from
// limits per model DOF, NaN where none is given (io::ParseJointLimitsYaml):
// kDefaultMaxAcceleration there, and for every DOF when `per_dof` is empty.
Eigen::VectorXd GroupAccelerationLimits(const Eigen::VectorXd& per_dof,
                                        const std::vector<int>& dofs);

struct PlanRequest {
  std::string group;
  // Start configuration, one value per group DOF; DOFs outside the group are
  // held at `fixed_positions` (full-size; empty: the model's default).
  Eigen::VectorXd start;
  Eigen::VectorXd fixed_positions;
  Goal goal;
  // MoveIt's workspace_parameters: the world box that a planar or floating
  // base's translation stays in (its x and y have no joint limits). Robots
  // without such a base ignore it, as MoveIt does.
  std::optional<Eigen::AlignedBox3d> workspace;
  // Number of waypoints T including start and goal. 11 is the paper's arm
  // setting (Sec. VI-A); swept collision keeps the segments between them
  // safe, so more waypoints buy flexibility, not safety.
  int num_steps = 11;
  double joint_velocity_coeff = 1.0;      // Eq. 2: sum of squared displacements
  double joint_acceleration_coeff = 0.0;  // sum of squared second differences
  // The metres of a translation DOF (a base's x, y, z, a prismatic joint)
  // that count as one radian in those costs and in the SCO trust region:
  // its displacement enters them divided by this, its box is this times
  // the rotational DOFs'. Finite and > 0; unset: the group's reach
  // (DefaultLengthScale, trajectory.h). Groups of rotational DOFs only
  // plan the same either way.
  std::optional<double> length_scale_m;
  // Per-DOF cap on |q(t+1) - q(t)| derived from velocity limits; <= 0 disables.
  double max_step_time_s = 0.0;
  std::vector<OrientationConstraint> orientation_constraints;
  std::vector<CartesianVelocityLimit> cartesian_velocity_limits;
  CollisionOptions collision;
  InitKind init = InitKind::kMultiInit;
  Eigen::MatrixXd initial_trajectory;  // T x K, for kGiven
  TimingRequest timing;
  // Other robots moving in time (a plan in a cell, cell.h): null for a
  // static scene. With them the plan is a plan in time (moving_obstacles.h):
  // every step takes moving->step_s, which caps each joint's step by its
  // velocity limit (times timing.velocity_scaling) in place of
  // max_step_time_s; the validator checks the motion against the others in
  // time; and the result is timed by that schedule, linear in joint space
  // between waypoints (timing.max_acceleration and control_period_s do not
  // apply). Requires continuous collision.
  std::shared_ptr<const MovingObstacles> moving;
  // Threads one plan may use for the multi-init portfolio.
  int threads = 1;
  sco::ScoOptions sco = PlanningScoOptions();
};

// The one validation of a plan request, which Plan runs first and the service
// runs before it queues a plan. Every error is INVALID_ARGUMENT marked with
// the PlanRequest field at fault (FieldOf, e.g. "goal.positions") and a
// message that starts "PlanRequest.<field>:". Reasons: UNKNOWN_GROUP,
// NUM_STEPS_OUT_OF_RANGE, TRAJECTORY_TOO_LARGE, JOINT_COUNT_MISMATCH,
// NON_FINITE_VALUE, OUTSIDE_JOINT_LIMITS, UNKNOWN_LINK, INVALID_WEIGHT,
// TOO_MANY_CONSTRAINTS, INVALID_ORIENTATION_CONSTRAINT, INVALID_LIMIT,
// INVALID_MARGIN, WRONG_TRAJECTORY_SHAPE, INVALID_THREADS,
// INVALID_ACCELERATION_LIMIT, INVALID_SCALING_FACTOR, INVALID_CONTROL_PERIOD
// (fields "timing.<name>"), INVALID_LENGTH_SCALE (field "length_scale_m"),
// INVALID_SCO_OPTIONS (field "sco.<option>").
Status ValidatePlanRequest(const kinematics::RobotModel& model, const PlanRequest& request);

// Where the independent validator found the first contact.
struct Contact {
  // Waypoint index + fraction of the segment; with moving obstacles past
  // the last waypoint while the robot rests at its goal.
  double time = 0;
  std::string link;
  std::string other;  // obstacle id, link name, or "robot/link" of a moving robot
  double depth_m = 0;
};

struct PlanResult {
  std::vector<std::string> joint_names;  // the group's DOFs
  Eigen::MatrixXd trajectory;            // T x K, row t = waypoint t
  // Success = collision_free && within_limits && start exact && goal reached
  // within 1e-3 (rad, or m for pose goals).
  bool success = false;
  bool collision_free = false;  // from the independent FCL validator
  bool within_limits = false;
  std::optional<Contact> first_contact;
  double goal_error = 0;
  // Sums of the L2 segment lengths over the rotational DOFs (rad) and,
  // apart, the translations (m: a base's x, y, z, prismatic joints).
  double path_length_rad = 0;
  double path_length_m = 0;
  // The motion in time (PlanRequest::timing): positions, velocities and
  // accelerations at each time_from_start_s. Its blends (which cut the
  // waypoints' corners by at most 0.01 rad) are what the validator checked
  // along with the waypoints' segments; where a blend would touch an
  // obstacle the motion stops at the waypoints instead.
  TimedPoints timed;
  double duration_s = 0;
  sco::Termination termination = sco::Termination::kIterationLimit;
  std::string message;
  int iterations = 0;
  int qp_solves = 0;
  int qp_iterations = 0;  // Newton steps over every QP solve
  int inits_tried = 0;
  long long narrowphase_calls = 0;           // collision pair computations over all inits
  std::map<std::string, double> violations;  // term name -> largest violation
  // Summed over every init tried (and its refinements).
  std::chrono::duration<double> optimize_time{0};  // sco::Optimize
  std::chrono::duration<double> validate_time{0};  // the FCL validator
  std::chrono::duration<double> timing_time{0};    // the time parameterization
  std::chrono::duration<double> total_time{0};
};

// A scene ready to plan in: the optimizer's broadphase world and the
// validator's FCL world, built from it once. Planning only reads them, so one
// PreparedScene serves any number of plans, concurrent ones included; the
// service keeps one per stored scene. Their cost grows with the meshes (a
// 45,000-triangle mesh: about 0.1 s each), which is why a scene planned in
// more than once is prepared once.
struct PreparedScene {
  // Fails, naming the object, on an invalid scene (see ValidateScene).
  static StatusOr<std::shared_ptr<const PreparedScene>> Build(const collision::Scene& scene);

  collision::CollisionWorld world;
  std::shared_ptr<const collision::ValidatorScene> validator;
};

// The time-optimal motion along `waypoints` (T x K, group DOFs `dofs` of
// `model`) under `timing` and the model's velocity limits; the blends cut
// corners by at most `max_deviation` (0: the motion stops at every
// waypoint). What Plan times its result with, and benchmarks time other
// planners' paths with.
StatusOr<TimedPath> TimeGroupPath(const kinematics::RobotModel& model, const std::vector<int>& dofs,
                                  const Eigen::MatrixXd& waypoints, const TimingRequest& timing,
                                  double max_deviation);

// Receives each SCO iteration; returning false stops the plan (kCancelled).
using ProgressCallback = std::function<bool(const sco::IterationSummary&)>;

class Planner {
 public:
  explicit Planner(std::shared_ptr<const collision::RobotGeometry> robot);

  // Plans `request` in `scene`. Bad input is ValidatePlanRequest's error; not
  // converging is an OK result with an honest termination.
  StatusOr<PlanResult> Plan(const PreparedScene& scene, const PlanRequest& request,
                            const ProgressCallback& progress = {}) const;
  // The same for a single plan in `scene`: prepares it first (its errors are
  // returned), and total_time includes that.
  StatusOr<PlanResult> Plan(const collision::Scene& scene, const PlanRequest& request,
                            const ProgressCallback& progress = {}) const;

  const kinematics::RobotModel& model() const { return *robot_->model; }

 private:
  std::shared_ptr<const collision::RobotGeometry> robot_;
};

}  // namespace trajopt::planning
