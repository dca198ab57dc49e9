#include <cmath>
#include <limits>
#include <string>
#include <thread>
#include <vector>

#include <fmt/format.h>
#include <gtest/gtest.h>
#include <Eigen/Geometry>

#include "engine/collision/validator.h"
#include "engine/common/joint_timeline.h"
#include "tests/collision/mbm_scene.h"
#include "tests/support/shared_data.h"

namespace trajopt::collision {
namespace {

using kinematics::RobotModel;

constexpr double kInf = std::numeric_limits<double>::infinity();

std::shared_ptr<const RobotModel> DemoArm() {
  const std::string dir = trajopt::testing::SourceDir() + "/models/demo_arm/";
  auto source = kinematics::RobotSourceFromFiles(dir + "demo_arm.urdf", dir + "demo_arm.srdf");
  EXPECT_TRUE(source.ok()) << source.status();
  auto model = RobotModel::Load(*source);
  EXPECT_TRUE(model.ok()) << model.status();
  return *model;
}

JointTimeline Timeline(std::vector<double> times_s, std::vector<Eigen::VectorXd> positions) {
  auto timeline = JointTimeline::Create(std::move(times_s), std::move(positions));
  EXPECT_TRUE(timeline.ok()) << timeline.status();
  return *timeline;
}

Eigen::Isometry3d At(double x, double y, double yaw = 0) {
  Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
  X.translation() = Eigen::Vector3d(x, y, 0);
  X.linear() = Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  return X;
}

// Demo arms in an empty scene. Straight up the arm is 1.24 m tall; leaning
// by joint_2 = 1.2 it reaches about 0.9 m along its base's +x, so two arms
// 1.4 m apart facing each other touch only when both lean at once.
struct DemoCell {
  DemoCell() {
    model = DemoArm();
    auto built = ValidatorRobot::Build(model);
    EXPECT_TRUE(built.ok()) << built.status();
    robot = *built;
    auto built_scene = ValidatorScene::Build(Scene{});
    EXPECT_TRUE(built_scene.ok()) << built_scene.status();
    empty = *built_scene;
  }
  Eigen::VectorXd Lean(double joint_2) const {
    Eigen::VectorXd q = Eigen::VectorXd::Zero(model->num_dofs());
    q(*model->FindDof("joint_2")) = joint_2;
    return q;
  }
  // "name/link" with a link of the demo arm.
  bool IsLinkOf(const std::string& name, const std::string& qualified) const {
    const std::string prefix = name + "/";
    return qualified.rfind(prefix, 0) == 0 &&
           model->FindLink(qualified.substr(prefix.size())).has_value();
  }

