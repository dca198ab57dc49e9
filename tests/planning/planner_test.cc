#include "engine/planning/planner.h"

#include <cmath>
#include <filesystem>

#include <fmt/format.h>
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "engine/io/moveit_yaml.h"
#include "engine/kinematics/kinematics_state.h"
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

// A planner for `model`, its geometry built as a registration builds it.
Planner PlannerFor(std::shared_ptr<const kinematics::RobotModel> model,
                   const collision::RobotGeometryOptions& options = {}) {
  auto geometry = collision::RobotGeometry::Build(std::move(model), options);
  EXPECT_TRUE(geometry.ok()) << geometry.status();
  return Planner(geometry.ok() ? *geometry : nullptr);
}

Eigen::VectorXd Home(const kinematics::RobotModel& model) {
  return model.FindGroupState("arm", "home")->values;
}

// The tool tip's world position for a group configuration of the demo arm.
Eigen::Isometry3d ToolPose(const kinematics::RobotModel& model, const Eigen::VectorXd& arm) {
  Eigen::VectorXd q = model.default_configuration();
  const auto* group = model.FindGroup("arm");
  for (size_t k = 0; k < group->dofs.size(); ++k) q(group->dofs[k]) = arm(k);
  kinematics::KinematicsState state(model);
  kinematics::ForwardKinematics(model, q, &state);
  return state.X_WL(*model.FindLink("tool_tip"));
}

PlanRequest SweepRequest(const kinematics::RobotModel& model, int num_steps) {
  PlanRequest request;
  request.group = "arm";
  request.start = Home(model);
  request.start(0) = -1.0;
  Eigen::VectorXd goal = Home(model);
  goal(0) = 1.0;
  request.goal = JointGoal{goal};
  request.num_steps = num_steps;
  request.init = InitKind::kStraightLine;
  return request;
}

// A thin wall (1 cm) standing across the tool's path where joint 1 passes 0.
collision::Scene ThinWallScene(const kinematics::RobotModel& model) {
  const Eigen::Isometry3d X_WT = ToolPose(model, Home(model));
  collision::SceneObject wall;
  wall.id = "wall";
  wall.shape = Box{Eigen::Vector3d(0.2, 0.01, 0.2)};
  wall.X_WO.translation() = X_WT.translation();
  return collision::Scene{{wall}};
}

TEST(Planner, DiscreteCollisionTermStepsOverAThinWallAndTheValidatorSaysSo) {
  const auto model = LoadDemoArm();
  ASSERT_NE(model, nullptr);
  const Planner planner = PlannerFor(model);
  PlanRequest request = SweepRequest(*model, 4);
  request.collision.continuous = false;
  auto result = planner.Plan(ThinWallScene(*model), request);
  ASSERT_TRUE(result.ok()) << result.status();
  EXPECT_FALSE(result->collision_free);
  EXPECT_FALSE(result->success);
  ASSERT_TRUE(result->first_contact.has_value());
  EXPECT_EQ(result->first_contact->other, "wall");
}

TEST(Planner, SweptCollisionTermClearsTheThinWallTheDiscreteTermMisses) {
  const auto model = LoadDemoArm();
  ASSERT_NE(model, nullptr);
  const Planner planner = PlannerFor(model);
  PlanRequest request = SweepRequest(*model, 4);
  auto result = planner.Plan(ThinWallScene(*model), request);
  ASSERT_TRUE(result.ok()) << result.status();
  EXPECT_TRUE(result->collision_free) << result->message;
  EXPECT_TRUE(result->success);
  EXPECT_EQ(result->trajectory.rows(), 4);
  EXPECT_EQ(result->trajectory.row(0).transpose(), request.start);
  // The phases are timed, and they fit inside the whole plan.
  EXPECT_GT(result->optimize_time.count(), 0.0);
  EXPECT_GT(result->validate_time.count(), 0.0);
  EXPECT_LE(result->optimize_time + result->validate_time, result->total_time);
}

