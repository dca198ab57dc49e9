// Loading real robots: SRDF groups, states and disabled pairs; mobile and
// floating bases; the project's demo arm.

#include <cmath>
#include <fstream>
#include <string>
#include <tuple>

#include <fmt/format.h>
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "engine/kinematics/kinematics_state.h"
#include "engine/kinematics/robot_model.h"
#include "tests/kinematics/kinematics_test_util.h"
#include "tests/support/shared_data.h"

namespace trajopt::kinematics {
namespace {

using testing::LoadDemoArm;

std::shared_ptr<const RobotModel> LoadFiles(const std::string& urdf, const std::string& srdf,
                                            const LoadOptions& options = {}) {
  auto source = RobotSourceFromFiles(urdf, srdf);
  EXPECT_TRUE(source.ok()) << source.status();
  if (!source.ok()) return nullptr;
  auto model = RobotModel::Load(*source, options);
  EXPECT_TRUE(model.ok()) << model.status();
  return model.ok() ? *model : nullptr;
}

bool Disabled(const RobotModel& m, const char* a, const char* b) {
  return m.SelfCollisionDisabled(*m.FindLink(a), *m.FindLink(b));
}

TEST(PandaModel, LoadsLinksMeshesAndLimitsFromTheUrdf) {
  TRAJOPT_REQUIRE_SHARED(urdf, "robots/panda/panda.urdf");
  auto model = LoadFiles(urdf, "");
  ASSERT_NE(model, nullptr);
  EXPECT_EQ(model->name(), "panda");
  EXPECT_EQ(model->links()[0].name, "panda_link0");
  EXPECT_EQ(model->num_dofs(), 7);
  for (int d = 0; d < 7; ++d) {
    EXPECT_EQ(model->dof_name(d), "panda_joint" + std::to_string(d + 1));
  }
  EXPECT_DOUBLE_EQ(model->lower_limits()(3), -3.1416);
  EXPECT_DOUBLE_EQ(model->upper_limits()(3), 0.0873);
  EXPECT_DOUBLE_EQ(model->velocity_limits()(6), 2.8710);
  EXPECT_EQ(model->default_configuration()(3), 0.0);
  EXPECT_DOUBLE_EQ(model->default_configuration()(5), 0.0);
  // Topological order: every joint's parent link precedes its child.
  for (const Joint& j : model->joints()) EXPECT_LT(j.parent_link, j.child_link);
  const Link& link0 = model->links()[*model->FindLink("panda_link0")];
  ASSERT_EQ(link0.collision.size(), 1u);
  const auto* mesh = std::get_if<Mesh>(&link0.collision[0].shape);
  ASSERT_NE(mesh, nullptr);
  EXPECT_EQ(mesh->source, "package://meshes/collision/link0.obj");
  EXPECT_GT(mesh->triangles->triangles.size(), 100u);
  EXPECT_GE(mesh->hull->vertices.size(), 4u);
  // The right finger's collision origin turns it by pi about z.
  const Link& right = model->links()[*model->FindLink("panda_rightfinger")];
  ASSERT_EQ(right.collision.size(), 1u);
  EXPECT_NEAR(Eigen::AngleAxisd(right.collision[0].X_LG.linear()).angle(), M_PI, 1e-9);
  EXPECT_TRUE(model->links()[*model->FindLink("panda_link8")].collision.empty());
}

TEST(PandaModel, HullVertexBudgetCapsEveryHull) {
  TRAJOPT_REQUIRE_SHARED(urdf, "robots/panda/panda.urdf");
  auto full = LoadFiles(urdf, "");
  auto capped = LoadFiles(urdf, "", {.max_hull_vertices = 16});
  ASSERT_NE(full, nullptr);
  ASSERT_NE(capped, nullptr);
  size_t full_total = 0;
  for (size_t l = 0; l < capped->links().size(); ++l) {
    for (size_t g = 0; g < capped->links()[l].collision.size(); ++g) {
      const auto& hull = *std::get<Mesh>(capped->links()[l].collision[g].shape).hull;
      EXPECT_LE(hull.vertices.size(), 16u) << capped->links()[l].name;
      full_total += std::get<Mesh>(full->links()[l].collision[g].shape).hull->vertices.size();
    }
  }
  EXPECT_GT(full_total, 16u * 10);
}

TEST(PandaModel, SrdfDisablesItsPairsAndAdjacentLinks) {
  TRAJOPT_REQUIRE_SHARED(urdf, "robots/panda/panda.urdf");
  TRAJOPT_REQUIRE_SHARED(srdf, "robots/panda/panda.srdf");
  auto model = LoadFiles(urdf, srdf);
  ASSERT_NE(model, nullptr);
  EXPECT_TRUE(Disabled(*model, "panda_link0", "panda_link4"));  // "Never"
  EXPECT_TRUE(Disabled(*model, "panda_link4", "panda_link0"));  // symmetric
  EXPECT_TRUE(Disabled(*model, "panda_link7", "panda_rightfinger"));
  EXPECT_TRUE(Disabled(*model, "panda_leftfinger", "panda_rightfinger"));
  EXPECT_FALSE(Disabled(*model, "panda_link0", "panda_link5"));
  EXPECT_FALSE(Disabled(*model, "panda_link1", "panda_hand"));
  // Adjacent through one joint, even where the SRDF is silent.
  EXPECT_TRUE(Disabled(*model, "panda_link8", "panda_hand"));
  ASSERT_EQ(model->srdf_virtual_joints().size(), 1u);
  EXPECT_EQ(model->srdf_virtual_joints()[0].type, "floating");
  EXPECT_EQ(model->num_dofs(), 7);  // LoadOptions decides the base, not the SRDF
}

TEST(PandaModel, SrdfGroupsAndGroupStatesResolveToDofs) {
  TRAJOPT_REQUIRE_SHARED(urdf, "robots/panda/panda.urdf");
  TRAJOPT_REQUIRE_SHARED(srdf, "robots/panda/panda.srdf");
  auto model = LoadFiles(urdf, srdf);
  ASSERT_NE(model, nullptr);
  const Group* arm = model->FindGroup("panda_arm");
  ASSERT_NE(arm, nullptr);
  EXPECT_EQ(arm->dofs, (std::vector<int>{0, 1, 2, 3, 4, 5, 6}));
  EXPECT_EQ(arm->tip_link, "panda_link8");
  const Group* hand = model->FindGroup("hand");  // fixed fingers: no DOFs
  ASSERT_NE(hand, nullptr);
  EXPECT_TRUE(hand->dofs.empty());
  const Group* both = model->FindGroup("panda_arm_hand");  // subgroups
  ASSERT_NE(both, nullptr);
  EXPECT_EQ(both->dofs, arm->dofs);
  EXPECT_TRUE(both->tip_link.empty());
  EXPECT_EQ(model->FindGroup("nope"), nullptr);
  const GroupState* ready = model->FindGroupState("panda_arm", "ready");
  ASSERT_NE(ready, nullptr);
  EXPECT_EQ(ready->values,
            (Eigen::VectorXd(7) << 0, -0.785, 0, -2.356, 0, 1.571, 0.785).finished());
  EXPECT_NE(model->FindGroupState("hand", "open"), nullptr);
  EXPECT_EQ(model->FindGroupState("hand", "ready"), nullptr);
  EXPECT_EQ(model->group_states().size(), 5u);
}

constexpr const char* kBox =
    R"(<collision><geometry><box size="0.1 0.1 0.1"/></geometry></collision>)";

// A revolute joint named `name` from `parent` to `child`.
std::string Revolute(const char* name, const char* parent, const char* child) {
  return fmt::format(R"(<joint name="{}" type="revolute"><parent link="{}"/><child link="{}"/>
      <axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>)",
                     name, parent, child);
}

// As MoveIt's setup assistant counts adjacency: a link without geometry
// joins its neighbours, so a link hung from a frame link is adjacent to what
// the frame hangs from.
TEST(RobotModel, LinksJoinedThroughALinkWithoutGeometryAreAdjacent) {
  auto model = RobotModel::Load(testing::SourceFromStrings(testing::Urdf(fmt::format(
      R"(<link name="tilt">{0}</link><link name="frame"/><link name="mount">{0}</link>
      <link name="far">{0}</link>{1}{2}{3})",
      kBox, Revolute("f", "tilt", "frame"), Revolute("m", "frame", "mount"),
      Revolute("j", "mount", "far")))));
  ASSERT_TRUE(model.ok()) << model.status();
  const RobotModel& m = **model;
  const int tilt = *m.FindLink("tilt"), mount = *m.FindLink("mount"), far = *m.FindLink("far");
  EXPECT_TRUE(m.SelfCollisionDisabled(tilt, mount));
  EXPECT_TRUE(m.SelfCollisionDisabled(mount, far));
  EXPECT_FALSE(m.SelfCollisionDisabled(tilt, far));
}

