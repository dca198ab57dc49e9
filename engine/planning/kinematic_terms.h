#pragma once
// Constraint terms on link poses, linearized with the analytic Jacobians of
// engine/kinematics: the pose goal (Eq. 29), the partial orientation
// constraint (Sec. VII-B) and the Cartesian velocity limit (`cart_vel`).

#include <memory>
#include <string>

#include <Eigen/Geometry>

#include "engine/planning/planner.h"
#include "engine/planning/trajectory.h"
#include "engine/sco/problem.h"

namespace trajopt::planning {

// e = W log(X_WT^-1 X_WL) at waypoint `step` (6 equalities: position error in
// the target frame, then the rotation vector), weighted per axis.
std::unique_ptr<sco::ConstraintTerm> MakePoseConstraint(const kinematics::RobotModel& model,
                                                        const TrajectoryLayout& layout, int link,
                                                        const PoseGoal& goal, int step);
// The same at every waypoint of [first_step, last_step], reported as `name`
// (a humanoid's planted foot held at its pose: humanoid_terms.h).
std::unique_ptr<sco::ConstraintTerm> MakePoseConstraint(const kinematics::RobotModel& model,
                                                        const TrajectoryLayout& layout, int link,
                                                        const PoseGoal& goal, int first_step,
                                                        int last_step, std::string name);

// cos(tolerance) - (R_WL axis_L) . direction_W <= 0 at every waypoint after the start.
std::unique_ptr<sco::ConstraintTerm> MakeOrientationConstraint(
    const kinematics::RobotModel& model, const TrajectoryLayout& layout, int link,
    const OrientationConstraint& constraint);

// |p_WL(t+1) - p_WL(t)|_i <= max_step_m for each axis i and segment t.
std::unique_ptr<sco::ConstraintTerm> MakeCartesianVelocityLimit(
    const kinematics::RobotModel& model, const TrajectoryLayout& layout, int link,
    const CartesianVelocityLimit& limit);

}  // namespace trajopt::planning