TEST(Planner, ReachesAPoseGoalWithinTolerance) {
  const auto model = LoadDemoArm();
  ASSERT_NE(model, nullptr);
  const Planner planner = PlannerFor(model);
  Eigen::VectorXd target = Home(*model);
  target(0) = 0.6;
  target(1) = 0.5;
  PlanRequest request;
  request.group = "arm";
  request.start = Home(*model);
  request.goal = PoseGoal{"tool_tip", ToolPose(*model, target)};
  request.num_steps = 10;
  auto result = planner.Plan(collision::Scene{}, request);
  ASSERT_TRUE(result.ok()) << result.status();
  EXPECT_TRUE(result->success) << result->message;
  EXPECT_LT(result->goal_error, 1e-3);
  const Eigen::VectorXd last = result->trajectory.bottomRows(1).transpose();
  EXPECT_LT((ToolPose(*model, last).translation() - ToolPose(*model, target).translation()).norm(),
            1e-3);
}

TEST(Planner, SameRequestGivesBitIdenticalTrajectories) {
  const auto model = LoadDemoArm();
  ASSERT_NE(model, nullptr);
  const Planner planner = PlannerFor(model);
  PlanRequest request = SweepRequest(*model, 8);
  auto a = planner.Plan(ThinWallScene(*model), request);
  auto b = planner.Plan(ThinWallScene(*model), request);
  ASSERT_TRUE(a.ok() && b.ok());
  EXPECT_EQ(a->trajectory, b->trajectory);
  EXPECT_EQ(a->iterations, b->iterations);
}

TEST(Planner, BadRequestsNameTheField) {
  const auto model = LoadDemoArm();
  ASSERT_NE(model, nullptr);
  const Planner planner = PlannerFor(model);
  auto reason_of = [&](const PlanRequest& r) {
    return ReasonOf(planner.Plan(collision::Scene{}, r).status());
  };
  PlanRequest good = SweepRequest(*model, 10);

  PlanRequest r = good;
  r.group = "legs";
  EXPECT_EQ(reason_of(r), "UNKNOWN_GROUP");
  r = good;
  r.start = Eigen::VectorXd::Zero(3);
  EXPECT_EQ(reason_of(r), "JOINT_COUNT_MISMATCH");
  r = good;
  r.start(2) = std::nan("");
  Status s = planner.Plan(collision::Scene{}, r).status();
  EXPECT_EQ(ReasonOf(s), "NON_FINITE_VALUE");
  EXPECT_NE(s.message().find("PlanRequest.start"), std::string::npos) << s.message();
  r = good;
  r.num_steps = 0;
  EXPECT_EQ(reason_of(r), "NUM_STEPS_OUT_OF_RANGE");
  r = good;
  r.num_steps = 1'000'000;
  EXPECT_EQ(reason_of(r), "NUM_STEPS_OUT_OF_RANGE");
  r = good;
  r.start(0) = 10.0;
  EXPECT_EQ(reason_of(r), "OUTSIDE_JOINT_LIMITS");
  r = good;
  r.goal = PoseGoal{"no_such_link", Eigen::Isometry3d::Identity()};
  EXPECT_EQ(reason_of(r), "UNKNOWN_LINK");
  r = good;
  r.cartesian_velocity_limits.assign(kMaxPathConstraints + 1, {"tool_tip", 0.1});
  s = planner.Plan(collision::Scene{}, r).status();
  EXPECT_EQ(ReasonOf(s), "TOO_MANY_CONSTRAINTS");
  EXPECT_EQ(s.message(), "PlanRequest.cartesian_velocity_limits: has 33 entries; at most 32");
  r.cartesian_velocity_limits.pop_back();
  EXPECT_TRUE(planner.Plan(collision::Scene{}, r).ok());
}

