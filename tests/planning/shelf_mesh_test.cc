// Planning into a shelf given as ONE concave mesh: with the optimizer's
// model of it decomposed into convex pieces the tool reaches into the
// cavity; with the convex hull only, the goal lies inside a solid block and
// the optimizer's collision constraint cannot be met. Either way the
// validator checks the mesh's own triangles.

#include <gtest/gtest.h>

#include "engine/kinematics/kinematics_state.h"
#include "engine/planning/planner.h"
#include "tests/collision/shelf_mesh.h"
#include "tests/support/shared_data.h"

namespace trajopt::planning {
namespace {

std::shared_ptr<const kinematics::RobotModel> LoadDemoArm() {
  const std::string dir = testing::SourceDir() + "/models/demo_arm";
  auto source = kinematics::RobotSourceFromFiles(dir + "/demo_arm.urdf", dir + "/demo_arm.srdf");
  EXPECT_TRUE(source.ok()) << source.status();
  if (!source.ok()) return nullptr;
  auto model = kinematics::RobotModel::Load(*source);
  EXPECT_TRUE(model.ok()) << model.status();
  return model.ok() ? *model : nullptr;
}

// The world position of the demo arm's tool tip at the group configuration `arm`.
Eigen::Vector3d TipAt(const kinematics::RobotModel& model, const Eigen::VectorXd& arm) {
  Eigen::VectorXd q = model.default_configuration();
  const auto* group = model.FindGroup("arm");
  for (size_t k = 0; k < group->dofs.size(); ++k) q(group->dofs[k]) = arm(k);
  kinematics::KinematicsState state(model);
  kinematics::ForwardKinematics(model, q, &state);
  return state.X_WL(*model.FindLink("tool_tip")).translation();
}

// The shelf stood on its side, so that its boards are walls either side of
// the tool at home and its opening faces where the tool swings in from
// (joint_1 turning from -1 to 0 moves the tip towards +y); the cavity's
// centre is at the tip.
collision::Scene ShelfAroundTheTip(const Eigen::Vector3d& p_WT, collision::MeshModel model) {
  const testing::ShelfSize size{
      .depth_m = 0.3, .height_m = 0.3, .width_m = 0.1, .thickness_m = 0.02};
  collision::SceneObject shelf;
  shelf.id = "shelf";
  shelf.shape = testing::ShelfMesh(size);
  shelf.mesh_model = model;
  // Shelf axes in the world: x (to the opening) -> -y, y (extrusion) -> z,
  // z (across the boards) -> -x.
  Eigen::Matrix3d R_WS;
  R_WS.col(0) = -Eigen::Vector3d::UnitY();
  R_WS.col(1) = Eigen::Vector3d::UnitZ();
  R_WS.col(2) = -Eigen::Vector3d::UnitX();
  shelf.X_WO.linear() = R_WS;
  const Eigen::Vector3d p_SC((size.thickness_m + size.depth_m) / 2, 0, size.height_m / 2);
  shelf.X_WO.translation() = p_WT - R_WS * p_SC;
  return collision::Scene{{shelf}};
}

TEST(ShelfMesh, APlanIntoOneShelfMeshNeedsItsConvexDecomposition) {
  const auto model = LoadDemoArm();
  ASSERT_NE(model, nullptr);
  auto geometry = collision::RobotGeometry::Build(model);
  ASSERT_TRUE(geometry.ok()) << geometry.status();
  const Planner planner(*geometry);

  PlanRequest request;
  request.group = "arm";
  const Eigen::VectorXd home = model->FindGroupState("arm", "home")->values;
  request.start = home;
  request.start(0) = -1.0;
  request.goal = JointGoal{home};
  request.num_steps = 10;
  request.init = InitKind::kStraightLine;

  const Eigen::Vector3d p_WT = TipAt(*model, home);
  auto decomposed = planner.Plan(ShelfAroundTheTip(p_WT, collision::MeshModel::kAuto), request);
  ASSERT_TRUE(decomposed.ok()) << decomposed.status();
  EXPECT_TRUE(decomposed->success) << decomposed->message;
  EXPECT_TRUE(decomposed->collision_free);
  EXPECT_LE(decomposed->violations.at("collision"), request.sco.constraint_tolerance);

  // The hull is a solid block around the goal: the optimizer cannot satisfy
  // its collision constraint (the goal is fixed inside it). The validator
  // still checks the triangles, which the straight line does not touch.
  auto hull = planner.Plan(ShelfAroundTheTip(p_WT, collision::MeshModel::kHull), request);
  ASSERT_TRUE(hull.ok()) << hull.status();
  EXPECT_GT(hull->violations.at("collision"), 0.05) << hull->message;
  EXPECT_NE(hull->termination, sco::Termination::kConverged);
}

}  // namespace
}  // namespace trajopt::planning