// Links joined by fixed joints only are one rigid body, whose parts keep
// their distance in every configuration (the PR2's head_tilt_link,
// head_plate_frame and head_mount_link); a link behind a moving joint is not.
TEST(RobotModel, PartsOfOneRigidBodyAreNotChecked) {
  auto model = RobotModel::Load(testing::SourceFromStrings(testing::Urdf(fmt::format(
      R"(<link name="tilt">{0}</link><link name="plate">{0}</link><link name="mount">{0}</link>
      <link name="arm">{0}</link><link name="hand">{0}</link>
      <joint name="p" type="fixed"><parent link="tilt"/><child link="plate"/></joint>
      <joint name="m" type="fixed"><parent link="plate"/><child link="mount"/></joint>{1}
      <joint name="h" type="fixed"><parent link="arm"/><child link="hand"/></joint>)",
      kBox, Revolute("a", "mount", "arm")))));
  ASSERT_TRUE(model.ok()) << model.status();
  const RobotModel& m = **model;
  const int tilt = *m.FindLink("tilt"), mount = *m.FindLink("mount"), arm = *m.FindLink("arm"),
            hand = *m.FindLink("hand");
  EXPECT_TRUE(m.SelfCollisionDisabled(tilt, mount));
  EXPECT_TRUE(m.SelfCollisionDisabled(arm, hand));
  EXPECT_FALSE(m.SelfCollisionDisabled(tilt, arm));
  EXPECT_FALSE(m.SelfCollisionDisabled(mount, hand));
}

