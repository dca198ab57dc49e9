#pragma once
// The trajectory optimization problem of one plan request (Sec. V), and how
// far a trajectory ends from the request's goal. Internal to the planning
// layer.

#include "engine/collision/robot_checker.h"
#include "engine/planning/resolved_request.h"
#include "engine/planning/trajectory.h"
#include "engine/sco/problem.h"

namespace trajopt::planning {

// Velocity and acceleration costs exact in the QP (translations in
// r.length_scale_m, as the trust region), limits and the fixed start
// (and joint goal) as bounds, everything else as penalized constraint terms;
// `checker` (which must outlive the problem) and `max_substep` go to the
// collision term.
sco::Problem BuildProblem(const kinematics::RobotModel& model, const PlanRequest& request,
                          const Resolved& r, const TrajectoryLayout& layout,
                          collision::RobotCollisionChecker* checker, double max_substep);

// The distance of the last waypoint from the goal: joint error (rad) or the
// larger of position (m) and rotation (rad) errors.
double GoalError(const kinematics::RobotModel& model, const PlanRequest& request, const Resolved& r,
                 const TrajectoryLayout& layout, const Eigen::VectorXd& x);

}  // namespace trajopt::planning
