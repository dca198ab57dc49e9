#pragma once
// Wire (trajopt/v1/humanoid.proto) <-> engine/planning/humanoid_planner.h
// translation, shared by the HumanoidPlanner service and the CLI's
// in-process `trajopt walk`. The shared plan settings are read as Plan
// reads them (FromProto of a v1::PlanRequest); the rest is
// planning::ValidateHumanoidRequest's to check, its errors naming the
// PlanWalkRequest field at fault.

#include <string>

#include <Eigen/Core>

#include "engine/common/status.h"
#include "engine/kinematics/robot_model.h"
#include "engine/planning/humanoid_planner.h"
#include "trajopt/v1/humanoid.pb.h"

namespace trajopt::server {

// What one walk may ask for beyond ValidateHumanoidRequest's bounds: past
// these a phase is INVALID_ARGUMENT / ABOVE_SERVER_LIMIT (each is a term of
// every waypoint of the phase).
inline constexpr int kMaxWalkLinksPerPhase = 32;  // support_links, final_support_links, targets

// The walk of `request` for `model`, `max_acceleration` being the robot's
// (per model DOF, NaN: none) as for Plan. Plan's conversion errors (named as
// PlanWalkRequest spells them), NON_FINITE_VALUE for a target pose,
// ABOVE_SERVER_LIMIT, and nominal_posture's UNKNOWN_JOINT, DUPLICATE_JOINT,
// JOINT_COUNT_MISMATCH. Not validated: see ValidateWalk.
StatusOr<planning::HumanoidRequest> FromProto(const v1::PlanWalkRequest& request,
                                              const kinematics::RobotModel& model,
                                              const Eigen::VectorXd& max_acceleration);

// planning::ValidateHumanoidRequest of `walk` (FromProto of `request`),
// the field of its error as `request` spells it ("plan.costs..." ->
// "costs...", "phases[1].targets.step" -> "phases[1].targets[0].step").
Status ValidateWalk(const kinematics::RobotModel& model, const planning::HumanoidRequest& walk,
                    const v1::PlanWalkRequest& request);

// The result: trajectory, waypoints, phases, success, duration and the
// engine's times (request_id and queue_time are the caller's).
void ToProto(const planning::HumanoidResult& result, v1::PlanWalkResponse* out);

}  // namespace trajopt::server