TEST(Pr2Model, LoadsWithPlanarBaseMimicJointsAndStlDaeMeshes) {
  TRAJOPT_REQUIRE_SHARED(urdf, "robots/pr2/pr2_description/urdf/robot.xml");
  TRAJOPT_REQUIRE_SHARED(srdf, "robots/pr2/pr2_description/srdf/robot.xml");
  // The SRDF's planar world_joint makes the base, as in MoveIt.
  auto model = LoadFiles(urdf, srdf);
  ASSERT_NE(model, nullptr);
  EXPECT_EQ(model->links()[0].name, "base_footprint_base");
  EXPECT_EQ(model->dof_name(0), "world_joint/x");
  EXPECT_EQ(model->dof_name(2), "world_joint/theta");
  // whole_body = arms + base (the SRDF's planar world_joint) + torso: the
  // paper's 18-DOF case.
  const Group* whole = model->FindGroup("whole_body");
  ASSERT_NE(whole, nullptr);
  EXPECT_EQ(whole->dofs.size(), 18u);
  EXPECT_EQ(model->FindGroup("base")->dofs, (std::vector<int>{0, 1, 2}));
  EXPECT_EQ(model->FindGroup("right_arm")->dofs.size(), 7u);
  // Mimic joints are not DOFs.
  EXPECT_FALSE(model->FindDof("r_gripper_r_finger_joint"));
  EXPECT_TRUE(model->FindDof("r_gripper_l_finger_joint"));
  testing::ExpectJacobiansMatchFiniteDifferences(*model, testing::RandomConfiguration(*model, 4));
}

TEST(Pr2Model, TesseractSrdfDisablesItsPairs) {
  TRAJOPT_REQUIRE_SHARED(urdf, "robots/pr2/pr2_description/urdf/robot.xml");
  TRAJOPT_REQUIRE_SHARED(srdf, "robots/pr2/supplemental_tesseract_trajopt/pr2.srdf");
  auto model = LoadFiles(urdf, srdf, {.max_hull_vertices = 32});
  ASSERT_NE(model, nullptr);
  const Group* left = model->FindGroup("left_arm");
  ASSERT_NE(left, nullptr);
  EXPECT_EQ(left->dofs.size(), 7u);
  EXPECT_EQ(left->tip_link, "l_gripper_tool_frame");
  int disabled = 0;
  const int n = static_cast<int>(model->links().size());
  for (int a = 0; a < n; ++a) {
    for (int b = a + 1; b < n; ++b) disabled += model->SelfCollisionDisabled(a, b);
  }
  EXPECT_GE(disabled, 850);  // less the pairs naming the world's table_link
}

