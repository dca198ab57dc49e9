#include "engine/io/moveit_yaml.h"

#include <filesystem>
#include <cmath>
#include <string>

#include <fmt/format.h>
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "tests/io/test_robot.h"
#include "tests/support/shared_data.h"

namespace trajopt::io {
namespace {

using ::testing::HasSubstr;

constexpr char kScene[] = R"(
name: ""
robot_state:
  joint_state: {name: [j1], position: [0]}
world:
  collision_objects:
    - id: shelf
      primitives:
        - type: box
          dimensions: [0.7, 0.4, 0.04]
        - type: cylinder
          dimensions: [0.14, 0.03]
      primitive_poses:
        - position: [1, 2, 3]
          orientation: [0, 0, 0.7071067811865476, 0.7071067811865476]
        - position: [0, 0, 0.5]
          orientation: [0, 0, 0, 1]
    - id: ball
      pose: {position: [0, 0, 1], orientation: [0, 0, 0, 1]}
      primitives: [{type: sphere, dimensions: [0.1]}]
      primitive_poses: [{position: [0.5, 0, 0], orientation: [0, 0, 0, 1]}]
)";

TEST(PlanningSceneYaml, MakesOneObjectPerPrimitiveWithMoveItDimensionsAndPoses) {
  auto scene = ParsePlanningSceneYaml(kScene, "scene.yaml");
  ASSERT_TRUE(scene.ok()) << scene.status();
  ASSERT_EQ(scene->objects.size(), 3u);

  const collision::SceneObject& box = scene->objects[0];
  EXPECT_EQ(box.id, "shelf/0");
  ASSERT_TRUE(std::holds_alternative<Box>(box.shape));
  EXPECT_TRUE(std::get<Box>(box.shape).size_m.isApprox(Eigen::Vector3d(0.7, 0.4, 0.04)));
  EXPECT_TRUE(box.X_WO.translation().isApprox(Eigen::Vector3d(1, 2, 3)));
  // A quarter turn about z maps x onto y.
  EXPECT_TRUE((box.X_WO.linear() * Eigen::Vector3d::UnitX()).isApprox(Eigen::Vector3d::UnitY()));

  const collision::SceneObject& can = scene->objects[1];
  EXPECT_EQ(can.id, "shelf/1");
  ASSERT_TRUE(std::holds_alternative<Cylinder>(can.shape));
  EXPECT_DOUBLE_EQ(std::get<Cylinder>(can.shape).length_m, 0.14);
  EXPECT_DOUBLE_EQ(std::get<Cylinder>(can.shape).radius_m, 0.03);

  // A single-shape object keeps its id; the object pose composes with the
  // primitive pose.
  const collision::SceneObject& ball = scene->objects[2];
  EXPECT_EQ(ball.id, "ball");
  ASSERT_TRUE(std::holds_alternative<Sphere>(ball.shape));
  EXPECT_DOUBLE_EQ(std::get<Sphere>(ball.shape).radius_m, 0.1);
  EXPECT_TRUE(ball.X_WO.translation().isApprox(Eigen::Vector3d(0.5, 0, 1)));
}

TEST(PlanningSceneYaml, ReadsMeshesWithTheirTriangles) {
  constexpr char kMeshScene[] = R"(
world:
  collision_objects:
    - id: wedge
      meshes:
        - vertices: [{x: 0, y: 0, z: 0}, {x: 1, y: 0, z: 0}, {x: 0, y: 1, z: 0}, {x: 0, y: 0, z: 1}]
          triangles: [{vertex_indices: [0, 1, 2]}, {vertex_indices: [0, 1, 3]},
                      {vertex_indices: [0, 2, 3]}, {vertex_indices: [1, 2, 3]}]
      mesh_poses: [{position: [0, 0, 2], orientation: [0, 0, 0, 1]}]
)";
  auto scene = ParsePlanningSceneYaml(kMeshScene, "mesh.yaml");
  ASSERT_TRUE(scene.ok()) << scene.status();
  ASSERT_EQ(scene->objects.size(), 1u);
  ASSERT_TRUE(std::holds_alternative<Mesh>(scene->objects[0].shape));
  const Mesh& mesh = std::get<Mesh>(scene->objects[0].shape);
  EXPECT_EQ(mesh.triangles->vertices.size(), 4u);
  EXPECT_EQ(mesh.triangles->triangles.size(), 4u);
  EXPECT_EQ(mesh.hull->vertices.size(), 4u);
  EXPECT_THAT(mesh.source, HasSubstr("mesh.yaml: world.collision_objects[0].meshes[0]"));
  EXPECT_DOUBLE_EQ(scene->objects[0].X_WO.translation().z(), 2.0);
}

