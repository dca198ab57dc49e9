#pragma once
// The original TrajOpt problem format (joschu/trajopt, JSON):
//
//   {"basic_info": {"n_steps": 10, "manip": "rightarm", "start_fixed": true},
//    "costs": [{"type": "joint_vel", "params": {"coeffs": [1]}},
//              {"type": "collision", "params": {"coeffs": [20], "dist_pen": [0.025]}}],
//    "constraints": [{"type": "joint", "params": {"vals": [...]}}],
//    "init_info": {"type": "given_traj", "data": [[...], ...]}}
//
// Term types and how they map onto planning::PlanRequest:
//   joint_vel (cost)               joint_velocity_coeff (coeffs: one value, or
//                                  one per DOF, all equal); absent: 0
//   collision (cost or constraint) collision: coeffs -> coeff, dist_pen ->
//                                  safety_margin_m (one value or one per step,
//                                  all equal), continuous (default true);
//                                  absent: collision disabled
//   joint, joint_pos (constraint)  JointGoal (vals), at the last step
//   pose (constraint)              PoseGoal: xyz, wxyz (w first), link,
//                                  pos_coeffs, rot_coeffs; at the last step
//   joint_vel_limits (constraint)  max_step_time_s: vals must be the URDF
//                                  velocity limits times one step time
//   cart_vel (constraint)          CartesianVelocityLimit: link, max_displacement
// init_info: stationary | straight_line (endpoint) | given_traj (data, whose
// first row is the start). The start of stationary and straight_line
// problems is the robot's current state, which the file does not hold: pass
// it in TrajOptJsonOptions::start.
//
// Anything else is rejected, naming the field: unknown keys, unknown term
// types, soft goals (pose / joint_pos costs), terms on a subset of steps,
// start_fixed false. Reasons: TRAJOPT_JSON_PARSE_ERROR (not JSON),
// TRAJOPT_JSON_INVALID_FIELD (malformed or inconsistent),
// TRAJOPT_JSON_UNSUPPORTED (valid TrajOpt, no PlanRequest counterpart).
// Messages start with the source name and the field path, e.g.
//   "point_normal1.json: basic_info.num_timesteps: unknown field".

#include <optional>
#include <string>
#include <string_view>

#include <Eigen/Core>

#include "engine/common/status.h"
#include "engine/kinematics/robot_model.h"
#include "engine/planning/planner.h"

namespace trajopt::io {

struct TrajOptJsonOptions {
  // The SRDF group to plan; empty: basic_info.manip. OpenRAVE manipulator
  // names ("rightarm") differ from SRDF group names ("right_arm").
  std::string group;
  // Start (one value per group DOF) for init types whose file gives none.
  std::optional<Eigen::VectorXd> start;
};

// Parses a problem for `model` (group and link names and sizes are checked
// against it). `source` names the document in errors.
StatusOr<planning::PlanRequest> ParseTrajOptJson(std::string_view json, std::string_view source,
                                                 const kinematics::RobotModel& model,
                                                 const TrajOptJsonOptions& options = {});
StatusOr<planning::PlanRequest> LoadTrajOptJson(const std::string& path,
                                                const kinematics::RobotModel& model,
                                                const TrajOptJsonOptions& options = {});

// Writes `request` in the same format, so that ParseTrajOptJson(ToTrajOptJson(r))
// gives back r's problem. Solver settings (sco, threads) are not part of a
// problem and are not written. Fields the format cannot express are an error
// with reason TRAJOPT_JSON_UNSUPPORTED naming the field: orientation
// constraints, joint acceleration cost, multi-init, self_collision off,
// per-link margins, a non-default check distance, held DOFs off the model
// default.
StatusOr<std::string> ToTrajOptJson(const planning::PlanRequest& request,
                                    const kinematics::RobotModel& model);

}  // namespace trajopt::io