// A 30-joint chain, all in group "all": 667 steps of it pass the limit on
// trajectory variables, 666 do not.
TEST(Planner, TrajectoriesAreBoundedInVariables) {
  std::string urdf = R"(<robot name="chain"><link name="l0"/>)";
  for (int i = 1; i <= 30; ++i) {
    urdf += fmt::format(R"(<link name="l{0}"/><joint name="j{0}" type="revolute">
        <parent link="l{1}"/><child link="l{0}"/><axis xyz="0 0 1"/>
        <limit lower="-1" upper="1" effort="1" velocity="1"/></joint>)",
                        i, i - 1);
  }
  urdf += "</robot>";
  kinematics::RobotSource source;
  source.urdf_xml = urdf;
  source.srdf_xml =
      R"(<robot name="chain"><group name="all"><chain base_link="l0" tip_link="l30"/></group>)"
      "</robot>";
  source.name = "chain.urdf";
  auto model = kinematics::RobotModel::Load(source);
  ASSERT_TRUE(model.ok()) << model.status();
  const Planner planner = PlannerFor(*model, {.allow_no_collision_geometry = true});
  PlanRequest request;
  request.group = "all";
  request.start = Eigen::VectorXd::Zero(30);
  request.goal = JointGoal{Eigen::VectorXd::Constant(30, 0.1)};
  request.num_steps = 667;
  const Status status = planner.Plan(collision::Scene{}, request).status();
  EXPECT_EQ(ReasonOf(status), "TRAJECTORY_TOO_LARGE");
  EXPECT_EQ(status.message(),
            "PlanRequest.num_steps: = 667 for group 'all' of 30 joints is 20010 trajectory "
            "variables; at most 20000");
  request.num_steps = 666;
  auto planned = planner.Plan(collision::Scene{}, request);
  ASSERT_TRUE(planned.ok()) << planned.status();
  EXPECT_TRUE(planned->success) << planned->message;
}

// The result is a motion in time: within the velocity limits (times the
// scaling) and the acceleration limits, from rest to rest, one point per
// waypoint by default or one per control period.
TEST(Planner, ResultsAreTimedWithinTheirLimits) {
  const auto model = LoadDemoArm();
  ASSERT_NE(model, nullptr);
  const Planner planner = PlannerFor(model);
  PlanRequest request = SweepRequest(*model, 11);
  const auto* group = model->FindGroup("arm");
  const int K = static_cast<int>(group->dofs.size());
  request.timing.max_acceleration = Eigen::VectorXd::LinSpaced(K, 2.0, 5.0);
  for (const double scaling : {1.0, 0.3}) {
    for (const double period : {0.0, 0.01}) {
      SCOPED_TRACE(::testing::Message() << "scaling " << scaling << " period " << period);
      request.timing.velocity_scaling = scaling;
      request.timing.acceleration_scaling = scaling;
      request.timing.control_period_s = period;
      auto result = planner.Plan(collision::Scene{}, request);
      ASSERT_TRUE(result.ok()) << result.status();
      ASSERT_TRUE(result->success) << result->message;
      const TimedPoints& timed = result->timed;
      const int n = static_cast<int>(timed.time_from_start_s.size());
      if (period == 0) {
        EXPECT_EQ(n, request.num_steps);
      } else {
        EXPECT_NEAR(n, result->duration_s / period + 1, 1.0);
      }
      ASSERT_GT(n, 1);
      EXPECT_EQ(timed.time_from_start_s.front(), 0.0);
      EXPECT_DOUBLE_EQ(timed.time_from_start_s.back(), result->duration_s);
      for (int i = 1; i < n; ++i) {
        EXPECT_GT(timed.time_from_start_s[i], timed.time_from_start_s[i - 1]);
      }
      EXPECT_LT(timed.velocities.row(0).norm(), 1e-9);
      EXPECT_LT(timed.velocities.row(n - 1).norm(), 1e-9);
      EXPECT_TRUE(timed.positions.row(n - 1).isApprox(result->trajectory.row(10), 1e-9));
      for (int k = 0; k < K; ++k) {
        const double v = model->velocity_limits()(group->dofs[k]) * scaling;
        const double a = request.timing.max_acceleration(k) * scaling;
        EXPECT_LE(timed.velocities.col(k).cwiseAbs().maxCoeff(), v * (1 + 1e-6)) << k;
        EXPECT_LE(timed.accelerations.col(k).cwiseAbs().maxCoeff(), a * (1 + 1e-6)) << k;
      }
    }
  }
  // Bad limits are refused by name.
  request.timing = {};
  request.timing.velocity_scaling = 1.5;
  EXPECT_EQ(FieldOf(planner.Plan(collision::Scene{}, request).status()), "timing.velocity_scaling");
  request.timing = {};
  request.timing.max_acceleration = Eigen::VectorXd::Constant(K, -1);
  auto bad = planner.Plan(collision::Scene{}, request);
  EXPECT_EQ(ReasonOf(bad.status()), "INVALID_ACCELERATION_LIMIT");
  request.timing = {};
  request.timing.control_period_s = 1e-6;
  EXPECT_EQ(ReasonOf(planner.Plan(collision::Scene{}, request).status()),
            "INVALID_CONTROL_PERIOD");
}

