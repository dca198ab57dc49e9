// The demo request and scene (models/demo_arm) agree with the demo robot:
// joint names, limits, and the poses the comments promise.

#include <fstream>

#include <gtest/gtest.h>
#include <yaml-cpp/yaml.h>

#include "engine/kinematics/kinematics_state.h"
#include "engine/kinematics/robot_model.h"
#include "tests/kinematics/kinematics_test_util.h"
#include "tests/support/shared_data.h"

namespace trajopt::kinematics {
namespace {

std::string DemoFile(const std::string& name) {
  return trajopt::testing::SourceDir() + "/models/demo_arm/" + name;
}

// Fills q from parallel name/position lists.
Eigen::VectorXd Configuration(const RobotModel& model, const std::vector<std::string>& names,
                              const std::vector<double>& values) {
  EXPECT_EQ(names.size(), values.size());
  Eigen::VectorXd q = model.default_configuration();
  for (size_t i = 0; i < names.size(); ++i) {
    const auto dof = model.FindDof(names[i]);
    EXPECT_TRUE(dof) << names[i];
    if (!dof) continue;
    EXPECT_GE(values[i], model.lower_limits()(*dof)) << names[i];
    EXPECT_LE(values[i], model.upper_limits()(*dof)) << names[i];
    q(*dof) = values[i];
  }
  return q;
}

TEST(DemoRequest, StartAndGoalNameEveryArmJointWithinLimitsAndPlaceTheTool) {
  auto model = testing::LoadDemoArm();
  ASSERT_NE(model, nullptr);
  const YAML::Node request = YAML::LoadFile(DemoFile("request.yaml"));
  EXPECT_EQ(request["group_name"].as<std::string>(), "arm");
  const Eigen::VectorXd start = Configuration(
      *model, request["start_state"]["joint_state"]["name"].as<std::vector<std::string>>(),
      request["start_state"]["joint_state"]["position"].as<std::vector<double>>());
  std::vector<std::string> names;
  std::vector<double> values;
  for (const auto& c : request["goal_constraints"][0]["joint_constraints"]) {
    names.push_back(c["joint_name"].as<std::string>());
    values.push_back(c["position"].as<double>());
  }
  EXPECT_EQ(names.size(), 7u);
  const Eigen::VectorXd goal = Configuration(*model, names, values);
  KinematicsState state(*model);
  const int tip = *model->FindLink("tool_tip");
  ForwardKinematics(*model, start, &state);
  EXPECT_LE((state.X_WL(tip).translation() - Eigen::Vector3d(0.30, -0.50, 0.30)).norm(), 1e-3);
  EXPECT_LE((state.X_WL(tip).linear().col(2) - Eigen::Vector3d(0, 0, -1)).norm(), 1e-3);
  ForwardKinematics(*model, goal, &state);
  EXPECT_LE((state.X_WL(tip).translation() - Eigen::Vector3d(0.70, 0.0, 0.60)).norm(), 1e-3);
  EXPECT_LE((state.X_WL(tip).linear().col(2) - Eigen::Vector3d(1, 0, 0)).norm(), 1e-3);
}

TEST(DemoScene, IsATableAndAShelfOfBoxesInMoveItFormat) {
  const YAML::Node scene = YAML::LoadFile(DemoFile("scene.yaml"));
  EXPECT_EQ(scene["robot_model_name"].as<std::string>(), "demo_arm");
  const YAML::Node objects = scene["world"]["collision_objects"];
  ASSERT_EQ(objects.size(), 7u);
  for (const auto& o : objects) {
    ASSERT_EQ(o["primitives"].size(), 1u) << o["id"];
    EXPECT_EQ(o["primitives"][0]["type"].as<std::string>(), "box");
    EXPECT_EQ(o["primitives"][0]["dimensions"].as<std::vector<double>>().size(), 3u);
    EXPECT_EQ(o["primitive_poses"][0]["position"].as<std::vector<double>>().size(), 3u);
    EXPECT_EQ(o["primitive_poses"][0]["orientation"].as<std::vector<double>>(),
              (std::vector<double>{0, 0, 0, 1}));
  }
  EXPECT_EQ(objects[0]["id"].as<std::string>(), "table");
}

}  // namespace
}  // namespace trajopt::kinematics
