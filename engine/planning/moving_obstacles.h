#pragma once
// Other robots that move while a plan runs: the committed motions of a
// cell's other robots (cell.h), seen from the planning robot. A plan with
// moving obstacles is a plan in time: waypoint t happens at
// start_time_s + t * step_s, so the collision term pairs each segment of the
// plan with where the other robots are during that same interval, and the
// motion is timed by that schedule instead of by the time-optimal
// parameterization.

#include <memory>
#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "engine/collision/robot_geometry.h"
#include "engine/common/joint_timeline.h"

namespace trajopt::planning {

struct MovingRobot {
  std::string name;  // contacts name its links "name/link"
  std::shared_ptr<const collision::RobotGeometry> geometry;
  // Its root in the planning robot's world frame.
  Eigen::Isometry3d X_WB = Eigen::Isometry3d::Identity();
  JointTimeline motion = JointTimeline::Resting(Eigen::VectorXd());
};

struct MovingObstacles {
  std::string name;  // the planning robot's, unique among the robots' names
  std::vector<MovingRobot> robots;
  double start_time_s = 0;  // the time of waypoint 0
  double step_s = 0;        // between consecutive waypoints (> 0)
  // The planned robot rests at its last waypoint from the motion's end until
  // this time (at least the end of the last other motion): where it parks
  // must stay clear of the others as they move on.
  double rest_until_s = 0;
};

}  // namespace trajopt::planning
