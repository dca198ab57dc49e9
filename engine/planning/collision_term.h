#pragma once
// The collision constraint of Sec. IV: for every contact the broadphase finds
// within d_check, the hinge |d_safe - sd|+ (Eq. 16), linearized at the
// witness points with the link Jacobians (Eq. 18-19); in continuous mode the
// signed distance is that of the swept hull between consecutive waypoints
// (Eq. 21-27), whose gradient splits between the two waypoints by alpha.

#include <memory>
#include <vector>

#include "engine/collision/robot_checker.h"
#include "engine/planning/planner.h"
#include "engine/planning/trajectory.h"
#include "engine/sco/problem.h"

namespace trajopt::planning {

// `checker` must outlive the term; `safety_margins_m` has one d_safe per link.
std::unique_ptr<sco::ConstraintTerm> MakeCollisionConstraint(
    const kinematics::RobotModel& model, const TrajectoryLayout& layout,
    collision::RobotCollisionChecker* checker, const CollisionOptions& options,
    std::vector<double> safety_margins_m);

}  // namespace trajopt::planning