// Weights beyond kMaxWeight make the QP subproblems unsolvable (a pose
// weight of 1e8 gave a false infeasibility certificate, 1e300 a NaN step):
// each is refused by name, and the largest one is still planned.
TEST(Planner, WeightsAreBoundedAndNamed) {
  const auto model = LoadDemoArm();
  ASSERT_NE(model, nullptr);
  const Planner planner = PlannerFor(model);
  const PlanRequest good = SweepRequest(*model, 10);
  auto message_of = [&](const PlanRequest& r) {
    const Status s = planner.Plan(collision::Scene{}, r).status();
    EXPECT_EQ(ReasonOf(s), "INVALID_WEIGHT");
    return std::string(s.message());
  };
  PlanRequest r = good;
  r.joint_acceleration_coeff = 1e300;
  EXPECT_EQ(message_of(r),
            "PlanRequest.joint_acceleration_coeff: is 1e+300; must be in [0, 1e+06]");
  r = good;
  r.joint_velocity_coeff = -1;
  EXPECT_EQ(message_of(r), "PlanRequest.joint_velocity_coeff: is -1; must be in [0, 1e+06]");
  r = good;
  r.collision.coeff = 0;
  EXPECT_EQ(message_of(r), "PlanRequest.collision.coeff: is 0; must be in (0, 1e+06]");
  r = good;
  r.goal = PoseGoal{"tool_tip", ToolPose(*model, std::get<JointGoal>(good.goal).positions),
                    Eigen::Vector3d(1, 1e8, 1)};
  EXPECT_EQ(message_of(r),
            "PlanRequest.goal.position_weights: is 100000000; must be in [0, 1e+06]");
  r = good;
  r.goal = PoseGoal{"tool_tip", Eigen::Isometry3d::Identity(), Eigen::Vector3d::Ones(),
                    Eigen::Vector3d(1, 1, std::nan(""))};
  EXPECT_EQ(message_of(r), "PlanRequest.goal.rotation_weights: is nan; must be in [0, 1e+06]");

  r = good;
  r.collision.coeff = kMaxWeight;
  auto result = planner.Plan(ThinWallScene(*model), r);
  ASSERT_TRUE(result.ok()) << result.status();
  EXPECT_TRUE(result->success) << result->message;
}

// Found by the wire fuzzer: SCO option errors carried their field but not
// the "PlanRequest.<field>:" prefix every other request error has.
TEST(Planner, ScoOptionErrorsNameTheirRequestField) {
  const auto model = LoadDemoArm();
  ASSERT_NE(model, nullptr);
  const Planner planner = PlannerFor(model);
  PlanRequest r = SweepRequest(*model, 10);
  r.sco.max_iterations = -1;
  const Status s = planner.Plan(collision::Scene{}, r).status();
  EXPECT_EQ(ReasonOf(s), "INVALID_SCO_OPTIONS");
  EXPECT_EQ(FieldOf(s), "sco.max_iterations");
  EXPECT_EQ(s.message(),
            "PlanRequest.sco.max_iterations: ScoOptions.max_iterations = -1; must be >= 0");
}

