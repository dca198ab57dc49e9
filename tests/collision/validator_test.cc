#include "engine/collision/validator.h"

#include <thread>

#include <gtest/gtest.h>

#include "engine/collision/robot_checker.h"
#include "engine/kinematics/kinematics_state.h"
#include "tests/support/shared_data.h"

namespace trajopt::collision {
namespace {

using kinematics::RobotModel;

std::shared_ptr<const RobotModel> DemoArm() {
  const std::string dir = trajopt::testing::SourceDir() + "/models/demo_arm/";
  auto source = kinematics::RobotSourceFromFiles(dir + "demo_arm.urdf", dir + "demo_arm.srdf");
  EXPECT_TRUE(source.ok()) << source.status();
  auto model = RobotModel::Load(*source);
  EXPECT_TRUE(model.ok()) << model.status();
  return *model;
}

// A 1 cm wall in the plane y = 0, in front of the arm (x from 0.25 to 0.95).
Scene ThinWall() {
  SceneObject wall;
  wall.id = "wall";
  wall.shape = Box{Eigen::Vector3d(0.7, 0.01, 1.0)};
  wall.X_WO.translation() = Eigen::Vector3d(0.6, 0, 0.7);
  return Scene{{wall}};
}

// The arm leans towards +x (joint_2) and swings about z (joint_1) from one
// side of the wall to the other: clear at both waypoints, through it between.
std::vector<Eigen::VectorXd> SwingThroughWall(const RobotModel& model) {
  Eigen::VectorXd a = model.default_configuration();
  a(*model.FindDof("joint_2")) = 0.8;
  Eigen::VectorXd b = a;
  a(*model.FindDof("joint_1")) = -0.6;
  b(*model.FindDof("joint_1")) = 0.6;
  return {a, b};
}

TEST(ValidateTrajectory, FindsAThinWallCrossedBetweenTwoWaypoints) {
  auto model = DemoArm();
  ASSERT_NE(model, nullptr);
  auto robot = ValidatorRobot::Build(model);
  ASSERT_TRUE(robot.ok()) << robot.status();
  const Scene scene = ThinWall();
  const auto waypoints = SwingThroughWall(*model);

  // Checking only the waypoints misses the wall...
  auto coarse = ValidateTrajectory(**robot, scene, waypoints, {.max_step = 10.0});
  ASSERT_TRUE(coarse.ok()) << coarse.status();
  EXPECT_TRUE(coarse->collision_free);
  EXPECT_EQ(coarse->states_checked, 2);

  // ...the dense check finds it, midway, and says who touched what.
  auto dense = ValidateTrajectory(**robot, scene, waypoints);
  ASSERT_TRUE(dense.ok()) << dense.status();
  EXPECT_FALSE(dense->collision_free);
  EXPECT_TRUE(dense->within_limits);
  ASSERT_TRUE(dense->first_contact.has_value());
  EXPECT_GT(dense->first_contact->time, 0.2);
  EXPECT_LT(dense->first_contact->time, 0.8);
  EXPECT_EQ(dense->first_contact->other, "wall");
  EXPECT_FALSE(dense->first_contact->self);
  EXPECT_GE(dense->first_contact->depth_m, 0.0);
  EXPECT_FALSE(model->FindLink(dense->first_contact->link) == std::nullopt);
  // Stopped at the first contact rather than checking all 241 states.
  EXPECT_LT(dense->states_checked, 241);

  // The optimizer's swept query sees the same crossing (Sec. IV-B).
  auto checker_robot = RobotCollisionModel::Build(model);
  ASSERT_TRUE(checker_robot.ok());
  auto world = CollisionWorld::FromScene(scene);
  ASSERT_TRUE(world.ok());
  RobotCollisionChecker checker(*checker_robot, &*world);
  kinematics::KinematicsState s0(*model), s1(*model);
  kinematics::ForwardKinematics(*model, waypoints[0], &s0);
  kinematics::ForwardKinematics(*model, waypoints[1], &s1);
  EXPECT_FALSE(checker.InCollision(s0));
  EXPECT_FALSE(checker.InCollision(s1));
  std::vector<SweptContact> swept;
  checker.SweptContacts(s0, s1, {.check_distance_m = 0.05}, &swept);
  double deepest = 0;
  for (const auto& c : swept) deepest = std::min(deepest, c.distance_m);
  EXPECT_LT(deepest, -0.01);
}

// One ValidatorScene, read by four threads at once, gives each the verdict a
// scene built for it alone gives.
TEST(ValidateTrajectory, OneSceneServesConcurrentValidations) {
  auto model = DemoArm();
  ASSERT_NE(model, nullptr);
  auto robot = ValidatorRobot::Build(model);
  ASSERT_TRUE(robot.ok()) << robot.status();
  const Scene scene = ThinWall();
  auto shared = ValidatorScene::Build(scene);
  ASSERT_TRUE(shared.ok()) << shared.status();
  const auto through = SwingThroughWall(*model);
  const std::vector<Eigen::VectorXd> beside = {through[0], through[0]};
  const std::vector<std::vector<Eigen::VectorXd>> trajectories = {through, beside, through, beside};
  std::vector<StatusOr<ValidationResult>> verdicts(trajectories.size(), ValidationResult{});
  std::vector<std::thread> threads;
  for (size_t i = 0; i < trajectories.size(); ++i) {
    threads.emplace_back([&, i] {
      for (int repeat = 0; repeat < 20 && verdicts[i].ok(); ++repeat) {
        verdicts[i] = ValidateTrajectory(**robot, **shared, trajectories[i]);
      }
    });
  }
  for (std::thread& t : threads) t.join();
  for (size_t i = 0; i < trajectories.size(); ++i) {
    auto alone = ValidateTrajectory(**robot, scene, trajectories[i]);
    ASSERT_TRUE(alone.ok() && verdicts[i].ok());
    EXPECT_EQ(verdicts[i]->collision_free, i % 2 == 1);
    EXPECT_EQ(verdicts[i]->collision_free, alone->collision_free);
    EXPECT_EQ(verdicts[i]->states_checked, alone->states_checked);
    if (!alone->collision_free) {
      EXPECT_EQ(verdicts[i]->first_contact->time, alone->first_contact->time);
      EXPECT_EQ(verdicts[i]->first_contact->other, "wall");
    }
  }
}

TEST(ValidateTrajectory, ReportsTheFirstWaypointOutsideTheJointLimits) {
  auto model = DemoArm();
  ASSERT_NE(model, nullptr);
  auto robot = ValidatorRobot::Build(model);
  ASSERT_TRUE(robot.ok());
  const int dof = *model->FindDof("joint_4");
  Eigen::MatrixXd waypoints = Eigen::MatrixXd::Zero(3, model->num_dofs());
  waypoints(1, dof) = model->upper_limits()(dof) + 1e-7;  // inside the tolerance
  waypoints(2, dof) = model->upper_limits()(dof) + 0.01;
  auto empty = ValidatorScene::Build(Scene{});
  ASSERT_TRUE(empty.ok()) << empty.status();
  auto verdict = ValidateTrajectory(**robot, **empty, waypoints);
  ASSERT_TRUE(verdict.ok()) << verdict.status();
  EXPECT_FALSE(verdict->within_limits);
  ASSERT_TRUE(verdict->first_limit_violation.has_value());
  EXPECT_EQ(verdict->first_limit_violation->waypoint, 2);
  EXPECT_EQ(verdict->first_limit_violation->joint, "joint_4");
}

TEST(ValidateTrajectory, RejectsMalformedInputWithReasons) {
  auto model = DemoArm();
  ASSERT_NE(model, nullptr);
  auto robot = ValidatorRobot::Build(model);
  ASSERT_TRUE(robot.ok());
  const Eigen::VectorXd q = model->default_configuration();

  auto empty = ValidateTrajectory(**robot, Scene{}, std::vector<Eigen::VectorXd>{});
  EXPECT_EQ(ReasonOf(empty.status()), "EMPTY_TRAJECTORY");

  auto short_row = ValidateTrajectory(**robot, Scene{}, std::vector<Eigen::VectorXd>{q, q.head(2)});
  EXPECT_EQ(ReasonOf(short_row.status()), "TRAJECTORY_SIZE_MISMATCH");
  EXPECT_NE(short_row.status().message().find("waypoint 1"), std::string::npos);

  Eigen::VectorXd nan = q;
  nan(0) = std::numeric_limits<double>::quiet_NaN();
  auto non_finite = ValidateTrajectory(**robot, Scene{}, std::vector<Eigen::VectorXd>{q, nan});
  EXPECT_EQ(ReasonOf(non_finite.status()), "NON_FINITE_VALUE");

  auto bad_step =
      ValidateTrajectory(**robot, Scene{}, std::vector<Eigen::VectorXd>{q}, {.max_step = 0.0});
  EXPECT_EQ(ReasonOf(bad_step.status()), "INVALID_OPTION");

  Scene twice = ThinWall();
  twice.objects.push_back(twice.objects.front());
  auto duplicate = ValidateTrajectory(**robot, twice, std::vector<Eigen::VectorXd>{q});
  EXPECT_EQ(ReasonOf(duplicate.status()), "DUPLICATE_OBJECT_ID");
  EXPECT_NE(duplicate.status().message().find("'wall'"), std::string::npos);
}

}  // namespace
}  // namespace trajopt::collision