  std::shared_ptr<const RobotModel> model;
  std::shared_ptr<const ValidatorRobot> robot;
  std::shared_ptr<const ValidatorScene> empty;
  const Eigen::Isometry3d facing_a = At(1.4, 0, M_PI);  // b's base, facing a
};

TEST(ValidateInTime, FindsTwoRobotsWhoseMotionsCrossAtTheSameTime) {
  DemoCell cell;
  const Eigen::VectorXd up = cell.Lean(0), lean = cell.Lean(1.2);
  const JointTimeline motion = Timeline({0, 1, 2}, {up, lean, up});
  const std::vector<PlacedRobot> robots = {{"a", cell.robot.get(), At(0, 0), &motion},
                                           {"b", cell.robot.get(), cell.facing_a, &motion}};

  // Each alone sweeps the same path clear of the scene and itself...
  for (int r = 0; r < 2; ++r) {
    auto alone = ValidateInTime({robots[r]}, 0, *cell.empty, 0, 2);
    ASSERT_TRUE(alone.ok()) << alone.status();
    EXPECT_TRUE(alone->collision_free);
  }
  // ...together they meet once both lean far enough, before the turn at 1 s.
  auto verdict = ValidateInTime(robots, 0, *cell.empty, 0, 2);
  ASSERT_TRUE(verdict.ok()) << verdict.status();
  EXPECT_FALSE(verdict->collision_free);
  EXPECT_TRUE(verdict->within_limits);
  ASSERT_TRUE(verdict->first_contact.has_value());
  const TrajectoryContact& contact = *verdict->first_contact;
  EXPECT_GT(contact.time, 0.4);
  EXPECT_LT(contact.time, 1.0);
  EXPECT_TRUE(cell.IsLinkOf("a", contact.link)) << contact.link;
  EXPECT_TRUE(cell.IsLinkOf("b", contact.other)) << contact.other;
  EXPECT_EQ(contact.other_robot, "b");
  EXPECT_FALSE(contact.self);
  EXPECT_GE(contact.depth_m, 0.0);

  // b, checked against a, meets it at the same time (the two are mirror
  // images).
  auto from_b = ValidateInTime(robots, 1, *cell.empty, 0, 2);
  ASSERT_TRUE(from_b.ok()) << from_b.status();
  ASSERT_TRUE(from_b->first_contact.has_value());
  EXPECT_NEAR(from_b->first_contact->time, contact.time, 1e-9);
  EXPECT_TRUE(cell.IsLinkOf("b", from_b->first_contact->link));
  EXPECT_EQ(from_b->first_contact->other_robot, "a");
}

TEST(ValidateInTime, PassesTheSamePathsOffsetInTime) {
  DemoCell cell;
  const Eigen::VectorXd up = cell.Lean(0), lean = cell.Lean(1.2);
  const JointTimeline first = Timeline({0, 1, 2}, {up, lean, up});
  const JointTimeline later = Timeline({2, 3, 4}, {up, lean, up});
  const std::vector<PlacedRobot> robots = {{"a", cell.robot.get(), At(0, 0), &first},
                                           {"b", cell.robot.get(), cell.facing_a, &later}};
  for (int moving = 0; moving < 2; ++moving) {
    auto verdict = ValidateInTime(robots, moving, *cell.empty, 0, 4);
    ASSERT_TRUE(verdict.ok()) << verdict.status();
    EXPECT_TRUE(verdict->collision_free)
        << "robot " << moving << " touches " << verdict->first_contact->other << " at "
        << verdict->first_contact->time << " s";
    // Fewer than half the 2,001 states of the former 2 ms time step.
    EXPECT_LT(verdict->states_checked, 1000);
  }
}

TEST(ValidateInTime, FindsARobotPassingWhereAnotherRestsAfterItsMotion) {
  DemoCell cell;
  const Eigen::VectorXd up = cell.Lean(0), lean = cell.Lean(1.2);
  const JointTimeline parks = Timeline({0, 1}, {up, lean});  // then rests leaning
  const JointTimeline passes = Timeline({2, 3, 4}, {up, lean, up});
  const std::vector<PlacedRobot> robots = {{"a", cell.robot.get(), At(0, 0), &parks},
                                           {"b", cell.robot.get(), cell.facing_a, &passes}};

  // Until b sets off, a's motion and rest are clear.
  auto before = ValidateInTime(robots, 0, *cell.empty, 0, 1.5);
  ASSERT_TRUE(before.ok()) << before.status();
  EXPECT_TRUE(before->collision_free);

  // Over the rest too, b reaches the parked a while leaning towards it.
  auto verdict = ValidateInTime(robots, 0, *cell.empty, 0, 4);
  ASSERT_TRUE(verdict.ok()) << verdict.status();
  EXPECT_FALSE(verdict->collision_free);
  ASSERT_TRUE(verdict->first_contact.has_value());
  EXPECT_GT(verdict->first_contact->time, 2.0);
  EXPECT_LE(verdict->first_contact->time, 3.0);
  EXPECT_TRUE(cell.IsLinkOf("b", verdict->first_contact->other));

  // b, planned against the parked a, sees the same.
  auto from_b = ValidateInTime(robots, 1, *cell.empty, 2, 4);
  ASSERT_TRUE(from_b.ok()) << from_b.status();
  EXPECT_FALSE(from_b->collision_free);
  EXPECT_EQ(from_b->first_contact->other_robot, "a");
}

// The one state where b reaches a is b's turning point: not a breakpoint of
// a, nor an end of the interval. At either end they are apart.
TEST(ValidateInTime, FindsTheContactAtAnotherRobotsTurningPoint) {
  DemoCell cell;
  const Eigen::VectorXd up = cell.Lean(0), lean = cell.Lean(1.2);
  const JointTimeline rests = JointTimeline::Resting(lean);
  const JointTimeline swings = Timeline({0, 1.3, 2.6}, {up, lean, up});
  const std::vector<PlacedRobot> robots = {{"a", cell.robot.get(), At(0, 0), &rests},
                                           {"b", cell.robot.get(), cell.facing_a, &swings}};

  for (double end : {0.0, 2.6}) {
    auto at_end = ValidateInTime(robots, 0, *cell.empty, end, end);
    ASSERT_TRUE(at_end.ok()) << at_end.status();
    EXPECT_TRUE(at_end->collision_free) << end << " s";
    EXPECT_EQ(at_end->states_checked, 1);
  }
  auto verdict = ValidateInTime(robots, 0, *cell.empty, 0, 2.6);
  ASSERT_TRUE(verdict.ok()) << verdict.status();
  EXPECT_FALSE(verdict->collision_free);
  ASSERT_TRUE(verdict->first_contact.has_value());
  EXPECT_GT(verdict->first_contact->time, 0.0);
  EXPECT_LE(verdict->first_contact->time, 1.3);
  EXPECT_EQ(verdict->first_contact->other_robot, "b");
}

// A robot far away (b, 5 m off) is certified for its whole motion in few
// states, and an interval in which nobody moves in one.
TEST(ValidateInTime, ChecksFarOrRestingRobotsInFewStates) {
  DemoCell cell;
  const Eigen::VectorXd up = cell.Lean(0);
  Eigen::VectorXd turned = up;
  turned(*cell.model->FindDof("joint_1")) = 0.999;
  const JointTimeline rests = JointTimeline::Resting(up);
  const JointTimeline turns = Timeline({0, 0.999, 3}, {up, turned, turned});
  const std::vector<PlacedRobot> robots = {{"a", cell.robot.get(), At(0, 0), &rests},
                                           {"b", cell.robot.get(), At(5, 0), &turns}};

  auto count = [&](double begin, double end) {
    auto verdict = ValidateInTime(robots, 0, *cell.empty, begin, end);
    EXPECT_TRUE(verdict.ok()) << verdict.status();
    EXPECT_TRUE(verdict->collision_free);
    return verdict->states_checked;
  };
  EXPECT_EQ(count(0, 0.999), 1);
  EXPECT_EQ(count(0, 3), 1);
  EXPECT_EQ(count(1, 3), 1);
  EXPECT_EQ(count(-5, 0), 1);
  EXPECT_EQ(count(0.5, 0.5), 1);
}

TEST(ValidateInTime, PlacesTheRobotAtItsBasePoseInTheScene) {
  DemoCell cell;
  SceneObject pillar{"pillar", Box{Eigen::Vector3d(0.3, 0.3, 2.0)}, Eigen::Isometry3d::Identity()};
  pillar.X_WO.translation() = Eigen::Vector3d(3, 0, 1);
  SceneObject crate{"crate", Box{Eigen::Vector3d(0.3, 0.3, 0.6)}, Eigen::Isometry3d::Identity()};
  crate.X_WO.translation() = Eigen::Vector3d(0, 0.7, 0.6);
  auto scene = ValidatorScene::Build(Scene{{pillar, crate}});
  ASSERT_TRUE(scene.ok()) << scene.status();
  const JointTimeline upright = JointTimeline::Resting(cell.Lean(0));
  const JointTimeline leaning = JointTimeline::Resting(cell.Lean(1.2));

  auto first_contact = [&](const JointTimeline& motion, const Eigen::Isometry3d& X_WB) {
    auto verdict = ValidateInTime({{"a", cell.robot.get(), X_WB, &motion}}, 0, **scene, 0.5, 1.5);
    EXPECT_TRUE(verdict.ok()) << verdict.status();
    return verdict->first_contact;
  };
  EXPECT_EQ(first_contact(upright, At(0, 0)), std::nullopt);
  const auto in_pillar = first_contact(upright, At(3, 0));
  ASSERT_TRUE(in_pillar.has_value());
  EXPECT_EQ(in_pillar->other, "pillar");
  EXPECT_EQ(in_pillar->other_robot, "");
  EXPECT_TRUE(cell.IsLinkOf("a", in_pillar->link));
  EXPECT_EQ(in_pillar->time, 0.5);

  // Leaning along the base's +x: turned a quarter left, into the crate.
  EXPECT_EQ(first_contact(leaning, At(0, 0)), std::nullopt);
  EXPECT_EQ(first_contact(leaning, At(0, 0, -M_PI / 2)), std::nullopt);
  const auto in_crate = first_contact(leaning, At(0, 0, M_PI / 2));
  ASSERT_TRUE(in_crate.has_value());
  EXPECT_EQ(in_crate->other, "crate");
}

// A robot without joints (a fixture placed like a robot) takes part as any
// other: its motion holds an empty configuration.
TEST(ValidateInTime, TakesRobotsWithoutJoints) {
  DemoCell cell;
  kinematics::RobotSource source;
  source.name = "post.urdf";
  source.urdf_xml = R"(<robot name="post"><link name="post_link"><collision>
      <origin xyz="0 0 0.5"/><geometry><cylinder radius="0.05" length="1.0"/></geometry>
      </collision></link></robot>)";
  auto post_model = RobotModel::Load(source);
  ASSERT_TRUE(post_model.ok()) << post_model.status();
  ASSERT_EQ((*post_model)->num_dofs(), 0);
  auto post = ValidatorRobot::Build(*post_model);
  ASSERT_TRUE(post.ok()) << post.status();

