// Forward kinematics against transforms composed by hand, and analytic
// Jacobians against central finite differences.

#include <cmath>

#include <gtest/gtest.h>
#include <Eigen/Geometry>

#include "engine/kinematics/kinematics_state.h"
#include "engine/kinematics/robot_model.h"
#include "tests/kinematics/kinematics_test_util.h"
#include "tests/support/shared_data.h"

namespace trajopt::kinematics {
namespace {

using testing::ExpectJacobiansMatchFiniteDifferences;
using testing::LoadDemoArm;
using testing::RandomConfiguration;
using testing::SourceFromStrings;
using testing::Urdf;

// URDF origin: translation, then fixed-axis roll-pitch-yaw (Rz Ry Rx).
Eigen::Isometry3d Origin(double x, double y, double z, double roll, double pitch, double yaw) {
  Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
  X.translate(Eigen::Vector3d(x, y, z));
  X.rotate(Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()) *
           Eigen::AngleAxisd(pitch, Eigen::Vector3d::UnitY()) *
           Eigen::AngleAxisd(roll, Eigen::Vector3d::UnitX()));
  return X;
}

Eigen::Isometry3d RotZ(double angle) {
  return Eigen::Isometry3d(Eigen::AngleAxisd(angle, Eigen::Vector3d::UnitZ()));
}

std::shared_ptr<const RobotModel> LoadPanda(const std::string& urdf, const LoadOptions& options) {
  auto source = RobotSourceFromFiles(urdf, "");
  EXPECT_TRUE(source.ok()) << source.status();
  auto model = RobotModel::Load(*source, options);
  EXPECT_TRUE(model.ok()) << model.status();
  return model.ok() ? *model : nullptr;
}

TEST(ForwardKinematics, MatchesPandaUrdfOriginsComposedByHand) {
  TRAJOPT_REQUIRE_SHARED(urdf, "robots/panda/panda.urdf");
  auto model = LoadPanda(urdf, {});
  ASSERT_NE(model, nullptr);
  ASSERT_EQ(model->num_dofs(), 7);
  // panda.urdf, joints 1-7: origin xyz and rpy, all rotating about local z.
  const double h = 1.57079632679;
  const Eigen::Isometry3d origins[7] = {
      Origin(0, 0, 0.333, 0, 0, 0),        Origin(0, 0, 0, -h, 0, 0),
      Origin(0, -0.316, 0, h, 0, 0),       Origin(0.0825, 0, 0, h, 0, 0),
      Origin(-0.0825, 0.384, 0, -h, 0, 0), Origin(0, 0, 0, h, 0, 0),
      Origin(0.088, 0, 0, h, 0, 0)};
  KinematicsState state(*model);
  const Eigen::VectorXd configurations[] = {
      Eigen::VectorXd::Zero(7),
      (Eigen::VectorXd(7) << 0, -0.785, 0, -2.356, 0, 1.571, 0.785).finished(),
      (Eigen::VectorXd(7) << 1.2, 0.4, -2.1, -1.3, 2.5, 3.1, -2.7).finished(),
      RandomConfiguration(*model, 7), RandomConfiguration(*model, 8)};
  for (const Eigen::VectorXd& q : configurations) {
    ForwardKinematics(*model, q, &state);
    EXPECT_EQ(state.q(), q);
    Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
    for (int i = 0; i < 7; ++i) {
      X = X * origins[i] * RotZ(q(i));
      const auto link = model->FindLink("panda_link" + std::to_string(i + 1));
      ASSERT_TRUE(link);
      EXPECT_LE((state.X_WL(*link).matrix() - X.matrix()).cwiseAbs().maxCoeff(), 1e-9)
          << "panda_link" << i + 1 << " at q = " << q.transpose();
    }
    const Eigen::Isometry3d X_W8 = X * Origin(0, 0, 0.107, 0, 0, 0);
    const Eigen::Isometry3d X_WH = X_W8 * Origin(0, 0, 0, 0, 0, -0.785398163397);
    const Eigen::Isometry3d X_WT = X_WH * Origin(0, 0, 0.105, 0, 0, 0);
    EXPECT_LE((state.X_WL(*model->FindLink("panda_link8")).matrix() - X_W8.matrix())
                  .cwiseAbs()
                  .maxCoeff(),
              1e-9);
    EXPECT_LE(
        (state.X_WL(*model->FindLink("panda_hand")).matrix() - X_WH.matrix()).cwiseAbs().maxCoeff(),
        1e-9);
    EXPECT_LE((state.X_WL(*model->FindLink("panda_grasptarget")).matrix() - X_WT.matrix())
                  .cwiseAbs()
                  .maxCoeff(),
              1e-9);
  }
}

TEST(ForwardKinematics, PutsJointAxesAndPositionsInWorld) {
  auto model = LoadDemoArm();
  ASSERT_NE(model, nullptr);
  KinematicsState state(*model);
  Eigen::VectorXd q = Eigen::VectorXd::Zero(7);
  q(0) = M_PI / 2;  // joint_1 turns the y axis of joint_2 into -x
  ForwardKinematics(*model, q, &state);
  const int j2 = model->dof_joint(*model->FindDof("joint_2"));
  EXPECT_TRUE(state.p_WJ(j2).isApprox(Eigen::Vector3d(0, 0, 0.30), 1e-12));
  EXPECT_TRUE(state.axis_W(j2).isApprox(Eigen::Vector3d(-1, 0, 0), 1e-12));
  // Upright at zero: the tool tip is straight above the base.
  const auto tip = model->FindLink("tool_tip");
  ASSERT_TRUE(tip);
  EXPECT_TRUE(state.X_WL(*tip).translation().isApprox(Eigen::Vector3d(0, 0, 1.24), 1e-12));
}

TEST(Jacobians, MatchFiniteDifferencesOnPandaAtRandomConfigurations) {
  TRAJOPT_REQUIRE_SHARED(urdf, "robots/panda/panda.urdf");
  auto model = LoadPanda(urdf, {});
  ASSERT_NE(model, nullptr);
  for (unsigned seed = 1; seed <= 5; ++seed) {
    ExpectJacobiansMatchFiniteDifferences(*model, RandomConfiguration(*model, seed));
  }
}

TEST(Jacobians, MatchFiniteDifferencesOnPandaWithPlanarAndFloatingBases) {
  TRAJOPT_REQUIRE_SHARED(urdf, "robots/panda/panda.urdf");
  for (BaseJoint base : {BaseJoint::kPlanar, BaseJoint::kFloating}) {
    auto model = LoadPanda(urdf, {.base = base});
    ASSERT_NE(model, nullptr);
    EXPECT_EQ(model->num_dofs(), base == BaseJoint::kPlanar ? 10 : 13);
    for (unsigned seed = 1; seed <= 3; ++seed) {
      ExpectJacobiansMatchFiniteDifferences(*model, RandomConfiguration(*model, seed));
    }
  }
}

TEST(Jacobians, MatchFiniteDifferencesOnDemoArmWithEveryBase) {
  for (BaseJoint base : {BaseJoint::kNone, BaseJoint::kPlanar, BaseJoint::kFloating}) {
    auto model = LoadDemoArm({.base = base});
    ASSERT_NE(model, nullptr);
    for (unsigned seed = 1; seed <= 5; ++seed) {
      ExpectJacobiansMatchFiniteDifferences(*model, RandomConfiguration(*model, seed));
    }
  }
}

TEST(Jacobians, ColumnsOfDofsThatDoNotMoveTheLinkAreZero) {
  auto model = LoadDemoArm();
  ASSERT_NE(model, nullptr);
  KinematicsState state(*model);
  ForwardKinematics(*model, RandomConfiguration(*model, 3), &state);
  const int link_3 = *model->FindLink("link_3");
  EXPECT_EQ(model->supporting_dofs(link_3), (std::vector<int>{0, 1, 2}));
  Eigen::MatrixXd J(6, 7);
  FrameJacobian(*model, state, link_3, J);
  EXPECT_EQ(J.rightCols(4), Eigen::MatrixXd::Zero(6, 4));
  EXPECT_GT(J.leftCols(3).norm(), 0.1);
}

TEST(VirtualBase, FloatingBaseUsesTranslationThenYawPitchRoll) {
  auto model = LoadDemoArm({.base = BaseJoint::kFloating});
  ASSERT_NE(model, nullptr);
  ASSERT_EQ(model->num_dofs(), 13);
  const char* names[] = {"base_x", "base_y", "base_z", "base_yaw", "base_pitch", "base_roll"};
  for (int d = 0; d < 6; ++d) {
    EXPECT_EQ(model->dof_name(d), names[d]);
    EXPECT_TRUE(model->joints()[model->dof_joint(d)].is_virtual);
    EXPECT_EQ(model->lower_limits()(d), -std::numeric_limits<double>::infinity());
  }
  EXPECT_EQ(model->dof_name(6), "joint_1");
  EXPECT_EQ(model->links()[0].name, "base_link_base");
  EXPECT_TRUE(model->FindLink("base_link_base_x"));
  KinematicsState state(*model);
  Eigen::VectorXd q = Eigen::VectorXd::Zero(13);
  q.head<6>() << 0.5, -0.25, 1.0, 0.3, -0.2, 0.7;
  ForwardKinematics(*model, q, &state);
  const Eigen::Isometry3d X_WB = state.X_WL(*model->FindLink("base_link"));
  const Eigen::Matrix3d R = (Eigen::AngleAxisd(0.3, Eigen::Vector3d::UnitZ()) *
                             Eigen::AngleAxisd(-0.2, Eigen::Vector3d::UnitY()) *
                             Eigen::AngleAxisd(0.7, Eigen::Vector3d::UnitX()))
                                .toRotationMatrix();
  EXPECT_TRUE(X_WB.translation().isApprox(Eigen::Vector3d(0.5, -0.25, 1.0), 1e-12));
  EXPECT_LE((X_WB.linear() - R).cwiseAbs().maxCoeff(), 1e-12);
}

TEST(VirtualBase, PlanarBaseMovesInTheGroundPlane) {
  auto model = LoadDemoArm({.base = BaseJoint::kPlanar});
  ASSERT_NE(model, nullptr);
  ASSERT_EQ(model->num_dofs(), 10);
  EXPECT_EQ(model->dof_name(0), "base_x");
  EXPECT_EQ(model->dof_name(1), "base_y");
  EXPECT_EQ(model->dof_name(2), "base_yaw");
  KinematicsState state(*model);
  Eigen::VectorXd q = Eigen::VectorXd::Zero(10);
  q.head<3>() << 1.0, 2.0, M_PI / 2;
  ForwardKinematics(*model, q, &state);
  const Eigen::Isometry3d X_WB = state.X_WL(*model->FindLink("base_link"));
  EXPECT_TRUE(X_WB.translation().isApprox(Eigen::Vector3d(1, 2, 0), 1e-12));
  EXPECT_TRUE((X_WB.linear() * Eigen::Vector3d::UnitX()).isApprox(Eigen::Vector3d::UnitY(), 1e-12));
}

// A prismatic slider, a revolute joint that mimics it, and URDF floating and
// planar joints inside the tree.
const char* kMixedJoints = R"(
  <link name="root"/>
  <link name="slider"/>
  <link name="follower"/>
  <link name="free"/>
  <link name="cart"/>
  <joint name="slide" type="prismatic">
    <parent link="root"/><child link="slider"/>
    <origin xyz="0.1 0 0.2" rpy="0 0.3 0"/><axis xyz="1 1 0"/>
    <limit lower="-0.5" upper="0.5" effort="1" velocity="0.4"/>
  </joint>
  <joint name="follow" type="revolute">
    <parent link="slider"/><child link="follower"/>
    <origin xyz="0 0.2 0" rpy="0.2 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-3" upper="3" effort="1" velocity="1"/>
    <mimic joint="slide" multiplier="2.0" offset="0.1"/>
  </joint>
  <joint name="float" type="floating">
    <parent link="follower"/><child link="free"/>
    <origin xyz="0 0 0.3" rpy="0 0 0.5"/>
  </joint>
  <joint name="plane" type="planar">
    <parent link="free"/><child link="cart"/>
    <origin xyz="0.1 0 0" rpy="0 0 0"/><axis xyz="0 0 1"/>
  </joint>
)";

