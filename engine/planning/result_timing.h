#pragma once
// How a plan's result becomes a motion in time, and the validation that goes
// with it: the time-optimal parameterization of a static-scene plan (its
// blends validated too), or the schedule of a plan in time among moving
// obstacles (validated against them in time). Internal to the planning
// layer.

#include <chrono>
#include <vector>

#include <Eigen/Core>

#include "engine/collision/robot_geometry.h"
#include "engine/collision/validator.h"
#include "engine/planning/resolved_request.h"

namespace trajopt::planning {

// Validates the waypoints of a plan in time (full configurations) against the
// scene and the other robots over the motion and the rest at its goal;
// first_contact.time is in seconds.
StatusOr<collision::ValidationResult> ValidateAmongMoving(
    const collision::RobotGeometry& robot, const PreparedScene& scene,
    const MovingObstacles& moving, const std::vector<Eigen::VectorXd>& waypoints);

// Times `result` (PlanRequest::timing). A collision-free result's blends are
// validated too, since the motion leaves the validated segments there; where
// one would touch, the motion stops at the waypoints instead (no blends), so
// it runs exactly along what was validated. A plan in time is timed on its
// schedule. Returns the time spent validating blends.
StatusOr<std::chrono::steady_clock::duration> TimeResult(const collision::RobotGeometry& robot,
                                                         const PreparedScene& scene,
                                                         const PlanRequest& request,
                                                         const Resolved& r, PlanResult* result);

}  // namespace trajopt::planning
