#pragma once
// The collision constraint of Sec. IV: for every contact the broadphase finds
// within d_check, the hinge |d_safe - sd|+ (Eq. 16), linearized at the
// witness points with the link Jacobians (Eq. 18-19); in continuous mode the
// signed distance is that of the swept hull between consecutive waypoints
// (Eq. 21-27), whose gradient splits between the two waypoints by alpha.

#include <memory>
#include <vector>

#include "engine/collision/robot_checker.h"
#include "engine/planning/moving_obstacles.h"
#include "engine/planning/planner.h"
#include "engine/planning/trajectory.h"
#include "engine/sco/problem.h"

namespace trajopt::planning {

// `checker` must outlive the term; `safety_margins_m` has one d_safe per link.
// In continuous mode each segment is split into sub-segments on which no DOF
// moves more than `max_substep` (rad or m; infinity: the paper's one swept
// hull per segment). The hull of a link's two end poses misses the bulge of
// a long rotation (Eq. 27 bounds it by r phi^2 / 8 with r the distance to the
// axis, which for a base joint is the whole arm), so the planner re-plans
// with sub-segments when the validator finds a contact between waypoints.
//
// `moving` (continuous mode only; null: none) adds the other robots of a
// cell: each sub-segment's swept hulls against theirs over the same
// interval of its schedule, and with `rest_contacts` the last waypoint
// against them until rest_until_s (pointless when the goal is fixed: its
// violation could not change). `moving` must outlive the term.
std::unique_ptr<sco::ConstraintTerm> MakeCollisionConstraint(
    const kinematics::RobotModel& model, const TrajectoryLayout& layout,
    collision::RobotCollisionChecker* checker, const CollisionOptions& options,
    std::vector<double> safety_margins_m, double max_substep,
    const MovingObstacles* moving = nullptr, bool rest_contacts = false);

}  // namespace trajopt::planning