TEST(MixedJoints, MimicFollowsItsMasterAndFloatingAndPlanarJointsExpand) {
  auto model = RobotModel::Load(SourceFromStrings(Urdf(kMixedJoints)));
  ASSERT_TRUE(model.ok()) << model.status();
  const RobotModel& m = **model;
  // slide, then float_x .. float_roll, then plane_x, plane_y, plane_yaw.
  ASSERT_EQ(m.num_dofs(), 1 + 6 + 3);
  EXPECT_EQ(m.dof_name(0), "slide");
  EXPECT_EQ(m.dof_name(1), "float_x");
  EXPECT_EQ(m.dof_name(9), "plane_yaw");
  EXPECT_TRUE(m.FindLink("free_float_x"));
  EXPECT_FALSE(m.FindDof("follow"));
  EXPECT_DOUBLE_EQ(m.velocity_limits()(0), 0.4);
  EXPECT_EQ(m.velocity_limits()(1), std::numeric_limits<double>::infinity());
  const int follower = *m.FindLink("follower");
  EXPECT_EQ(m.supporting_dofs(follower), std::vector<int>{0});
  KinematicsState state(m);
  Eigen::VectorXd q = Eigen::VectorXd::Zero(m.num_dofs());
  q(0) = 0.25;
  ForwardKinematics(m, q, &state);
  const Eigen::Isometry3d X_WS = Origin(0.1, 0, 0.2, 0, 0.3, 0) *
                                 Eigen::Translation3d(0.25 * Eigen::Vector3d(1, 1, 0).normalized());
  const Eigen::Isometry3d X_WF = X_WS * Origin(0, 0.2, 0, 0.2, 0, 0) * RotZ(2.0 * 0.25 + 0.1);
  EXPECT_LE((state.X_WL(follower).matrix() - X_WF.matrix()).cwiseAbs().maxCoeff(), 1e-12);
  for (unsigned seed = 1; seed <= 5; ++seed) {
    ExpectJacobiansMatchFiniteDifferences(m, RandomConfiguration(m, seed));
  }
}

}  // namespace
}  // namespace trajopt::kinematics
