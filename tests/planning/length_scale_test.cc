// Metres and radians on their own scales: which DOFs translate, the default
// length scale, the costs and trust region it sets, and the path lengths
// reported apart.

#include <cmath>
#include <limits>

#include <gtest/gtest.h>

#include "engine/kinematics/kinematics_state.h"
#include "engine/planning/planner.h"
#include "engine/planning/resolved_request.h"
#include "engine/planning/trajectory.h"
#include "engine/planning/trajectory_problem.h"
#include "tests/support/shared_data.h"

namespace trajopt::planning {
namespace {

// A planar base carrying a lift (prismatic, 0.1 m ahead of the base's
// centre) and one arm link turning about z on it, its tool 0.8 m out.
// Group "whole": x, y, theta, lift, shoulder; "arm": shoulder.
std::shared_ptr<const kinematics::RobotModel> MobileArm() {
  kinematics::RobotSource source;
  source.name = "mobile.urdf";
  source.urdf_xml = R"(<robot name="mobile">
      <link name="body"><collision><geometry><box size="0.4 0.4 0.2"/></geometry></collision></link>
      <link name="mast"/>
      <link name="arm"><collision><origin xyz="0.4 0 0"/>
        <geometry><box size="0.8 0.05 0.05"/></geometry></collision></link>
      <link name="tool"/>
      <joint name="lift" type="prismatic"><parent link="body"/><child link="mast"/>
        <origin xyz="0.1 0 0.3"/><axis xyz="0 0 1"/>
        <limit lower="0" upper="0.3" effort="1" velocity="0.1"/></joint>
      <joint name="shoulder" type="revolute"><parent link="mast"/><child link="arm"/>
        <axis xyz="0 0 1"/><limit lower="-2" upper="2" effort="1" velocity="1"/></joint>
      <joint name="tool_joint" type="fixed"><parent link="arm"/><child link="tool"/>
        <origin xyz="0.8 0 0"/></joint></robot>)";
  source.srdf_xml = R"(<robot name="mobile">
      <virtual_joint name="world_joint" type="planar" parent_frame="world" child_link="body"/>
      <group name="whole"><joint name="world_joint"/><joint name="lift"/><joint name="shoulder"/>
      </group><group name="arm"><joint name="shoulder"/></group></robot>)";
  auto model = kinematics::RobotModel::Load(source);
  EXPECT_TRUE(model.ok()) << model.status();
  return model.ok() ? *model : nullptr;
}

// The whole MobileArm resting at zero, its goal where it starts.
PlanRequest AtRest() {
  PlanRequest request;
  request.group = "whole";
  request.start = Eigen::VectorXd::Zero(5);
  request.goal = JointGoal{request.start};
  return request;
}

Planner PlannerFor(std::shared_ptr<const kinematics::RobotModel> model) {
  auto geometry = collision::RobotGeometry::Build(std::move(model));
  EXPECT_TRUE(geometry.ok()) << geometry.status();
  return Planner(geometry.ok() ? *geometry : nullptr);
}

TEST(LengthScale, TranslationsAreTheBaseAxesAndPrismaticJoints) {
  const auto model = MobileArm();
  ASSERT_NE(model, nullptr);
  const kinematics::Group* whole = model->FindGroup("whole");
  ASSERT_NE(whole, nullptr);
  ASSERT_EQ(whole->dofs.size(), 5u);
  EXPECT_EQ(TranslationDofs(*model, whole->dofs),
            (std::vector<bool>{true, true, false, true, false}));
  // The base's yaw axis is 0.9 m from the tool (the shoulder's, 0.8 m).
  EXPECT_NEAR(DefaultLengthScale(*model, whole->dofs), 0.9, 1e-12);
  EXPECT_NEAR(DefaultLengthScale(*model, model->FindGroup("arm")->dofs), 0.8, 1e-12);
  // Translations only: no lever, a metre counts as a radian.
  EXPECT_EQ(DefaultLengthScale(*model, {whole->dofs[0], whole->dofs[1]}), 1.0);
}

TEST(LengthScale, PathLengthsSplitRadiansFromMetres) {
  Eigen::MatrixXd path(3, 3);
  path << 0, 0, 0,  //
      3, 4, 1,      //
      3, 4, 3;
  const PathLengths split = SplitPathLength(path, {true, true, false});
  EXPECT_DOUBLE_EQ(split.m, 5.0);
  EXPECT_DOUBLE_EQ(split.rad, 3.0);
  // Without translations, PathLength's own sum, bit for bit.
  const Eigen::MatrixXd random = Eigen::MatrixXd::Random(11, 7);
  const PathLengths turns = SplitPathLength(random, std::vector<bool>(7, false));
  EXPECT_EQ(turns.rad, PathLength(random));
  EXPECT_EQ(turns.m, 0.0);
}

