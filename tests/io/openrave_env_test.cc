#include "engine/io/openrave_env.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <iostream>
#include <map>
#include <string>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "engine/collision/robot_geometry.h"
#include "engine/io/trajopt_json.h"
#include "engine/planning/planner.h"
#include "tests/support/shared_data.h"

namespace trajopt::io {
namespace {

using ::testing::HasSubstr;

StatusOr<OpenRaveEnv> Parse(const std::string& xml) { return ParseOpenRaveEnv(xml, "e.xml"); }

// The object `id` of `env`, failing the test when there is none.
const collision::SceneObject& Object(const OpenRaveEnv& env, const std::string& id) {
  for (const collision::SceneObject& o : env.scene.objects) {
    if (o.id == id) return o;
  }
  ADD_FAILURE() << "no object " << id;
  static const collision::SceneObject none;
  return none;
}

// |cos| of the angle between the cylinder's axis (our z) and `direction`.
double AxisAlignment(const collision::SceneObject& o, const Eigen::Vector3d& direction) {
  return std::abs(o.X_WO.linear().col(2).dot(direction.normalized()));
}

TEST(OpenRaveEnv, ComposesKinBodyBodyAndGeomPosesWithFullBoxSizes) {
  auto env = Parse(R"(<Environment>
    <KinBody name="table">
      <Translation>1 2 3</Translation>
      <RotationAxis>0 0 1 90</RotationAxis>
      <Body type="static" name="top">
        <Translation>0 0 0.5</Translation>
        <Geom type="box">
          <Translation>0.5 0 0</Translation>
          <extents>0.1 0.2 0.3</extents>
          <diffuseColor>1 0 0</diffuseColor>
        </Geom>
      </Body>
    </KinBody></Environment>)");
  ASSERT_TRUE(env.ok()) << env.status();
  ASSERT_EQ(env->scene.objects.size(), 1u);
  const collision::SceneObject& top = Object(*env, "table/top");
  EXPECT_TRUE(std::get<Box>(top.shape).size_m.isApprox(Eigen::Vector3d(0.2, 0.4, 0.6)));
  // The kinbody's quarter turn about z carries the body's and geom's offsets.
  EXPECT_TRUE(top.X_WO.translation().isApprox(Eigen::Vector3d(1, 2.5, 3.5)))
      << top.X_WO.translation().transpose();
  EXPECT_TRUE(top.X_WO.linear().isApprox(
      Eigen::AngleAxisd(M_PI / 2, Eigen::Vector3d::UnitZ()).toRotationMatrix()));
  EXPECT_TRUE(env->robots.empty());
}

// Later rotations apply after earlier ones, whatever the element; a
// translation is not turned by a rotation given before or after it.
TEST(OpenRaveEnv, RotationsComposeInFileOrderAndQuaternionsAreWFirst) {
  auto env = Parse(R"(<Environment><KinBody name="k"><Body name="b">
      <Geom type="box"><extents>1 1 1</extents>
        <rotationaxis>1 0 0 90</rotationaxis><translation>0 1 0</translation>
        <quat>0.7071067811865476 0 0 0.7071067811865476</quat></Geom>
      <Geom type="sphere"><radius>0.2</radius>
        <RotationMat>0 -1 0 1 0 0 0 0 1</RotationMat></Geom>
    </Body></KinBody></Environment>)");
  ASSERT_TRUE(env.ok()) << env.status();
  const collision::SceneObject& box = Object(*env, "k/b/0");
  const Eigen::Matrix3d Rz =
      Eigen::AngleAxisd(M_PI / 2, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  const Eigen::Matrix3d Rx =
      Eigen::AngleAxisd(M_PI / 2, Eigen::Vector3d::UnitX()).toRotationMatrix();
  EXPECT_TRUE(box.X_WO.linear().isApprox(Rz * Rx));
  EXPECT_TRUE(box.X_WO.translation().isApprox(Eigen::Vector3d(0, 1, 0)));
  const collision::SceneObject& ball = Object(*env, "k/b/1");
  EXPECT_DOUBLE_EQ(std::get<Sphere>(ball.shape).radius_m, 0.2);
  EXPECT_TRUE(ball.X_WO.linear().isApprox(Rz));
}

// OpenRAVE's cylinders run along their frame's y axis (ours along z): an
// unrotated one lies along y, one turned 90 degrees about x stands up.
TEST(OpenRaveEnv, CylindersRunAlongTheGeomYAxis) {
  auto env = Parse(R"(<Environment><KinBody name="k"><Body name="b">
      <Geom type="cylinder"><radius>0.05</radius><height>0.8</height>
        <translation>0 0 1</translation></Geom>
      <Geom type="cylinder"><radius>0.02</radius><height>0.75</height>
        <rotationaxis>1 0 0 -90</rotationaxis></Geom>
    </Body></KinBody></Environment>)");
  ASSERT_TRUE(env.ok()) << env.status();
  const collision::SceneObject& lying = Object(*env, "k/b/0");
  EXPECT_DOUBLE_EQ(std::get<Cylinder>(lying.shape).radius_m, 0.05);
  EXPECT_DOUBLE_EQ(std::get<Cylinder>(lying.shape).length_m, 0.8);
  EXPECT_NEAR(AxisAlignment(lying, Eigen::Vector3d::UnitY()), 1, 1e-12);
  EXPECT_TRUE(lying.X_WO.translation().isApprox(Eigen::Vector3d(0, 0, 1)));
  EXPECT_NEAR(AxisAlignment(Object(*env, "k/b/1"), Eigen::Vector3d::UnitZ()), 1, 1e-12);
}

TEST(OpenRaveEnv, BodiesOffsetFromEarlierBodiesAndUnnamedOnesAreNumbered) {
  auto env = Parse(R"(<Environment><KinBody name="room">
      <translation>0 0 1</translation>
      <Body name="floor"><translation>1 0 0</translation><rotationaxis>0 0 1 90</rotationaxis>
        <Geom type="box"><extents>1 1 0.1</extents></Geom></Body>
      <Body name="wall"><offsetfrom>floor</offsetfrom><translation>1 0 0</translation>
        <Geom type="box"><extents>0.1 1 1</extents></Geom></Body>
      <Body><Mass type="mimicgeom"><density>1</density></Mass>
        <Geom type="sphere"><radius>0.1</radius></Geom></Body>
      <Joint name="hinge" type="hinge"><body>floor</body><body>wall</body></Joint>
    </KinBody></Environment>)");
  ASSERT_TRUE(env.ok()) << env.status();
  ASSERT_EQ(env->scene.objects.size(), 3u);
  // wall = floor * its own offset: (1, 0, 0) turned a quarter about z.
  EXPECT_TRUE(Object(*env, "room/wall").X_WO.translation().isApprox(Eigen::Vector3d(1, 1, 1)));
  EXPECT_TRUE(Object(*env, "room/2").X_WO.translation().isApprox(Eigen::Vector3d(0, 0, 1)));
  ASSERT_EQ(env->notes.size(), 1u);
  EXPECT_THAT(env->notes[0], HasSubstr("kinbody 'room': 1 joint(s) held at the file's pose"));
}

TEST(OpenRaveEnv, SkipsRobotsWithANoteAndKeepsTheirJointValues) {
  auto env = Parse(R"(<Environment>
    <Robot file="robots/pr2-beta-static.zae" name="pr2">
      <translation>0.5 0 0</translation><jointvalues>0 0.31 -1e-3</jointvalues></Robot>
    <KinBody name="box"><Body name="b"><Geom type="box"><extents>1 1 1</extents></Geom></Body>
    </KinBody></Environment>)");
  ASSERT_TRUE(env.ok()) << env.status();
  EXPECT_EQ(env->scene.objects.size(), 1u);
  ASSERT_EQ(env->robots.size(), 1u);
  EXPECT_EQ(env->robots[0].name, "pr2");
  EXPECT_EQ(env->robots[0].file, "robots/pr2-beta-static.zae");
  EXPECT_EQ(env->robots[0].joint_values, (std::vector<double>{0, 0.31, -1e-3}));
  EXPECT_TRUE(env->robots[0].X_WR.translation().isApprox(Eigen::Vector3d(0.5, 0, 0)));
  ASSERT_EQ(env->notes.size(), 1u);
  EXPECT_EQ(
      env->notes[0],
      "line 2: <Robot> 'pr2' (robots/pr2-beta-static.zae) skipped: register the robot itself");
}

TEST(OpenRaveEnv, RejectsWhatItCannotReadNamingLineAndElement) {
  const std::string unsupported = kOpenRaveEnvUnsupported;
  const std::string invalid = kOpenRaveEnvInvalid;
  const auto body = [](const std::string& inner) {
    return "<Environment><KinBody name=\"k\"><Body name=\"b\">\n" + inner +
           "\n</Body></KinBody></Environment>";
  };
  const std::map<std::string, std::pair<std::string, std::string>> cases = {
      {body("<Geom type=\"trimesh\"><data>m.stl</data></Geom>"),
       {unsupported, "e.xml: line 2: <Geom>: type 'trimesh' is not supported"}},
      {body("<Geom type=\"box\"><extents>1 1 1</extents><collision>m.stl</collision></Geom>"),
       {unsupported, "e.xml: line 2: <collision>: mesh files are not read"}},
      {body("<Geom type=\"box\"><extents>1 1 1</extents><radius>1</radius></Geom>"),
       {unsupported, "line 2: <radius>: in a box geom is not supported"}},
      {body("<Lump/>"), {unsupported, "line 2: <Lump>: in body 'k/b' is not supported"}},
      {"<Environment><KinBody name=\"t\" file=\"data/ikeatable.kinbody.xml\"/></Environment>",
       {unsupported,
        "<KinBody>: 't': file 'data/ikeatable.kinbody.xml': kinbody files are not read"}},
      {"<Environment><KinBody name=\"a\"><KinBody name=\"b\"/></KinBody></Environment>",
       {unsupported, "<KinBody>: in kinbody 'a' is not supported"}},
      {"<Environment><Sensor/></Environment>", {unsupported, "<Sensor>: is not supported"}},
      {"<Robot name=\"r\"/>", {unsupported, "<Robot>: is a robot file, not an environment"}},
      {body("<Geom type=\"box\"></Geom>"), {invalid, "line 2: <Geom>: a box needs <extents>"}},
      {body("<Geom type=\"cylinder\"><radius>1</radius></Geom>"),
       {invalid, "<Geom>: a cylinder needs <radius> and <height>"}},
      {body("<Geom type=\"box\"><extents>1 1</extents></Geom>"),
       {invalid, "<extents>: expected 3 numbers, got 2"}},
      {body("<Geom type=\"box\"><extents>1 x 1</extents></Geom>"),
       {invalid, "<extents>: 'x' is not a finite number"}},
      {body("<Geom type=\"sphere\"><radius>1</radius><radius>2</radius></Geom>"),
       {invalid, "<radius>: given twice"}},
      {body("<Geom type=\"sphere\"><radius>nan</radius></Geom>"),
       {invalid, "'nan' is not a finite number"}},
      {body("<Geom type=\"box\"><extents>1 1 1</extents><rotationaxis>0 0 0 "
            "90</rotationaxis></Geom>"),
       {invalid, "<rotationaxis>: the rotation axis is zero"}},
      {body("<Geom type=\"box\"><extents>1 1 1</extents><rotationmat>1 0 0 0 1 0 0 0 "
            "2</rotationmat></Geom>"),
       {invalid, "<rotationmat>: is not a rotation matrix"}},
      {body("<Geom><extents>1 1 1</extents></Geom>"), {invalid, "<Geom>: needs a type"}},
      {body("<offsetfrom>nowhere</offsetfrom>"),
       {invalid, "<offsetfrom>: no earlier body 'nowhere' in kinbody 'k'"}},
      {body("<Geom type=\"box\"><extents>-1 1 1</extents></Geom>"),
       {invalid, "e.xml: scene object 'k/b'"}},
      {"<Environment><KinBody><Body/></KinBody></Environment>",
       {invalid, "<KinBody>: needs a name"}},
      {"<Environment><KinBody name=\"k\"><Body name=\"b\"><Geom type=\"sphere\"><radius>1</radius>"
       "</Geom></Body></KinBody><KinBody name=\"k\"><Body name=\"b\"><Geom type=\"sphere\">"
       "<radius>1</radius></Geom></Body></KinBody></Environment>",
       {invalid, "e.xml: scene object 'k/b': id is used twice"}},
      {"<Environment><KinBody name=\"k\">", {invalid, "e.xml: line 1: malformed XML"}},
      {"<robot/>", {unsupported, "is a robot file"}},
      {"<world/>", {invalid, "the root element must be <Environment> or <KinBody>"}},
  };
  for (const auto& [xml, expected] : cases) {
    auto env = Parse(xml);
    ASSERT_FALSE(env.ok()) << xml;
    EXPECT_EQ(ReasonOf(env.status()), expected.first) << xml << ": " << env.status();
    EXPECT_THAT(std::string(env.status().message()), HasSubstr(expected.second)) << xml;
  }
}

TEST(OpenRaveEnv, BoundsTheInput) {
  auto big = Parse(std::string(kMaxOpenRaveEnvBytes + 1, ' '));
  ASSERT_FALSE(big.ok());
  EXPECT_EQ(ReasonOf(big.status()), kOpenRaveEnvInvalid);
  std::string many = "<Environment><KinBody name=\"k\"><Body name=\"b\">";
  for (size_t k = 0; k <= kMaxOpenRaveEnvGeoms; ++k) {
    many += "<Geom type=\"sphere\"><radius>1</radius></Geom>";
  }
  many += "</Body></KinBody></Environment>";
  auto crowded = Parse(many);
  ASSERT_FALSE(crowded.ok());
  EXPECT_THAT(std::string(crowded.status().message()), HasSubstr("more than 10000 geoms"));
  auto missing = LoadOpenRaveEnv("/nonexistent/e.env.xml");
  EXPECT_EQ(ReasonOf(missing.status()), "FILE_NOT_FOUND");
}

// Every OpenRAVE file of the original TrajOpt loads, or is refused as
// unsupported naming what.
TEST(OpenRaveEnv, ReadsOrRefusesEveryTrajOptEnvironment) {
  TRAJOPT_REQUIRE_SHARED(dir, "trajopt_json");
  const std::map<std::string, std::string> refused = {
      {"boxbot.xml", "boxbot.xml: line 1: <Robot>: is a robot file"},
      {"carbot.xml", "carbot.xml: line 1: <Robot>: is a robot file"},
      {"needlebot.xml", "needlebot.xml: line 1: <Robot>: is a robot file"},
      {"obstacle.robot.xml", "obstacle.robot.xml: line 1: <Robot>: is a robot file"},
      {"three_links.robot.xml", "three_links.robot.xml: line 1: <Robot>: is a robot file"},
      {"test2.env.xml", "file 'data/ikeatable.kinbody.xml': kinbody files are not read"},
  };
  const std::map<std::string, size_t> objects = {
      {"3link_pushing.env.xml", 2},    {"bookshelves.env.xml", 6},      {"box.xml", 1},
      {"cargapprob.env.xml", 2},       {"carprob.env.xml", 1},          {"jagged_narrow.xml", 5},
      {"kitchen.env.xml", 50},         {"kitchen_counter.env.xml", 52}, {"needleprob.env.xml", 1},
      {"obstructed_door.env.xml", 16}, {"pr2-door.env.xml", 8},         {"pr2_lifting.env.xml", 6},
      {"pr2_pushing.env.xml", 4},      {"pr2_table.env.xml", 1},        {"table.xml", 1},
      {"tabletop.env.xml", 1},
  };
  int seen = 0;
  for (const auto& entry : std::filesystem::directory_iterator(dir)) {
    if (entry.path().extension() != ".xml") continue;
    ++seen;
    const std::string name = entry.path().filename().string();
    auto env = LoadOpenRaveEnv(entry.path().string());
    if (refused.count(name)) {
      ASSERT_FALSE(env.ok()) << name;
      EXPECT_EQ(ReasonOf(env.status()), kOpenRaveEnvUnsupported) << env.status();
      EXPECT_THAT(std::string(env.status().message()), HasSubstr(refused.at(name)));
    } else {
      ASSERT_TRUE(objects.count(name)) << "new file " << name << ": " << env.status();
      ASSERT_TRUE(env.ok()) << env.status();
      EXPECT_EQ(env->scene.objects.size(), objects.at(name)) << name;
    }
  }
  EXPECT_EQ(seen, 22);

  // The table of obstructed_door stands on four legs turned -90 degrees
  // about x: upright, as OpenRAVE's y-axis cylinders make them.
  auto door = LoadOpenRaveEnv(dir + "/obstructed_door.env.xml");
  ASSERT_TRUE(door.ok()) << door.status();
  const collision::SceneObject& leg = Object(*door, "table/table/1");
  EXPECT_NEAR(AxisAlignment(leg, Eigen::Vector3d::UnitZ()), 1, 1e-9);
  // The paper's table: top at 0.80 + 0.06 m, 1.7 x 1.1 m, 1.1 m ahead.
  auto table = LoadOpenRaveEnv(dir + "/pr2_table.env.xml");
  ASSERT_TRUE(table.ok()) << table.status();
  const collision::SceneObject& top = Object(*table, "table/table_link");
  EXPECT_TRUE(std::get<Box>(top.shape).size_m.isApprox(Eigen::Vector3d(1.7, 1.1, 0.12)));
  EXPECT_TRUE(top.X_WO.translation().isApprox(Eigen::Vector3d(1.1, 0, 0.8)));
}

// The paper's own PR2 problem, arm_around_table.json: the right arm swings
// from beside the robot to under the table's near edge. The original's test
// (joschu/trajopt src/trajopt/test/planning-unit.cpp) plans it in table.xml
// with every PR2 DOF at 0. pr2_table.env.xml holds a thicker, higher table
// (top 0.86 m, not 0.645 m) and the torso at 0.31 m: its 39 joint values are
// pr2-beta-static's DOFs, twelve caster DOFs, then torso_lift_joint, head
// pan and tilt, the left arm from 15, the right arm from 27.
class ArmAroundTable : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    const auto shared = testing::SharedDir();
    if (!shared) return;
    const std::string pr2 = *shared + "/robots/pr2";
    if (!std::filesystem::exists(pr2)) return;
    auto source = kinematics::RobotSourceFromFiles(pr2 + "/pr2_description/urdf/robot.xml",
                                                   pr2 + "/pr2_whole_body.srdf");
    ASSERT_TRUE(source.ok()) << source.status();
    auto model = kinematics::RobotModel::Load(*source, {.max_hull_vertices = 32});
    ASSERT_TRUE(model.ok()) << model.status();
    auto geometry = collision::RobotGeometry::Build(*model);
    ASSERT_TRUE(geometry.ok()) << geometry.status();
    geometry_ = new std::shared_ptr<const collision::RobotGeometry>(*geometry);
  }
  static void TearDownTestSuite() {
    delete geometry_;
    geometry_ = nullptr;
  }