TEST(PlanningSceneYaml, NamesTheFileAndYamlPathOfAWrongDimensionCount) {
  constexpr char kBad[] = R"(
world:
  collision_objects:
    - id: a
      primitives: [{type: box, dimensions: [1, 1, 1]}]
      primitive_poses: [{position: [0, 0, 0], orientation: [0, 0, 0, 1]}]
    - id: b
      primitives: [{type: box, dimensions: [1, 1]}]
      primitive_poses: [{position: [0, 0, 0], orientation: [0, 0, 0, 1]}]
)";
  auto scene = ParsePlanningSceneYaml(kBad, "scene0001.yaml");
  ASSERT_FALSE(scene.ok());
  EXPECT_EQ(
      scene.status().message(),
      "scene0001.yaml: world.collision_objects[1].primitives[0].dimensions: expected 3 numbers");
  EXPECT_EQ(ReasonOf(scene.status()), "MOVEIT_YAML_INVALID_FIELD");
}

TEST(PlanningSceneYaml, RejectsUnsupportedShapesAndFieldsByName) {
  const std::pair<const char*, const char*> cases[] = {
      {"world: {collision_objects: [{id: c, primitives: [{type: cone, dimensions: [1, 1]}], "
       "primitive_poses: [{position: [0, 0, 0], orientation: [0, 0, 0, 1]}]}]}",
       "s.yaml: world.collision_objects[0].primitives[0].type: unsupported primitive type 'cone'"},
      {"world: {octomap: {}}", "s.yaml: world.octomap: unsupported field"},
      {"world: {collision_objects: [{id: p, planes: []}]}",
       "s.yaml: world.collision_objects[0].planes: unsupported field"},
      {"world: {collision_objects: [{id: m, primitives: [{type: box, dimensions: [1, 1, 1]}], "
       "primitive_poses: []}]}",
       "s.yaml: world.collision_objects[0].primitive_poses: 0 poses for 1 primitives"},
      {"world: {collision_objects: [{id: q, primitives: [{type: box, dimensions: [1, 1, 1]}], "
       "primitive_poses: [{position: [0, 0, 0], orientation: [0, 0, 0, 2]}]}]}",
       "s.yaml: world.collision_objects[0].primitive_poses[0].orientation: quaternion norm is 2"},
      {"world: {collision_objects: [{primitives: []}]}",
       "s.yaml: world.collision_objects[0].id: missing"},
  };
  for (const auto& [yaml, message] : cases) {
    auto scene = ParsePlanningSceneYaml(yaml, "s.yaml");
    ASSERT_FALSE(scene.ok()) << yaml;
    EXPECT_THAT(std::string(scene.status().message()), HasSubstr(message));
  }
}

TEST(PlanningSceneYaml, ReportsMalformedYamlWithItsPosition) {
  auto scene = ParsePlanningSceneYaml("world: {collision_objects: [", "broken.yaml");
  ASSERT_FALSE(scene.ok());
  EXPECT_EQ(ReasonOf(scene.status()), "MOVEIT_YAML_PARSE_ERROR");
  EXPECT_THAT(std::string(scene.status().message()),
              HasSubstr("broken.yaml: YAML parse error at line"));
}

TEST(PlanningSceneYaml, ReportsAMissingFileByPath) {
  auto scene = LoadPlanningSceneYaml("/nonexistent/scene0001.yaml");
  ASSERT_FALSE(scene.ok());
  EXPECT_EQ(ReasonOf(scene.status()), "FILE_NOT_FOUND");
  EXPECT_THAT(std::string(scene.status().message()), HasSubstr("/nonexistent/scene0001.yaml"));
}