TEST(LengthScale, ScalesTranslationsInTheCostsAndTheTrustRegion) {
  const auto model = MobileArm();
  ASSERT_NE(model, nullptr);
  PlanRequest request = AtRest();
  request.num_steps = 5;
  request.collision.enabled = false;
  request.joint_acceleration_coeff = 0.5;
  request.length_scale_m = 0.25;
  auto r = Resolve(*model, request);
  ASSERT_TRUE(r.ok()) << r.status();
  EXPECT_EQ(r->length_scale_m, 0.25);
  const TrajectoryLayout layout(request.num_steps, r->group->dofs, r->fixed_q);
  const sco::Problem problem =
      BuildProblem(*model, request, *r, layout, nullptr, std::numeric_limits<double>::infinity());
  ASSERT_TRUE(problem.Validate().ok());
  const Eigen::MatrixXd P = problem.quadratic_cost();
  for (int k = 0; k < 5; ++k) {
    const bool translation = r->translation[k];
    EXPECT_EQ(problem.trust_region_scale()[layout.var(2, k)], translation ? 0.25 : 1.0) << k;
    // Metres enter the squared velocities and accelerations as metres / 0.25.
    EXPECT_NEAR(P(layout.var(2, k), layout.var(2, k)) / P(layout.var(2, 2), layout.var(2, 2)),
                translation ? 16.0 : 1.0, 1e-12)
        << k;
  }
  // Unset: the group's reach.
  request.length_scale_m.reset();
  EXPECT_NEAR(Resolve(*model, request)->length_scale_m, 0.9, 1e-12);
}

TEST(LengthScale, ABadLengthScaleIsRefusedNamingTheField) {
  const auto model = MobileArm();
  ASSERT_NE(model, nullptr);
  PlanRequest request = AtRest();
  for (double scale : {0.0, -1.0, std::nan(""), std::numeric_limits<double>::infinity()}) {
    request.length_scale_m = scale;
    const Status status = ValidatePlanRequest(*model, request);
    EXPECT_EQ(ReasonOf(status), "INVALID_LENGTH_SCALE") << scale;
    EXPECT_EQ(FieldOf(status), "length_scale_m") << scale;
  }
  request.length_scale_m = 2.0;
  EXPECT_TRUE(ValidatePlanRequest(*model, request).ok());
}

// The tool may reach 0.3 m to its left by driving the base or by turning:
// with metres dear (a short length scale) the plan turns, with metres cheap
// it drives. Either way the base's travel is reported in metres, apart.
TEST(LengthScale, TheScaleTradesBaseTravelAgainstTurning) {
  const auto model = MobileArm();
  ASSERT_NE(model, nullptr);
  const Planner planner = PlannerFor(model);
  PlanRequest request = AtRest();
  PoseGoal goal;
  goal.link = "tool";
  goal.X_WT.translation() = Eigen::Vector3d(0.9, 0.3, 0.3);
  goal.rotation_weights.setZero();
  request.goal = goal;
  request.collision.enabled = false;
  request.init = InitKind::kStationary;
  auto plan = [&](double scale) {
    request.length_scale_m = scale;
    auto result = planner.Plan(collision::Scene{}, request);
    EXPECT_TRUE(result.ok()) << result.status();
    return *result;
  };
  const PlanResult turns = plan(0.1);
  const PlanResult drives = plan(10.0);
  for (const PlanResult* result : {&turns, &drives}) {
    const int T = static_cast<int>(result->trajectory.rows());
    Eigen::VectorXd q = model->default_configuration();
    const auto& dofs = model->FindGroup("whole")->dofs;
    for (int k = 0; k < 5; ++k) q(dofs[k]) = result->trajectory(T - 1, k);
    kinematics::KinematicsState state(*model);
    kinematics::ForwardKinematics(*model, q, &state);
    EXPECT_NEAR(
        (state.X_WL(*model->FindLink("tool")).translation() - goal.X_WT.translation()).norm(), 0,
        1e-3);
    const PathLengths split = SplitPathLength(result->trajectory, {true, true, false, true, false});
    EXPECT_EQ(result->path_length_m, split.m);
    EXPECT_EQ(result->path_length_rad, split.rad);
  }
  EXPECT_GT(drives.path_length_m, 0.25);
  EXPECT_LT(drives.path_length_rad, 0.05);
  EXPECT_LT(turns.path_length_m, 0.1);
  EXPECT_GT(turns.path_length_rad, 0.2);
}

// A group of rotational joints plans bit for bit alike whatever the scale.
TEST(LengthScale, RotationalGroupsIgnoreIt) {
  const std::string dir = testing::SourceDir() + "/models/demo_arm";
  auto source = kinematics::RobotSourceFromFiles(dir + "/demo_arm.urdf", dir + "/demo_arm.srdf");
  ASSERT_TRUE(source.ok()) << source.status();
  auto model = kinematics::RobotModel::Load(*source);
  ASSERT_TRUE(model.ok()) << model.status();
  const Planner planner = PlannerFor(*model);
  PlanRequest request;
  request.group = "arm";
  request.start = (*model)->FindGroupState("arm", "home")->values;
  Eigen::VectorXd goal = request.start;
  request.start(0) = -1.0;
  goal(0) = 1.0;
  goal(2) += 0.5;
  request.goal = JointGoal{goal};
  request.init = InitKind::kStationary;
  auto by_default = planner.Plan(collision::Scene{}, request);
  request.length_scale_m = 7.0;
  auto scaled = planner.Plan(collision::Scene{}, request);
  ASSERT_TRUE(by_default.ok() && scaled.ok());
  EXPECT_TRUE(by_default->success) << by_default->message;
  EXPECT_EQ(by_default->trajectory, scaled->trajectory);
  EXPECT_EQ(by_default->iterations, scaled->iterations);
  EXPECT_EQ(by_default->path_length_rad, PathLength(by_default->trajectory));
  EXPECT_EQ(by_default->path_length_m, 0.0);
}

}  // namespace
}  // namespace trajopt::planning