// As MoveIt compares them, continuous joints (the PR2's wrist rolls, a
// planar base's heading) reach their goal modulo 2 pi, by the shorter turn.
TEST(Planner, ContinuousJointsReachTheirGoalByTheShorterTurn) {
  kinematics::RobotSource source;
  source.name = "wheel.urdf";
  source.urdf_xml = R"(<robot name="wheel"><link name="a"/>
      <link name="b"><collision><geometry><box size="0.1 0.1 0.1"/></geometry></collision></link>
      <joint name="spin" type="continuous"><parent link="a"/><child link="b"/>
        <axis xyz="0 0 1"/><limit effort="1" velocity="1"/></joint></robot>)";
  source.srdf_xml = R"(<robot name="wheel"><group name="all"><joint name="spin"/></group></robot>)";
  auto model = kinematics::RobotModel::Load(source);
  ASSERT_TRUE(model.ok()) << model.status();
  const Planner planner = PlannerFor(*model);
  PlanRequest request;
  request.group = "all";
  request.start = Eigen::VectorXd::Constant(1, 3.0);
  request.goal = JointGoal{Eigen::VectorXd::Constant(1, -3.0 + 4 * M_PI)};
  request.num_steps = 5;
  auto result = planner.Plan(collision::Scene{}, request);
  ASSERT_TRUE(result.ok()) << result.status();
  EXPECT_TRUE(result->success) << result->message;
  // -3 + 4 pi is the angle 2 pi - 3 + 2 pi; from 3 the shorter turn ends at 2 pi - 3.
  EXPECT_NEAR(result->trajectory(request.num_steps - 1, 0), 2 * M_PI - 3.0, 1e-3);
  EXPECT_LT(result->path_length_rad, 0.3);
}

// A planar base keeps to the workspace: the short way around the wall
// (above it) leaves the box, so the plan goes the long way below, and a start
// outside the box or a box inside out is refused naming the field.
TEST(Planner, APlanarBaseStaysInTheWorkspace) {
  kinematics::RobotSource source;
  source.name = "rover.urdf";
  source.urdf_xml = R"(<robot name="rover"><link name="body">
      <collision><geometry><box size="0.2 0.2 0.2"/></geometry></collision></link></robot>)";
  source.srdf_xml = R"(<robot name="rover">
      <virtual_joint name="world_joint" type="planar" parent_frame="world" child_link="body"/>
      <group name="base"><joint name="world_joint"/></group></robot>)";
  auto model = kinematics::RobotModel::Load(source);
  ASSERT_TRUE(model.ok()) << model.status();
  const Planner planner = PlannerFor(*model);
  collision::SceneObject wall;
  wall.id = "wall";
  wall.shape = Box{Eigen::Vector3d(0.2, 1.0, 0.5)};  // y in [-0.7, 0.3]
  wall.X_WO.translation() = Eigen::Vector3d(0, -0.2, 0);
  collision::Scene scene;
  scene.objects.push_back(wall);
  PlanRequest request;
  request.group = "base";
  request.start = Eigen::Vector3d(-1.5, 0, 0);
  request.goal = JointGoal{Eigen::Vector3d(1.5, 0, 0)};
  request.num_steps = 21;
  request.workspace = Eigen::AlignedBox3d(Eigen::Vector3d(-2, -2, -1), Eigen::Vector3d(2, 0.35, 1));
  auto result = planner.Plan(scene, request);
  ASSERT_TRUE(result.ok()) << result.status();
  EXPECT_TRUE(result->success) << result->message;
  EXPECT_GE(result->trajectory.col(0).minCoeff(), -2 - 1e-9);
  EXPECT_LE(result->trajectory.col(1).maxCoeff(), 0.35 + 1e-9);
  EXPECT_LT(result->trajectory.col(1).minCoeff(), -0.8);

  PlanRequest outside = request;
  outside.start = Eigen::Vector3d(-1.5, 0.5, 0);
  const Status start_status = planner.Plan(scene, outside).status();
  EXPECT_EQ(ReasonOf(start_status), "OUTSIDE_JOINT_LIMITS");
  EXPECT_EQ(FieldOf(start_status), "start");
  PlanRequest inside_out = request;
  inside_out.workspace = Eigen::AlignedBox3d(Eigen::Vector3d(1, 1, 1), Eigen::Vector3d(-1, -1, -1));
  const Status box_status = planner.Plan(scene, inside_out).status();
  EXPECT_EQ(ReasonOf(box_status), "INVALID_WORKSPACE");
  EXPECT_EQ(FieldOf(box_status), "workspace");
}

// Planning into a shelf given as ONE concave mesh: with the optimizer's
// model of it decomposed into convex pieces the tool reaches into the
// cavity; with the convex hull only, the goal lies inside a solid block and
// the optimizer's collision constraint cannot be met. Either way the
// validator checks the mesh's own triangles.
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