constexpr char kRequest[] = R"(
planner_id: BKPIECEGood
group_name: rightarm
allowed_planning_time: 60
start_state:
  joint_state:
    name: [r_j0, r_j1, r_j2, r_j3, r_j4, r_j5, r_j6, torso, r_finger]
    position: [0.0, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.2, 0.065]
  multi_dof_joint_state:
    joint_names: [virtual_joint]
    transforms: [{translation: [0, 0, 0], rotation: [0, 0, 0, 1]}]
    twist: []
    wrench: []
goal_constraints:
  - joint_constraints:
      - {joint_name: r_j6, position: -0.6}
      - {joint_name: r_j5, position: -0.5}
      - {joint_name: r_j4, position: -0.4}
      - {joint_name: r_j3, position: -0.3}
      - {joint_name: r_j2, position: -0.2, tolerance_above: 0.001, tolerance_below: 0.001, weight: 1}
      - {joint_name: r_j1, position: -0.1}
      - {joint_name: r_j0, position: 0.0}
      - {joint_name: r_finger, position: 0.04}
)";

TEST(MotionPlanRequestYaml, ReadsGroupStartAndJointGoal) {
  auto request = ParseMotionPlanRequestYaml(kRequest, "request.yaml");
  ASSERT_TRUE(request.ok()) << request.status();
  EXPECT_EQ(request->group_name, "rightarm");
  ASSERT_EQ(request->start.size(), 9u);
  EXPECT_EQ(request->start[7].first, "torso");
  EXPECT_DOUBLE_EQ(request->start[7].second, 0.2);
  ASSERT_EQ(request->goal.size(), 8u);
  EXPECT_DOUBLE_EQ(request->goal.at("r_j5"), -0.5);
}

// MoveIt's scaling factors time the result; 0 or absent means 1, as in MoveIt.
TEST(MotionPlanRequestYaml, ReadsTheScalingFactors) {
  auto model = testing::TestRobot();
  ASSERT_NE(model, nullptr);
  const std::string scaled = std::string(kRequest) +
                             "max_velocity_scaling_factor: 0.25\n"
                             "max_acceleration_scaling_factor: 0\n";
  auto request = ParseMotionPlanRequestYaml(scaled, "request.yaml");
  ASSERT_TRUE(request.ok()) << request.status();
  auto plan = ToPlanRequest(*request, *model, "request.yaml");
  ASSERT_TRUE(plan.ok()) << plan.status();
  EXPECT_EQ(plan->timing.velocity_scaling, 0.25);
  EXPECT_EQ(plan->timing.acceleration_scaling, 1.0);
  auto unscaled = ParseMotionPlanRequestYaml(kRequest, "request.yaml");
  ASSERT_TRUE(unscaled.ok());
  EXPECT_EQ(unscaled->velocity_scaling, 1.0);
  auto bad = ParseMotionPlanRequestYaml(std::string(kRequest) + "max_velocity_scaling_factor: 1.5\n",
                                        "request.yaml");
  ASSERT_FALSE(bad.ok());
  EXPECT_THAT(std::string(bad.status().message()),
              ::testing::HasSubstr("max_velocity_scaling_factor: must be in [0, 1]"));
}

// workspace_parameters bound a planar base's x and y; MoveIt's default
// message (all zero) bounds nothing.
TEST(MotionPlanRequestYaml, ReadsTheWorkspace) {
  auto model = testing::TestRobot();
  ASSERT_NE(model, nullptr);
  auto request = ParseMotionPlanRequestYaml(
      std::string(kRequest) +
          "workspace_parameters:\n  header: {frame_id: odom_combined}\n"
          "  min_corner: [-1.5, -2, -1]\n  max_corner: [1.5, 2, 2.5]\n",
      "request.yaml");
  ASSERT_TRUE(request.ok()) << request.status();
  auto plan = ToPlanRequest(*request, *model, "request.yaml");
  ASSERT_TRUE(plan.ok()) << plan.status();
  ASSERT_TRUE(plan->workspace.has_value());
  EXPECT_EQ(plan->workspace->min(), Eigen::Vector3d(-1.5, -2, -1));
  EXPECT_EQ(plan->workspace->max(), Eigen::Vector3d(1.5, 2, 2.5));
  auto unset = ParseMotionPlanRequestYaml(
      std::string(kRequest) +
          "workspace_parameters: {min_corner: [0, 0, 0], max_corner: [0, 0, 0]}\n",
      "request.yaml");
  ASSERT_TRUE(unset.ok()) << unset.status();
  EXPECT_FALSE(unset->workspace.has_value());
  auto short_corner = ParseMotionPlanRequestYaml(
      std::string(kRequest) + "workspace_parameters: {min_corner: [0, 0], max_corner: [1, 1, 1]}\n",
      "request.yaml");
  ASSERT_FALSE(short_corner.ok());
  EXPECT_EQ(ReasonOf(short_corner.status()), "MOVEIT_YAML_INVALID_FIELD");
  EXPECT_THAT(std::string(short_corner.status().message()),
              HasSubstr("workspace_parameters.min_corner"));
}

