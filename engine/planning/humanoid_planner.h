#pragma once
// Statically stable humanoid motion (paper Sec. VII-A): a sequence of phases,
// each with the links the robot stands on and the link poses it must reach,
// planned one after another from where the last one ended, as one
// trajectory of the whole body and its floating base.
//
// In every phase the support links are held at the pose the phase starts
// them in (the planted feet), the ground projection of the whole-body
// centre of mass (from the URDF inertials) stays a margin inside the convex
// hull of their contact points (k half-planes: k linear inequalities on the
// COM), the targets are reached at their steps (the swing foot's footstep, a
// hand on a button), and collision and self-collision are avoided as for
// arms (the shared PlanRequest's collision options). The paper's four phases
// per step are, for a right step: both feet planted with the COM ending over
// the left foot (final_support_links), the left foot planted with the right
// foot's footstep as a target, then the same for the left foot.
//
// The floating base is the model's kFloating base (x, y, z, then yaw, pitch,
// roll): not the paper's axis-angle increment, but without its singularity
// (pitch +-90 deg) anywhere a walking or ducking pelvis goes, and with the
// FK, Jacobians, limits and validator of every other DOF.

#include <chrono>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "engine/collision/robot_geometry.h"
#include "engine/planning/planner.h"

namespace trajopt::planning {

// A link pose to reach at one waypoint of a phase (PoseGoal's error: the
// weighted log-map error, e.g. rotation weights 0 for a fingertip on a button).
struct PoseTarget {
  PoseGoal pose;
  int step = -1;  // waypoint of the phase in [1, num_steps - 1]; -1: the last
};

struct HumanoidPhase {
  std::string name;  // in results and messages, e.g. "swing r_foot"
  // Held at their pose at the phase's start; the COM stays over their polygon.
  std::vector<std::string> support_links;
  // At the phase's last waypoint the COM is over these links' polygon as
  // well (where the next phase stands); each must be a support link. Empty:
  // none.
  std::vector<std::string> final_support_links;
  std::vector<PoseTarget> targets;
};

// The most phases a request may have (64 footsteps of two phases each fill
// 128; the trajectory grows with phases times num_steps).
inline constexpr int kMaxHumanoidPhases = 256;

struct HumanoidRequest {
  // What every phase shares: group (with the base DOFs to walk), start (the
  // first phase's), fixed_positions, num_steps (per phase), the velocity
  // and acceleration costs and step limits, collision, sco (its time_limit
  // bounds each phase) and timing (each phase's motion in time, as Plan's).
  // Its goal, init, moving and threads are not used: each phase starts
  // stationary where the last ended and reaches its targets.
  PlanRequest plan;
  std::vector<HumanoidPhase> phases;
  // The COM's ground projection keeps this far inside the support polygon
  // (m, in [0, 0.5)); the states between waypoints rely on it.
  double stability_margin_m = 0.02;
  // posture_coeff * sum over waypoints t >= 1 and group DOFs k of
  // (q_tk - nominal_posture_k)^2, for the DOFs whose nominal value is not
  // NaN (the base's is): keeps the knees bent and the arms in, away from the
  // straight-leg singularity where the COM can no longer shift. Empty: none.
  Eigen::VectorXd nominal_posture;
  double posture_coeff = 0;
};

// Validates `request` against `model`: PlanRequest's errors for the shared
// settings (fields "plan.<field>"), and fields "phases[i].<field>" with
// NO_PHASES, TOO_MANY_PHASES, NO_SUPPORT_LINKS, UNKNOWN_LINK,
// NO_CONTACT_POINTS, FINAL_SUPPORT_NOT_PLANTED, INVALID_STEP, INVALID_WEIGHT,
// NON_FINITE_VALUE (target poses), DEGENERATE_SUPPORT; "stability_margin_m"
// INVALID_MARGIN; "nominal_posture" JOINT_COUNT_MISMATCH; "posture_coeff"
// INVALID_WEIGHT; "plan.group" NO_INERTIALS (the model has no mass);
// "plan.start" START_NOT_STABLE (the COM is outside the first phase's
// support polygon).
Status ValidateHumanoidRequest(const kinematics::RobotModel& model, const HumanoidRequest& request);

// Success = collision-free and within limits by the validator, every
// support link within 1 mm and 0.01 rad of its planted pose at every
// waypoint, the COM inside the support polygon at every waypoint and at the
// states interpolated between them, and every target within 1e-3 (m, rad) on
// its weighted axes.
struct HumanoidPhaseResult {
  std::string name;
  int first_waypoint = 0;  // its start's row in HumanoidResult::trajectory
  bool success = false;
  bool collision_free = false;
  bool within_limits = false;
  std::optional<Contact> first_contact;         // time: waypoint of the phase + fraction
  double hold_error_m = 0, hold_error_rad = 0;  // the largest over support links and waypoints
  // The smallest depth of the COM inside the support polygon over the
  // waypoints and interpolated states (negative: outside).
  double min_stability_depth_m = 0;
  double target_error = 0;  // the largest over targets (m or rad)
  sco::Termination termination = sco::Termination::kIterationLimit;
  std::string message;
  int iterations = 0;
  std::map<std::string, double> violations;  // term name -> largest violation
  // Its motion in time: rows first_point to the next phase's first_point of
  // HumanoidResult::timed (the boundary row is shared), from start_time_s
  // for duration_s, at rest at both ends.
  int first_point = 0;
  double start_time_s = 0;
  double duration_s = 0;
  std::chrono::duration<double> wall_time{0};
  std::chrono::duration<double> cpu_time{0};  // of the planning thread
};

struct HumanoidResult {
  std::vector<std::string> joint_names;  // the group's DOFs
  // Phase i spans rows phases[i].first_waypoint to phases[i + 1].first_waypoint
  // (the boundary row is shared); only the phases planned are here.
  Eigen::MatrixXd trajectory;
  bool success = false;  // every phase planned and a success
  // Planned in order; planning stops after the first phase that fails.
  std::vector<HumanoidPhaseResult> phases;
  // The planned phases' motions one after another, each timed as Plan
  // times its result (PlanRequest::timing: the time-optimal motion along
  // its waypoints from rest to rest, its blends validated against collision
  // and the motion stopping at the waypoints where one would touch), so the
  // robot rests at every phase boundary. The blends cut the waypoints'
  // corners by at most 0.01 rad and are not re-checked for stability or
  // the holds, which the waypoints and the segments between them are. Times are strictly increasing: a
  // phase's first point is the last one's end, and a point the motion
  // reaches no later than the one before (a duplicate waypoint's) is left
  // out. With timing.control_period_s the points are that far apart within
  // each phase, with a phase's end as a point of its own.
  TimedPoints timed;
  double duration_s = 0;
  std::chrono::duration<double> wall_time{0};
  std::chrono::duration<double> cpu_time{0};
  std::chrono::duration<double> timing_time{0};  // the time parameterization, within wall_time
};

// Plans `request` for `robot` in `scene`. Bad input is
// ValidateHumanoidRequest's error; a phase that fails is an OK result.
StatusOr<HumanoidResult> PlanHumanoid(const collision::RobotGeometry& robot,
                                      const PreparedScene& scene, const HumanoidRequest& request,
                                      const ProgressCallback& progress = {});

}  // namespace trajopt::planning