TEST(Planner, APlanIntoOneShelfMeshNeedsItsConvexDecomposition) {
  const auto model = LoadDemoArm();
  ASSERT_NE(model, nullptr);
  const Planner planner = PlannerFor(model);

  PlanRequest request;
  request.group = "arm";
  const Eigen::VectorXd home = model->FindGroupState("arm", "home")->values;
  request.start = home;
  request.start(0) = -1.0;
  request.goal = JointGoal{home};
  request.num_steps = 10;
  request.init = InitKind::kStraightLine;

  const Eigen::Vector3d p_WT = ToolPose(*model, home).translation();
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

// Problem `id` of a MotionBenchMaker scene folder, for the Panda of
// `panda_dir`: the robot, the scene and the request.
struct MbmCase {
  std::shared_ptr<const kinematics::RobotModel> model;
  collision::Scene scene;
  PlanRequest request;
};
StatusOr<MbmCase> LoadMbmCase(const std::string& panda_dir, const std::string& dir,
                              const std::string& id) {
  MbmCase c;
  TRAJOPT_ASSIGN_OR_RETURN(auto source, kinematics::RobotSourceFromFiles(
                                            panda_dir + "/panda.urdf", panda_dir + "/panda.srdf"));
  TRAJOPT_ASSIGN_OR_RETURN(c.model, kinematics::RobotModel::Load(source));
  TRAJOPT_ASSIGN_OR_RETURN(c.scene, io::LoadPlanningSceneYaml(dir + "/scene" + id + ".yaml"));
  TRAJOPT_ASSIGN_OR_RETURN(io::MotionPlanRequest mpr,
                           io::LoadMotionPlanRequestYaml(dir + "/request" + id + ".yaml"));
  TRAJOPT_ASSIGN_OR_RETURN(c.request, io::ToPlanRequest(mpr, *c.model, "request" + id + ".yaml"));
  return c;
}

// The Panda's L-shaped link5 hull overlaps link7's when the wrist bends, and
// the swept hulls of two moving links overlap where they never meet at the
// same time. Swept self pairs left phantom violations that stalled this
// straight-line plan in 'penalty limit' while the swept witness was split
// between the two poses by their support points (arbitrary for a face
// contact); split by the GJK simplex (narrowphase.h, SweptWitness) both modes
// leave the shelf.
TEST(Planner, StraightLineLeavesTheShelfWithSelfPairsAtTheWaypointsOrSwept) {
  TRAJOPT_REQUIRE_SHARED(panda, "robots/panda");
  TRAJOPT_REQUIRE_SHARED(dir, "benchmarks/mbm_panda/bookshelf_small_panda");
  auto problem = LoadMbmCase(panda, dir, "0002");
  ASSERT_TRUE(problem.ok()) << problem.status();
  PlanRequest* request = &problem->request;
  request->init = InitKind::kStraightLine;
  // 20 waypoints and the paper's 0.1 rad trust region, the settings under
  // which this problem showed the phantom.
  request->num_steps = 20;
  request->sco.initial_trust_region = 0.1;
  ASSERT_FALSE(request->collision.swept_self_collision);
  const Planner planner = PlannerFor(problem->model);
  auto at_waypoints = planner.Plan(problem->scene, *request);
  ASSERT_TRUE(at_waypoints.ok()) << at_waypoints.status();
  EXPECT_TRUE(at_waypoints->success) << at_waypoints->message;

  request->collision.swept_self_collision = true;
  auto swept = planner.Plan(problem->scene, *request);
  ASSERT_TRUE(swept.ok()) << swept.status();
  EXPECT_TRUE(swept->success) << swept->message;
  EXPECT_LE(swept->violations.at("collision"), request->sco.constraint_tolerance);
}

// A problem the straight line does not solve, so that inits run in
// parallel batches: the answer is the same with 1, 2 and 4 threads, in one
// prepared scene shared by every thread, and twice in a row.
TEST(Planner, ParallelInitsGiveTheSameAnswerAsOneThread) {
  TRAJOPT_REQUIRE_SHARED(panda, "robots/panda");
  TRAJOPT_REQUIRE_SHARED(dir, "benchmarks/mbm_panda/bookshelf_small_panda");
  auto problem = LoadMbmCase(panda, dir, "0032");
  ASSERT_TRUE(problem.ok()) << problem.status();
  auto scene = PreparedScene::Build(problem->scene);
  ASSERT_TRUE(scene.ok()) << scene.status();
  const Planner planner = PlannerFor(problem->model);
  auto one = planner.Plan(**scene, problem->request);
  ASSERT_TRUE(one.ok()) << one.status();
  ASSERT_TRUE(one->success) << one->message;
  ASSERT_GT(one->inits_tried, 1);
  for (int threads : {2, 4, 2}) {
    PlanRequest request = problem->request;
    request.threads = threads;
    auto parallel = planner.Plan(**scene, request);
    ASSERT_TRUE(parallel.ok()) << parallel.status();
    EXPECT_EQ(parallel->trajectory, one->trajectory) << threads << " threads";
    EXPECT_EQ(parallel->inits_tried, one->inits_tried) << threads << " threads";
    EXPECT_TRUE(parallel->collision_free);
  }
}

// A caller's cancel (the progress callback) ends the portfolio as
// CANCELLED with the best attempt's trajectory, validated, whichever
// attempt that was: here during the first optimization, and at the start of
// the next one (each optimization's iterations count from 1).
TEST(Planner, ACancelledPortfolioReturnsItsBestAttemptValidated) {
  TRAJOPT_REQUIRE_SHARED(panda, "robots/panda");
  TRAJOPT_REQUIRE_SHARED(dir, "benchmarks/mbm_panda/bookshelf_small_panda");
  auto problem = LoadMbmCase(panda, dir, "0032");
  ASSERT_TRUE(problem.ok()) << problem.status();
  auto scene = PreparedScene::Build(problem->scene);
  ASSERT_TRUE(scene.ok()) << scene.status();
  const Planner planner = PlannerFor(problem->model);
  for (const bool in_second_init : {false, true}) {
    int iterations = 0;
    const ProgressCallback progress = [&](const sco::IterationSummary& s) {
      ++iterations;
      return in_second_init ? !(s.iteration == 1 && iterations > 1) : iterations < 2;
    };
    auto result = planner.Plan(**scene, problem->request, progress);
    ASSERT_TRUE(result.ok()) << result.status();
    EXPECT_EQ(result->termination, sco::Termination::kCancelled) << result->message;
    // (A refinement of the first init also counts its iterations from 1.)
    EXPECT_LE(result->inits_tried, in_second_init ? 2 : 1);
    EXPECT_EQ(result->iterations, iterations);
    EXPECT_EQ(result->trajectory.rows(), problem->request.num_steps);
    EXPECT_EQ(result->trajectory.row(0).transpose(), problem->request.start);
    // The validator's verdict, as for any plan: a contact unless clear.
    EXPECT_GT(result->validate_time.count(), 0.0);
    EXPECT_EQ(result->first_contact.has_value(), !result->collision_free);
    EXPECT_FALSE(result->timed.time_from_start_s.empty());
  }
}

// One problem from every MotionBenchMaker scene, planned as the benchmark does.
class MbmProblem : public ::testing::TestWithParam<const char*> {};

TEST_P(MbmProblem, MultiInitPlanIsValidatedCollisionFree) {
  TRAJOPT_REQUIRE_SHARED(panda, "robots/panda");
  TRAJOPT_REQUIRE_SHARED(dir, std::string("benchmarks/mbm_panda/") + GetParam());
  auto problem = LoadMbmCase(panda, dir, "0001");
  ASSERT_TRUE(problem.ok()) << problem.status();
  const Planner planner = PlannerFor(problem->model);
  auto result = planner.Plan(problem->scene, problem->request);
  ASSERT_TRUE(result.ok()) << result.status();
  EXPECT_TRUE(result->success) << result->message << " inits " << result->inits_tried;
  EXPECT_TRUE(result->collision_free);
}

INSTANTIATE_TEST_SUITE_P(Panda, MbmProblem,
                         ::testing::Values("bookshelf_small_panda", "bookshelf_tall_panda",
                                           "bookshelf_thin_panda", "box_panda", "cage_panda",
                                           "table_pick_panda", "table_under_pick_panda"));

}  // namespace
}  // namespace trajopt::planning