TEST(JointLimitsYaml, ReadsAccelerationLimitsPerDof) {
  auto model = testing::TestRobot();
  ASSERT_NE(model, nullptr);
  auto limits = ParseJointLimitsYaml(R"(
default_velocity_scaling_factor: 0.1
joint_limits:
  r_j0: {has_velocity_limits: true, max_velocity: 2, has_acceleration_limits: true, max_acceleration: 3.75}
  r_j1: {has_acceleration_limits: false, max_acceleration: 9}
  r_tool_joint: {has_acceleration_limits: true, max_acceleration: 1}
)",
                                     *model, "joint_limits.yaml");
  ASSERT_TRUE(limits.ok()) << limits.status();
  ASSERT_EQ(limits->size(), model->num_dofs());
  EXPECT_EQ((*limits)(*model->FindDof("r_j0")), 3.75);
  EXPECT_TRUE(std::isnan((*limits)(*model->FindDof("r_j1"))));
  EXPECT_TRUE(std::isnan((*limits)(*model->FindDof("torso"))));
  for (const auto& [yaml, message] : std::vector<std::pair<std::string, std::string>>{
           {"joint_limits:\n  ghost: {has_acceleration_limits: true, max_acceleration: 1}\n",
            "joint_limits.ghost: robot 'io_test_robot' has no joint 'ghost'"},
           {"joint_limits:\n  r_j0: {has_acceleration_limits: true, max_acceleration: -1}\n",
            "joint_limits.r_j0.max_acceleration: must be positive"},
           {"joint_limits:\n  r_j0: {has_acceleration_limits: true}\n",
            "joint_limits.r_j0.max_acceleration: missing"},
           {"joint_limits:\n  r_j0: {max_acceleraton: 1}\n",
            "joint_limits.r_j0.max_acceleraton: unsupported field"}}) {
    auto bad = ParseJointLimitsYaml(yaml, *model, "joint_limits.yaml");
    ASSERT_FALSE(bad.ok()) << yaml;
    EXPECT_EQ(ReasonOf(bad.status()), "MOVEIT_YAML_INVALID_FIELD");
    EXPECT_THAT(std::string(bad.status().message()), ::testing::HasSubstr(message));
  }
}

TEST(MotionPlanRequestYaml, MapsOntoTheGroupHoldingOtherDofsAndIgnoringUnknownJoints) {
  auto model = testing::TestRobot();
  ASSERT_NE(model, nullptr);
  auto request = ParseMotionPlanRequestYaml(kRequest, "request.yaml");
  ASSERT_TRUE(request.ok()) << request.status();
  auto plan = ToPlanRequest(*request, *model, "request.yaml");
  ASSERT_TRUE(plan.ok()) << plan.status();
  EXPECT_EQ(plan->group, "rightarm");
  Eigen::VectorXd expected_start(7), expected_goal(7);
  expected_start << 0.0, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6;
  expected_goal = -expected_start;
  EXPECT_EQ(plan->start, expected_start);
  ASSERT_TRUE(std::holds_alternative<planning::JointGoal>(plan->goal));
  EXPECT_EQ(std::get<planning::JointGoal>(plan->goal).positions, expected_goal);
  // The torso is outside the group: held at its start value.
  ASSERT_EQ(plan->fixed_positions.size(), model->num_dofs());
  EXPECT_DOUBLE_EQ(plan->fixed_positions[*model->FindDof("torso")], 0.2);
}