// As MoveIt does: a disabled pair naming a link the URDF lacks is a warning.
TEST(Pr2Model, DisabledPairNamingAWorldObjectIsAWarning) {
  TRAJOPT_REQUIRE_SHARED(urdf, "robots/pr2/pr2_description/urdf/robot.xml");
  TRAJOPT_REQUIRE_SHARED(srdf, "robots/pr2/supplemental_tesseract_trajopt/pr2.srdf");
  auto model = LoadFiles(urdf, srdf, {.max_hull_vertices = 32});
  ASSERT_NE(model, nullptr);
  // Every pair naming table_link, the world's table, and no other.
  ASSERT_FALSE(model->warnings().empty());
  for (const std::string& warning : model->warnings()) {
    EXPECT_THAT(warning, ::testing::HasSubstr("link 'table_link' is not defined; pair ignored"));
  }
  EXPECT_THAT(model->warnings()[0],
              ::testing::HasSubstr("pr2.srdf: line 175: disable_collisions: link 'table_link'"));
}

// ROS resolves package://NAME by the package.xml that names NAME: the PR2's
// meshes are package://moveit_resources_pr2_description/urdf/..., and that
// package is the URDF's parent folder, not a folder beside the URDF.
TEST(Pr2Model, LoadsAsShippedThroughItsPackageXml) {
  TRAJOPT_REQUIRE_SHARED(urdf, "robots/pr2/pr2_description/urdf/robot.xml");
  TRAJOPT_REQUIRE_SHARED(srdf, "robots/pr2/pr2_description/srdf/robot.xml");
  auto model = LoadFiles(urdf, srdf);
  ASSERT_NE(model, nullptr);
  int meshes = 0;
  for (const Link& link : model->links()) {
    for (const auto& c : link.collision) meshes += std::holds_alternative<Mesh>(c.shape);
  }
  EXPECT_GT(meshes, 20);
}

TEST(AtlasModel, LoadsWithFloatingBaseAndRelativeObjMeshes) {
  TRAJOPT_REQUIRE_SHARED(urdf, "robots/atlas_v3/Atlas/urdf/atlas_convex_hull.relobj.urdf");
  auto model = LoadFiles(urdf, "", {.base = BaseJoint::kFloating});
  ASSERT_NE(model, nullptr);
  EXPECT_EQ(model->num_dofs(), 6 + 28);
  EXPECT_EQ(model->links()[0].name, "pelvis_base");
  // The feet's zero-radius contact spheres are not collision volumes.
  for (const auto& g : model->links()[*model->FindLink("l_foot")].collision) {
    EXPECT_FALSE(std::holds_alternative<Sphere>(g.shape));
  }
  testing::ExpectJacobiansMatchFiniteDifferences(*model, testing::RandomConfiguration(*model, 2));
}

TEST(DemoArm, IsASevenDofArmWithTheDocumentedProportions) {
  auto model = LoadDemoArm();
  ASSERT_NE(model, nullptr);
  EXPECT_EQ(model->name(), "demo_arm");
  ASSERT_EQ(model->num_dofs(), 7);
  for (int d = 0; d < 7; ++d) {
    EXPECT_EQ(model->dof_name(d), "joint_" + std::to_string(d + 1));
    EXPECT_TRUE(std::isfinite(model->lower_limits()(d)));
    EXPECT_TRUE(std::isfinite(model->velocity_limits()(d)));
  }
  const Group* arm = model->FindGroup("arm");
  ASSERT_NE(arm, nullptr);
  EXPECT_EQ(arm->dofs, (std::vector<int>{0, 1, 2, 3, 4, 5, 6}));
  EXPECT_EQ(arm->tip_link, "tool_tip");
  ASSERT_NE(model->FindGroupState("arm", "home"), nullptr);
  EXPECT_TRUE(Disabled(*model, "base_link", "link_2"));
  EXPECT_FALSE(Disabled(*model, "link_1", "link_4"));
  KinematicsState state(*model);
  ForwardKinematics(*model, Eigen::VectorXd::Zero(7), &state);
  EXPECT_NEAR(state.p_WJ(model->dof_joint(1)).z(), 0.30, 1e-12);  // shoulder height
  // Horizontal reach from the shoulder axis to the flange: 0.8 m.
  Eigen::VectorXd q = Eigen::VectorXd::Zero(7);
  q(1) = M_PI / 2;
  ForwardKinematics(*model, q, &state);
  EXPECT_NEAR(state.X_WL(*model->FindLink("link_7")).translation().x(), 0.80, 1e-12);
  // The tool carries three boxes.
  EXPECT_EQ(model->links()[*model->FindLink("tool")].collision.size(), 3u);
}

