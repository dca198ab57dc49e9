#pragma once
// A small robot written for the io tests (no meshes, no ../shared): two
// 7-DOF arms ("rightarm", "leftarm", as OpenRAVE names the PR2's manipulators
// in the original TrajOpt problems), a 2-DOF "active" group (the box robot of
// box_cast_test.json) and a 1-DOF "torso" outside every arm.

#include <memory>

#include "engine/kinematics/robot_model.h"

namespace trajopt::io::testing {

// Joint names: r_j0..r_j6, l_j0..l_j6, a_x, a_y, torso; link names r_link0..,
// l_link0.., r_tool (fixed to r_link6). Velocity limit of joint j of an arm:
// 1 + 0.25 j rad/s.
std::shared_ptr<const kinematics::RobotModel> TestRobot();

}  // namespace trajopt::io::testing