TEST(MotionPlanRequestYaml, RejectsAGoalThatLeavesAGroupJointOut) {
  auto model = testing::TestRobot();
  ASSERT_NE(model, nullptr);
  MotionPlanRequest request{
      .group_name = "active", .start = {{"a_x", 0}, {"a_y", 0}}, .goal = {{"a_x", 1}}};
  auto plan = ToPlanRequest(request, *model, "r.yaml");
  ASSERT_FALSE(plan.ok());
  EXPECT_EQ(plan.status().message(),
            "r.yaml: goal_constraints[0].joint_constraints: group joint 'a_y' missing");

  request.goal = {{"a_x", 1}, {"a_y", 1}, {"torso", 0.1}};
  plan = ToPlanRequest(request, *model, "r.yaml");
  ASSERT_FALSE(plan.ok());
  EXPECT_THAT(std::string(plan.status().message()),
              HasSubstr("joint 'torso' is outside group 'active'"));

  request.group_name = "arm";
  EXPECT_THAT(std::string(ToPlanRequest(request, *model, "r.yaml").status().message()),
              HasSubstr("r.yaml: group_name: robot 'io_test_robot' has no group 'arm'"));
}

// A mobile base's start is the multi_dof_joint_state of its planar virtual
// joint, its goal joint constraints on MoveIt's variable names.
TEST(MotionPlanRequestYaml, ReadsAPlanarBaseFromTheMultiDofJointState) {
  kinematics::RobotSource source;
  source.name = "cart.urdf";
  source.urdf_xml = R"(<robot name="cart"><link name="body"/><link name="arm"/>
      <joint name="j" type="revolute"><parent link="body"/><child link="arm"/><axis xyz="0 0 1"/>
        <limit lower="-2" upper="2" effort="1" velocity="1"/></joint></robot>)";
  source.srdf_xml = R"(<robot name="cart">
      <virtual_joint name="world_joint" type="planar" parent_frame="odom" child_link="body"/>
      <group name="all"><joint name="world_joint"/><joint name="j"/></group></robot>)";
  auto model = kinematics::RobotModel::Load(source);
  ASSERT_TRUE(model.ok()) << model.status();
  auto request_with = [](const std::string& transform) {
    return ParseMotionPlanRequestYaml(fmt::format(R"(
group_name: all
start_state:
  joint_state: {{name: [j], position: [0.5]}}
  multi_dof_joint_state: {{joint_names: [world_joint], transforms: [{}]}}
goal_constraints:
  - joint_constraints:
      - {{joint_name: world_joint/x, position: 3}}
      - {{joint_name: world_joint/y, position: -1}}
      - {{joint_name: world_joint/theta, position: 1.5}}
      - {{joint_name: j, position: -0.5}}
)", transform), "r.yaml");
  };
  // A yaw of 0.6 rad about z.
  auto request = request_with(
      "{translation: [1, 2, 0], rotation: [0, 0, 0.29552020666133955, 0.955336489125606]}");
  ASSERT_TRUE(request.ok()) << request.status();
  auto plan = ToPlanRequest(*request, **model, "r.yaml");
  ASSERT_TRUE(plan.ok()) << plan.status();
  ASSERT_EQ(plan->start.size(), 4);
  EXPECT_NEAR(plan->start(0), 1, 1e-12);
  EXPECT_NEAR(plan->start(1), 2, 1e-12);
  EXPECT_NEAR(plan->start(2), 0.6, 1e-12);
  EXPECT_EQ(plan->start(3), 0.5);
  EXPECT_EQ(std::get<planning::JointGoal>(plan->goal).positions,
            (Eigen::VectorXd(4) << 3, -1, 1.5, -0.5).finished());

  // A planar base cannot lift or tilt; another multi-DOF joint is unknown.
  auto lifted = request_with("{translation: [1, 2, 0.5], rotation: [0, 0, 0, 1]}");
  ASSERT_TRUE(lifted.ok()) << lifted.status();
  EXPECT_THAT(std::string(ToPlanRequest(*lifted, **model, "r.yaml").status().message()),
              HasSubstr("'world_joint' at (1, 2, 0.5): a planar base moves in the xy plane"));
  auto other = ParseMotionPlanRequestYaml(R"(
group_name: all
start_state:
  joint_state: {name: [j], position: [0.5]}
  multi_dof_joint_state: {joint_names: [caster], transforms: [{translation: [0, 0, 0], rotation: [0, 0, 0, 1]}]}
goal_constraints:
  - joint_constraints: [{joint_name: j, position: -0.5}]
)", "r.yaml");
  ASSERT_TRUE(other.ok()) << other.status();
  EXPECT_THAT(std::string(ToPlanRequest(*other, **model, "r.yaml").status().message()),
              HasSubstr("'caster' is not a virtual joint of robot 'cart'"));
  auto unpaired = ParseMotionPlanRequestYaml(R"(
group_name: all
start_state:
  joint_state: {name: [j], position: [0.5]}
  multi_dof_joint_state: {joint_names: [world_joint], transforms: []}
goal_constraints:
  - joint_constraints: [{joint_name: j, position: -0.5}]
)", "r.yaml");
  EXPECT_THAT(std::string(unpaired.status().message()), HasSubstr("0 transforms for 1 joint names"));
}

