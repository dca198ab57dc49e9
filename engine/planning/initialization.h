#pragma once
// Initial trajectories (Sec. VIII): stationary, straight line in joint space,
// and start-waypoint-goal paths for the multi-init portfolio.

#include <functional>
#include <vector>

#include <Eigen/Core>

namespace trajopt::planning {

// T x K trajectory with every waypoint at `start`.
Eigen::MatrixXd StationaryTrajectory(const Eigen::VectorXd& start, int num_steps);

// T x K linear interpolation from `start` to `goal`.
Eigen::MatrixXd StraightLineTrajectory(const Eigen::VectorXd& start, const Eigen::VectorXd& goal,
                                       int num_steps);

// The paper's S-W-G initialization: linear from start to the waypoint over the
// first half of the steps, then from the waypoint to the goal.
Eigen::MatrixXd WaypointTrajectory(const Eigen::VectorXd& start, const Eigen::VectorXd& waypoint,
                                   const Eigen::VectorXd& goal, int num_steps);

// Waypoints for the multi-init portfolio, chosen per problem instead of by
// hand (the paper fixed four per robot; a service cannot): deterministic
// samples around the start-goal midpoint at growing radii, within the limits,
// kept when `collision_free(waypoint)` holds, at most `count` of them, in the
// order tried. A sample at radius r is the midpoint moved r of the way to a
// uniform sample of the limits, so the last radius (1) reaches every corner
// of the box, however far off its centre the midpoint lies (a base's x and y
// in a workspace). `lower`/`upper` are the group's limits (infinite ones are
// treated as +-pi around the midpoint).
std::vector<Eigen::VectorXd> SampleWaypoints(
    const Eigen::VectorXd& start, const Eigen::VectorXd& goal, const Eigen::VectorXd& lower,
    const Eigen::VectorXd& upper, int count,
    const std::function<bool(const Eigen::VectorXd&)>& collision_free);

}  // namespace trajopt::planning