  const JointTimeline stands = JointTimeline::Resting(Eigen::VectorXd());
  const JointTimeline leans = Timeline({0, 1}, {cell.Lean(0), cell.Lean(1.2)});
  const std::vector<PlacedRobot> robots = {{"arm", cell.robot.get(), At(0, 0), &leans},
                                           {"post", post->get(), At(0.7, 0), &stands}};
  for (int moving : {0, 1}) {
    auto verdict = ValidateInTime(robots, moving, *cell.empty, 0, 1);
    ASSERT_TRUE(verdict.ok()) << verdict.status();
    ASSERT_FALSE(verdict->collision_free);
    EXPECT_EQ(verdict->first_contact->other_robot, moving == 0 ? "post" : "arm");
  }
  auto post_alone = ValidateInTime({robots[1]}, 0, *cell.empty, 0, 1);
  ASSERT_TRUE(post_alone.ok()) << post_alone.status();
  EXPECT_TRUE(post_alone->collision_free);
  EXPECT_EQ(post_alone->states_checked, 1);
}

TEST(ValidateInTime, ChecksJointLimitsAtTimelinePointsAndTheIntervalEnds) {
  DemoCell cell;
  const int dof = *cell.model->FindDof("joint_4");
  const double upper = cell.model->upper_limits()(dof);
  Eigen::VectorXd inside = cell.Lean(0), outside = inside;
  inside(dof) = upper - 0.02;
  outside(dof) = upper + 0.01;
  const JointTimeline motion = Timeline({0, 1, 2}, {inside, outside, inside});
  const std::vector<PlacedRobot> robots = {{"a", cell.robot.get(), At(0, 0), &motion}};

  auto violation = [&](double begin, double end) {
    auto verdict = ValidateInTime(robots, 0, *cell.empty, begin, end);
    EXPECT_TRUE(verdict.ok()) << verdict.status();
    EXPECT_EQ(verdict->within_limits, !verdict->first_limit_violation.has_value());
    return verdict->first_limit_violation;
  };
  const auto at_point = violation(0, 2);
  ASSERT_TRUE(at_point.has_value());
  EXPECT_EQ(at_point->waypoint, 1);
  EXPECT_EQ(at_point->time, 1.0);
  EXPECT_EQ(at_point->joint, "joint_4");
  EXPECT_EQ(at_point->value, upper + 0.01);

  // The state at begin_s, between two points, is outside by 7 mm.
  const auto at_begin = violation(0.9, 1.5);
  ASSERT_TRUE(at_begin.has_value());
  EXPECT_EQ(at_begin->waypoint, -1);
  EXPECT_EQ(at_begin->time, 0.9);
  EXPECT_NEAR(at_begin->value, upper + 0.007, 1e-12);

  EXPECT_EQ(violation(1.5, 2), std::nullopt);
  EXPECT_EQ(violation(2, 5), std::nullopt);  // resting inside after the motion
}

// The thin wall of validator_test.cc, and the swing through it.
Scene ThinWall() {
  SceneObject wall;
  wall.id = "wall";
  wall.shape = Box{Eigen::Vector3d(0.7, 0.01, 1.0)};
  wall.X_WO.translation() = Eigen::Vector3d(0.6, 0, 0.7);
  return Scene{{wall}};
}

std::vector<Eigen::VectorXd> SwingThroughWall(const RobotModel& model) {
  Eigen::VectorXd a = model.default_configuration();
  a(*model.FindDof("joint_2")) = 0.8;
  Eigen::VectorXd b = a;
  a(*model.FindDof("joint_1")) = -0.6;
  b(*model.FindDof("joint_1")) = 0.6;
  return {a, b};
}

// Waypoint t at t seconds, alone: the states ValidateTrajectory checks, so
// the same answer with time in seconds.
void ExpectSameAsValidateTrajectory(const ValidatorRobot& robot, const ValidatorScene& scene,
                                    const std::vector<Eigen::VectorXd>& waypoints,
                                    const ValidationOptions& options) {
  std::vector<double> times(waypoints.size());
  for (size_t t = 0; t < times.size(); ++t) times[t] = static_cast<double>(t);
  const JointTimeline motion = Timeline(times, waypoints);
  auto expected = ValidateTrajectory(robot, scene, waypoints, options);
  auto in_time = ValidateInTime({{"r", &robot, Eigen::Isometry3d::Identity(), &motion}}, 0, scene,
                                0, times.back(), options);
  ASSERT_TRUE(expected.ok()) << expected.status();
  ASSERT_TRUE(in_time.ok()) << in_time.status();
  EXPECT_EQ(in_time->collision_free, expected->collision_free);
  EXPECT_EQ(in_time->states_checked, expected->states_checked);
  ASSERT_EQ(in_time->first_contact.has_value(), expected->first_contact.has_value());
  if (expected->first_contact) {
    EXPECT_EQ(in_time->first_contact->time, expected->first_contact->time);
    EXPECT_EQ(in_time->first_contact->link, "r/" + expected->first_contact->link);
    EXPECT_EQ(in_time->first_contact->other, expected->first_contact->self
                                                 ? "r/" + expected->first_contact->other
                                                 : expected->first_contact->other);
    EXPECT_EQ(in_time->first_contact->self, expected->first_contact->self);
    EXPECT_EQ(in_time->first_contact->depth_m, expected->first_contact->depth_m);
  }
  EXPECT_EQ(in_time->within_limits, expected->within_limits);
  ASSERT_EQ(in_time->first_limit_violation.has_value(),
            expected->first_limit_violation.has_value());
  if (expected->first_limit_violation) {
    EXPECT_EQ(in_time->first_limit_violation->waypoint, expected->first_limit_violation->waypoint);
    EXPECT_EQ(in_time->first_limit_violation->joint, expected->first_limit_violation->joint);
    EXPECT_EQ(in_time->first_limit_violation->time, expected->first_limit_violation->time);
  }
}

TEST(ValidateInTime, AgreesWithValidateTrajectoryForOneRobotOnTheDemoArm) {
  DemoCell cell;
  auto wall = ValidatorScene::Build(ThinWall());
  ASSERT_TRUE(wall.ok()) << wall.status();
  const auto swing = SwingThroughWall(*cell.model);
  ExpectSameAsValidateTrajectory(*cell.robot, **wall, swing, {});
  ExpectSameAsValidateTrajectory(*cell.robot, **wall, swing, {.check_self_collision = false});
  ExpectSameAsValidateTrajectory(*cell.robot, **wall, {swing[0], swing[0], swing[0]}, {});
}

// A MotionBenchMaker problem, the Panda and a deterministic detour from its
// start to its goal: three waypoints on the straight line, each DOF pushed
// off it by `amplitude` * sin(...).
struct MbmCase {
  const char* scene;
  int problem;
  double amplitude;
};

struct MbmTrajectory {
  std::shared_ptr<const ValidatorScene> scene;
  std::vector<Eigen::VectorXd> waypoints;
};

MbmTrajectory LoadMbmTrajectory(const std::string& shared, const RobotModel& model,
                                const MbmCase& c) {
  const std::string dir = fmt::format("{}/benchmarks/mbm_panda/{}_panda/", shared, c.scene);
  auto scene = testing::ReadMbmScene(fmt::format("{}scene{:04d}.yaml", dir, c.problem));
  auto start = testing::ReadMbmStart(model, fmt::format("{}request{:04d}.yaml", dir, c.problem));
  auto goal = testing::ReadMbmGoal(model, fmt::format("{}request{:04d}.yaml", dir, c.problem));
  EXPECT_TRUE(scene.ok() && start.ok() && goal.ok());
  auto built = ValidatorScene::Build(*scene);
  EXPECT_TRUE(built.ok()) << built.status();
  MbmTrajectory out{*built, {*start}};
  for (int k = 1; k <= 3; ++k) {
    Eigen::VectorXd q = *start + (*goal - *start) * (k / 4.0);
    for (int d = 0; d < q.size(); ++d)
      q(d) += c.amplitude * std::sin(1.3 * k + 2.1 * d + c.problem);
    out.waypoints.push_back(q);
  }
  out.waypoints.push_back(*goal);
  return out;
}

// Answers of the fixed-step ValidateTrajectory (every 0.005 rad): a contact
// with the scene, self contacts, a free trajectory and one outside the
// limits. The advancement gives the same verdicts and contacts, earlier.
TEST(ValidateTrajectory, KeepsItsAnswersOnMotionBenchMakerProblems) {
  TRAJOPT_REQUIRE_SHARED(panda, "robots/panda");
  auto model = testing::LoadPanda(*testing::SharedDir());
  ASSERT_TRUE(model.ok()) << model.status();
  auto robot = ValidatorRobot::Build(*model);
  ASSERT_TRUE(robot.ok()) << robot.status();
  struct Golden {
    MbmCase c;
    bool collision_free, within_limits;
    int states_checked;
    double time;
    const char *link, *other;
    bool self;
    double depth_m;
  };
  const Golden goldens[] = {
      {{"bookshelf_small", 1, 0.0},
       false,
       true,
       516,
       3.5517241379310347,
       "panda_hand",
       "Can3",
       false,
       0.001641625685054166},
      {{"cage", 1, 0.0},
       false,
       true,
       49,
       0.30769230769230771,
       "panda_link7",
       "side_frontB",
       false,
       0.00024195915415791086},
      {{"bookshelf_small", 2, 1.5},
       false,
       true,
       692,
       1.7494089834515365,
       "panda_link2",
       "panda_link5",
       true,
       0.0013403163561382658},
      {{"table_pick", 4, 1.0},
       false,
       true,
       290,
       0.98299319727891155,
       "panda_link0",
       "panda_leftfinger",
       true,
       0.016373047291423096},
      {{"table_pick", 1, 0.0}, true, true, 533, 0, "", "", false, 0},
      {{"bookshelf_small", 1, 0.5}, true, true, 763, 0, "", "", false, 0},
      {{"table_pick", 6, 1.0}, true, false, 1121, 0, "", "", false, 0},
  };
  for (const Golden& g : goldens) {
    SCOPED_TRACE(fmt::format("{} {} amplitude {} ({} fixed-step states)", g.c.scene, g.c.problem,
                             g.c.amplitude, g.states_checked));
    const MbmTrajectory t = LoadMbmTrajectory(*testing::SharedDir(), **model, g.c);
    auto verdict = ValidateTrajectory(**robot, *t.scene, t.waypoints);
    ASSERT_TRUE(verdict.ok()) << verdict.status();
    EXPECT_EQ(verdict->collision_free, g.collision_free);
    EXPECT_EQ(verdict->within_limits, g.within_limits);
    ASSERT_EQ(verdict->first_contact.has_value(), !g.collision_free);
    if (verdict->first_contact) {
      // The fixed-step check found the first sampled state in contact, g.depth_m
      // deep; the contact begins before it, after the sample before (here less
      // than 0.01 of a segment), where the advancement stops, barely touching.
      EXPECT_LE(verdict->first_contact->time, g.time + 1e-12);
      EXPECT_GT(verdict->first_contact->time, g.time - 0.01);
      EXPECT_EQ(verdict->first_contact->link, g.link);
      EXPECT_EQ(verdict->first_contact->other, g.other);
      EXPECT_EQ(verdict->first_contact->self, g.self);
      EXPECT_GE(verdict->first_contact->depth_m, 0.0);
      EXPECT_LT(verdict->first_contact->depth_m, g.depth_m);
      EXPECT_EQ(verdict->first_contact->other_robot, "");
    }
    if (!g.within_limits) {
      ASSERT_TRUE(verdict->first_limit_violation.has_value());
      EXPECT_EQ(verdict->first_limit_violation->waypoint, 3);
      EXPECT_EQ(verdict->first_limit_violation->joint, "panda_joint6");
      EXPECT_EQ(verdict->first_limit_violation->time, 3.0);
    }
  }
}

TEST(ValidateInTime, AgreesWithValidateTrajectoryForOneRobotOnThePanda) {
  TRAJOPT_REQUIRE_SHARED(panda, "robots/panda");
  auto model = testing::LoadPanda(*testing::SharedDir());
  ASSERT_TRUE(model.ok()) << model.status();
  auto robot = ValidatorRobot::Build(*model);
  ASSERT_TRUE(robot.ok()) << robot.status();
  for (const MbmCase& c : {MbmCase{"cage", 1, 0.0}, MbmCase{"bookshelf_small", 2, 1.5},
                           MbmCase{"table_pick", 6, 1.0}}) {
    SCOPED_TRACE(fmt::format("{} {} amplitude {}", c.scene, c.problem, c.amplitude));
    const MbmTrajectory t = LoadMbmTrajectory(*testing::SharedDir(), **model, c);
    ExpectSameAsValidateTrajectory(**robot, *t.scene, t.waypoints, {});
    ExpectSameAsValidateTrajectory(**robot, *t.scene, t.waypoints, {.check_self_collision = false});
  }
}

TEST(ValidateInTime, ServesConcurrentValidations) {
  DemoCell cell;
  const Eigen::VectorXd up = cell.Lean(0), lean = cell.Lean(1.2);
  const JointTimeline first = Timeline({0, 1, 2}, {up, lean, up});
  const JointTimeline later = Timeline({1, 2, 3}, {up, lean, up});
  const std::vector<PlacedRobot> robots = {
      {"a", cell.robot.get(), At(0, 0), &first},
      {"b", cell.robot.get(), cell.facing_a, &later},
      {"c", cell.robot.get(), At(0.7, 0.9, -M_PI / 2), &first}};
  // a and c lean into each other at 1 s; b leans later, towards a upright.
  std::vector<StatusOr<ValidationResult>> alone;
  for (int moving = 0; moving < 3; ++moving) {
    alone.push_back(ValidateInTime(robots, moving, *cell.empty, 0, 3));
    ASSERT_TRUE(alone.back().ok()) << alone.back().status();
  }
  EXPECT_EQ(alone[0]->first_contact->other_robot, "c");
  EXPECT_TRUE(alone[1]->collision_free);
  EXPECT_EQ(alone[2]->first_contact->other_robot, "a");
  std::vector<StatusOr<ValidationResult>> verdicts(6, ValidationResult{});
  std::vector<std::thread> threads;
  for (int i = 0; i < 6; ++i) {
    threads.emplace_back([&, i] {
      for (int repeat = 0; repeat < 2 && verdicts[i].ok(); ++repeat) {
        verdicts[i] = ValidateInTime(robots, i % 3, *cell.empty, 0, 3);
      }
    });
  }
  for (std::thread& t : threads) t.join();
  for (int i = 0; i < 6; ++i) {
    ASSERT_TRUE(verdicts[i].ok()) << verdicts[i].status();
    const ValidationResult& expected = *alone[i % 3];
    EXPECT_EQ(verdicts[i]->collision_free, expected.collision_free);
    EXPECT_EQ(verdicts[i]->states_checked, expected.states_checked);
    if (!expected.collision_free) {
      EXPECT_EQ(verdicts[i]->first_contact->time, expected.first_contact->time);
      EXPECT_EQ(verdicts[i]->first_contact->other, expected.first_contact->other);
    }
  }
}

TEST(ValidateInTime, RejectsMalformedInputWithReasons) {
  DemoCell cell;
  const JointTimeline rests = JointTimeline::Resting(cell.Lean(0));
  const std::vector<PlacedRobot> good = {{"a", cell.robot.get(), At(0, 0), &rests},
                                         {"b", cell.robot.get(), cell.facing_a, &rests}};
  ASSERT_TRUE(ValidateInTime(good, 1, *cell.empty, 0, 1).ok());

  // The reason, and the field named in the message.
  auto expect_error = [&](const std::vector<PlacedRobot>& robots, int moving, double begin,
                          double end, const ValidationOptions& options, const char* reason,
                          const char* field) {
    auto verdict = ValidateInTime(robots, moving, *cell.empty, begin, end, options);
    ASSERT_FALSE(verdict.ok()) << reason;
    EXPECT_EQ(verdict.status().code(), absl::StatusCode::kInvalidArgument);
    EXPECT_EQ(ReasonOf(verdict.status()), reason) << verdict.status();
    EXPECT_NE(verdict.status().message().find(field), std::string::npos) << verdict.status();
  };
  expect_error(good, 2, 0, 1, {}, "INVALID_ROBOT_INDEX", "moving = 2");
  expect_error(good, -1, 0, 1, {}, "INVALID_ROBOT_INDEX", "moving = -1");
  expect_error({}, 0, 0, 1, {}, "INVALID_ROBOT_INDEX", "moving = 0");
  expect_error(good, 0, 1, 0.5, {}, "INVALID_TIME_INTERVAL", "end_s");
  expect_error(good, 0, std::nan(""), 1, {}, "NON_FINITE_VALUE", "begin_s");
  expect_error(good, 0, 0, kInf, {}, "NON_FINITE_VALUE", "end_s");
  expect_error(good, 0, 0, 1, {.contact_distance_m = 0}, "INVALID_OPTION", "contact_distance_m");
  expect_error(good, 0, 0, 1, {.contact_distance_m = std::nan("")}, "INVALID_OPTION",
               "contact_distance_m");

  auto with = [&](int r, auto change) {
    std::vector<PlacedRobot> robots = good;
    change(robots[r]);
    return robots;
  };
  expect_error(with(1, [](PlacedRobot& r) { r.name = "a"; }), 0, 0, 1, {}, "DUPLICATE_NAME",
               "robots[1].name");
  expect_error(with(1, [](PlacedRobot& r) { r.name = "b/2"; }), 0, 0, 1, {}, "INVALID_ROBOT_NAME",
               "robots[1].name");
  expect_error(with(0, [](PlacedRobot& r) { r.name = ""; }), 1, 0, 1, {}, "INVALID_ROBOT_NAME",
               "robots[0].name");
  expect_error(with(1, [](PlacedRobot& r) { r.robot = nullptr; }), 0, 0, 1, {}, "MISSING_ROBOT",
               "robots[1].robot");
  expect_error(with(0, [](PlacedRobot& r) { r.motion = nullptr; }), 1, 0, 1, {}, "MISSING_MOTION",
               "robots[0].motion");
  const JointTimeline short_motion = JointTimeline::Resting(Eigen::VectorXd::Zero(3));
  expect_error(with(1, [&](PlacedRobot& r) { r.motion = &short_motion; }), 0, 0, 1, {},
               "TRAJECTORY_SIZE_MISMATCH", "robots[1].motion");
  Eigen::VectorXd nan = cell.Lean(0);
  nan(2) = std::nan("");
  const JointTimeline nan_motion = JointTimeline::Resting(nan);
  expect_error(with(1, [&](PlacedRobot& r) { r.motion = &nan_motion; }), 0, 0, 1, {},
               "NON_FINITE_VALUE", "robots[1].motion");
  expect_error(with(1, [](PlacedRobot& r) { r.X_WB.translation().x() = kInf; }), 0, 0, 1, {},
               "NON_FINITE_VALUE", "robots[1].X_WB");
  expect_error(with(0, [](PlacedRobot& r) { r.X_WB.linear() *= 2; }), 0, 0, 1, {}, "INVALID_POSE",
               "robots[0].X_WB");
}

}  // namespace
}  // namespace trajopt::collision