TEST(MotionPlanRequestYaml, RejectsPoseGoalsAndPathConstraintsByName) {
  const std::pair<const char*, const char*> cases[] = {
      {"group_name: g\nstart_state: {joint_state: {name: [a], position: [0]}}\n"
       "goal_constraints: [{position_constraints: [{link_name: tool}]}]",
       "r.yaml: goal_constraints[0].position_constraints: not supported"},
      {"group_name: g\nstart_state: {joint_state: {name: [a], position: [0]}}\n"
       "path_constraints: {joint_constraints: [{joint_name: a}]}\ngoal_constraints: []",
       "r.yaml: path_constraints: not supported"},
      {"group_name: g\nstart_state: {joint_state: {name: [a, b], position: [0]}}\n"
       "goal_constraints: [{joint_constraints: []}]",
       "r.yaml: start_state.joint_state.position: 1 positions for 2 joint names"},
      {"group_name: g\nstart_state: {joint_state: {name: [a], position: [0]}}\n"
       "goal_constraints: [{joint_constraints: [{joint_name: a, position: x}]}]",
       "r.yaml: goal_constraints[0].joint_constraints[0].position: expected a finite number"},
      {"start_state: {joint_state: {name: [a], position: [0]}}", "r.yaml: group_name: missing"},
  };
  for (const auto& [yaml, message] : cases) {
    auto request = ParseMotionPlanRequestYaml(yaml, "r.yaml");
    ASSERT_FALSE(request.ok()) << yaml;
    EXPECT_THAT(std::string(request.status().message()), HasSubstr(message));
  }
}

TEST(MotionBenchMakerFiles, EveryPandaProblemImportsAsASevenDofJointGoal) {
  TRAJOPT_REQUIRE_SHARED(problems, "benchmarks/mbm_panda");
  TRAJOPT_REQUIRE_SHARED(robot, "robots/panda");
  auto source = kinematics::RobotSourceFromFiles(robot + "/panda.urdf", robot + "/panda.srdf");
  ASSERT_TRUE(source.ok()) << source.status();
  auto model = kinematics::RobotModel::Load(*source);
  ASSERT_TRUE(model.ok()) << model.status();
  int count = 0;
  for (const auto& folder : std::filesystem::directory_iterator(problems)) {
    if (!folder.is_directory()) continue;
    for (int i = 1; std::filesystem::exists(folder.path() / fmt::format("scene{:04d}.yaml", i));
         ++i) {
      const std::string name = folder.path().filename().string() + fmt::format(" {:04d}", i);
      auto scene =
          LoadPlanningSceneYaml((folder.path() / fmt::format("scene{:04d}.yaml", i)).string());
      ASSERT_TRUE(scene.ok()) << name << ": " << scene.status();
      EXPECT_FALSE(scene->objects.empty()) << name;
      auto request = LoadMotionPlanRequestYaml(
          (folder.path() / fmt::format("request{:04d}.yaml", i)).string());
      ASSERT_TRUE(request.ok()) << name << ": " << request.status();
      auto plan = ToPlanRequest(*request, **model, "request.yaml");
      ASSERT_TRUE(plan.ok()) << name << ": " << plan.status();
      EXPECT_EQ(plan->start.size(), 7);
      EXPECT_EQ(std::get<planning::JointGoal>(plan->goal).positions.size(), 7);
      ++count;
    }
  }
  EXPECT_EQ(count, 350);
}

}  // namespace
}  // namespace trajopt::io