  void SetUp() override {
    TRAJOPT_REQUIRE_SHARED(dir, "trajopt_json");
    TRAJOPT_REQUIRE_SHARED(robot, "robots/pr2/pr2_whole_body.srdf");
    ASSERT_NE(geometry_, nullptr);
    dir_ = dir;
  }

  // The problem for the right arm, every other DOF at 0 but the torso.
  static StatusOr<planning::PlanRequest> Request(const std::string& problem, double torso_m) {
    const kinematics::RobotModel& model = *(*geometry_)->model;
    TRAJOPT_ASSIGN_OR_RETURN(planning::PlanRequest request,
                             LoadTrajOptJson(problem, model, {.group = "right_arm", .start = {}}));
    request.fixed_positions = Eigen::VectorXd::Zero(model.num_dofs());
    request.fixed_positions(*model.FindDof("torso_lift_joint")) = torso_m;
    return request;
  }

  static std::shared_ptr<const collision::RobotGeometry>* geometry_;
  std::string dir_;  // ../shared/trajopt_json
};
std::shared_ptr<const collision::RobotGeometry>* ArmAroundTable::geometry_ = nullptr;

TEST_F(ArmAroundTable, PlansThePaperProblemCollisionFreeAsTheOriginalSetsItUp) {
  auto env = LoadOpenRaveEnv(dir_ + "/table.xml");
  ASSERT_TRUE(env.ok()) << env.status();
  const planning::Planner planner(*geometry_);
  auto scene = planning::PreparedScene::Build(env->scene);
  ASSERT_TRUE(scene.ok()) << scene.status();
  for (const std::string problem : {"arm_around_table.json", "arm_around_table_continuous.json"}) {
    auto request = Request(dir_ + "/" + problem, 0);
    ASSERT_TRUE(request.ok()) << request.status();
    auto result = planner.Plan(**scene, *request);
    ASSERT_TRUE(result.ok()) << result.status();
    EXPECT_TRUE(result->collision_free) << problem << ": " << result->message;
    EXPECT_TRUE(result->success) << problem << ": " << result->message;
    std::cout << problem << " in table.xml: " << result->iterations << " iterations, optimize "
              << result->optimize_time.count() << " s, total " << result->total_time.count()
              << " s\n";
  }
}

// The goal's elbow reaches into pr2_table.env.xml's table (at its torso
// height, 0.31 m), so no plan of this problem is collision-free there.
TEST_F(ArmAroundTable, ItsGoalTouchesTheTableOfPr2TableEnv) {
  auto env = LoadOpenRaveEnv(dir_ + "/pr2_table.env.xml");
  ASSERT_TRUE(env.ok()) << env.status();
  ASSERT_EQ(env->robots.size(), 1u);
  ASSERT_EQ(env->robots[0].joint_values.size(), 39u);
  const double torso_m = env->robots[0].joint_values[12];
  EXPECT_DOUBLE_EQ(torso_m, 0.31);
  auto request = Request(dir_ + "/arm_around_table.json", torso_m);
  ASSERT_TRUE(request.ok()) << request.status();
  // Resting at the goal.
  request->start = std::get<planning::JointGoal>(request->goal).positions;
  request->init = planning::InitKind::kStraightLine;
  request->initial_trajectory.resize(0, 0);
  const planning::Planner planner(*geometry_);
  auto still = planner.Plan(env->scene, *request);
  ASSERT_TRUE(still.ok()) << still.status();
  EXPECT_FALSE(still->collision_free);
  ASSERT_TRUE(still->first_contact.has_value());
  EXPECT_EQ(still->first_contact->other, "table/table_link");
  EXPECT_EQ(still->first_contact->link, "r_elbow_flex_link");
}

}  // namespace
}  // namespace trajopt::io