// Two demo arms as one robot: each part's links where its own model puts
// them, moved by its base pose; pairs within a part as the part has them,
// pairs across parts all checked.
TEST(ComposedModel, PlacesEachPartAndChecksPairsAcrossParts) {
  const auto arm = LoadDemoArm();
  ASSERT_NE(arm, nullptr);
  Eigen::Isometry3d X_WR = Eigen::Isometry3d::Identity();
  X_WR.translation() = Eigen::Vector3d(0.9, 0, 0);
  X_WR.linear() = Eigen::AngleAxisd(M_PI, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  auto composite =
      RobotModel::Compose("pair", {{"a", arm, Eigen::Isometry3d::Identity()}, {"b", arm, X_WR}},
                          "both", {"a/arm", "b/arm"});
  ASSERT_TRUE(composite.ok()) << composite.status();
  const RobotModel& m = **composite;
  ASSERT_EQ(m.num_dofs(), 2 * arm->num_dofs());
  EXPECT_EQ(m.dof_name(0), "a/" + arm->dof_name(0));
  EXPECT_EQ(m.dof_name(arm->num_dofs()), "b/" + arm->dof_name(0));
  ASSERT_NE(m.FindGroup("both"), nullptr);
  EXPECT_EQ(m.FindGroup("both")->dofs.size(), 2 * arm->FindGroup("arm")->dofs.size());

  const Eigen::VectorXd qa = testing::RandomConfiguration(*arm, 1);
  const Eigen::VectorXd qb = testing::RandomConfiguration(*arm, 2);
  Eigen::VectorXd q(m.num_dofs());
  q << qa, qb;
  KinematicsState whole(m), part(*arm);
  ForwardKinematics(m, q, &whole);
  for (const auto& [prefix, q_part, X] :
       {std::tuple{"a/", qa, Eigen::Isometry3d::Identity()}, std::tuple{"b/", qb, X_WR}}) {
    ForwardKinematics(*arm, q_part, &part);
    for (int l = 0; l < static_cast<int>(arm->links().size()); ++l) {
      const int c = *m.FindLink(prefix + arm->links()[l].name);
      EXPECT_TRUE((X * part.X_WL(l)).isApprox(whole.X_WL(c), 1e-12)) << prefix << l;
    }
  }
  testing::ExpectJacobiansMatchFiniteDifferences(m, q);
  const int n = static_cast<int>(arm->links().size());
  for (int i = 0; i < n; ++i) {
    for (int j = 0; j < n; ++j) {
      const std::string a = arm->links()[i].name, b = arm->links()[j].name;
      EXPECT_EQ(m.SelfCollisionDisabled(*m.FindLink("a/" + a), *m.FindLink("a/" + b)),
                arm->SelfCollisionDisabled(i, j));
      EXPECT_FALSE(m.SelfCollisionDisabled(*m.FindLink("a/" + a), *m.FindLink("b/" + b)));
    }
  }
  const Eigen::Isometry3d I = Eigen::Isometry3d::Identity();
  EXPECT_EQ(ReasonOf(RobotModel::Compose("x", {{"a", arm, I}, {"a", arm, X_WR}}).status()),
            "INVALID_PART");
  EXPECT_EQ(ReasonOf(RobotModel::Compose("x", {{"a/b", arm, I}}).status()), "INVALID_PART");
  EXPECT_EQ(ReasonOf(RobotModel::Compose("x", {{"a", arm, I}}, "j", {"a/none"}).status()),
            "UNKNOWN_GROUP");
}

}  // namespace
}  // namespace trajopt::kinematics
