#include "engine/io/trajopt_json.h"

#include <filesystem>
#include <map>
#include <set>
#include <string>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "tests/io/test_robot.h"
#include "tests/support/shared_data.h"

namespace trajopt::io {
namespace {

using ::testing::HasSubstr;

class TrajOptJson : public ::testing::Test {
 protected:
  void SetUp() override {
    model_ = testing::TestRobot();
    ASSERT_NE(model_, nullptr);
  }

  // A request using every field the format holds, with non-default values.
  planning::PlanRequest FullRequest() const {
    planning::PlanRequest r;
    r.group = "rightarm";
    r.num_steps = 5;
    r.start = Eigen::VectorXd::LinSpaced(7, 0.1, 0.7);
    r.goal = planning::JointGoal{Eigen::VectorXd::LinSpaced(7, -0.7, -0.1)};
    r.joint_velocity_coeff = 2.5;
    r.max_step_time_s = 0.2;
    r.cartesian_velocity_limits.push_back({.link = "r_tool", .max_step_m = 0.05});
    r.collision.continuous = false;
    r.collision.safety_margin_m = 0.02;
    r.collision.coeff = 30;
    r.init = planning::InitKind::kGiven;
    r.initial_trajectory.resize(5, 7);
    for (int t = 0; t < 5; ++t) {
      r.initial_trajectory.row(t) =
          (r.start + t / 4.0 * (std::get<planning::JointGoal>(r.goal).positions - r.start))
              .transpose();
    }
    r.initial_trajectory(2, 3) += 0.3;  // not a straight line
    return r;
  }

  StatusOr<planning::PlanRequest> Parse(const std::string& json,
                                        const TrajOptJsonOptions& options = {}) {
    return ParseTrajOptJson(json, "p.json", *model_, options);
  }

  std::shared_ptr<const kinematics::RobotModel> model_;
};

TEST_F(TrajOptJson, RoundTripsEveryFieldTheFormatHolds) {
  const planning::PlanRequest original = FullRequest();
  auto json = ToTrajOptJson(original, *model_);
  ASSERT_TRUE(json.ok()) << json.status();
  auto back = Parse(*json);
  ASSERT_TRUE(back.ok()) << back.status() << "\n" << *json;

  EXPECT_EQ(back->group, original.group);
  EXPECT_EQ(back->num_steps, original.num_steps);
  EXPECT_EQ(back->start, original.start);
  ASSERT_TRUE(std::holds_alternative<planning::JointGoal>(back->goal));
  EXPECT_EQ(std::get<planning::JointGoal>(back->goal).positions,
            std::get<planning::JointGoal>(original.goal).positions);
  EXPECT_DOUBLE_EQ(back->joint_velocity_coeff, original.joint_velocity_coeff);
  EXPECT_NEAR(back->max_step_time_s, original.max_step_time_s, 1e-12);
  ASSERT_EQ(back->cartesian_velocity_limits.size(), 1u);
  EXPECT_EQ(back->cartesian_velocity_limits[0].link, "r_tool");
  EXPECT_DOUBLE_EQ(back->cartesian_velocity_limits[0].max_step_m, 0.05);
  EXPECT_TRUE(back->collision.enabled);
  EXPECT_FALSE(back->collision.continuous);
  EXPECT_DOUBLE_EQ(back->collision.safety_margin_m, 0.02);
  EXPECT_DOUBLE_EQ(back->collision.coeff, 30);
  EXPECT_EQ(back->init, planning::InitKind::kGiven);
  EXPECT_EQ(back->initial_trajectory, original.initial_trajectory);

  // Writing the imported problem again gives the same document.
  auto again = ToTrajOptJson(*back, *model_);
  ASSERT_TRUE(again.ok()) << again.status();
  EXPECT_EQ(*again, *json);
}

TEST_F(TrajOptJson, RoundTripsAPoseGoalWithTheStartPassedIn) {
  planning::PlanRequest original;
  original.group = "rightarm";
  original.start = Eigen::VectorXd::Constant(7, 0.25);
  planning::PoseGoal pose;
  pose.link = "r_tool";
  pose.X_WT.translation() = Eigen::Vector3d(0.4, -0.2, 0.9);
  pose.X_WT.linear() =
      Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
  pose.position_weights = Eigen::Vector3d(10, 10, 5);
  pose.rotation_weights = Eigen::Vector3d(0, 0, 1);
  original.goal = pose;
  original.collision.enabled = false;
  original.init = planning::InitKind::kStationary;

  auto json = ToTrajOptJson(original, *model_);
  ASSERT_TRUE(json.ok()) << json.status();
  EXPECT_THAT(*json, HasSubstr("\"wxyz\""));
  auto without_start = Parse(*json);
  ASSERT_FALSE(without_start.ok());
  EXPECT_THAT(std::string(without_start.status().message()),
              HasSubstr("p.json: init_info.type: the start configuration is not in the file"));

  auto back = Parse(*json, {.group = "", .start = original.start});
  ASSERT_TRUE(back.ok()) << back.status();
  EXPECT_EQ(back->start, original.start);
  EXPECT_FALSE(back->collision.enabled);
  EXPECT_EQ(back->joint_velocity_coeff, original.joint_velocity_coeff);
  EXPECT_EQ(back->init, planning::InitKind::kStationary);
  ASSERT_TRUE(std::holds_alternative<planning::PoseGoal>(back->goal));
  const auto& goal = std::get<planning::PoseGoal>(back->goal);
  EXPECT_EQ(goal.link, "r_tool");
  EXPECT_TRUE(goal.X_WT.isApprox(pose.X_WT, 1e-12));
  EXPECT_EQ(goal.position_weights, pose.position_weights);
  EXPECT_EQ(goal.rotation_weights, pose.rotation_weights);
}

TEST_F(TrajOptJson, ImportsAStraightLineToTheGoalAsTheStraightLineInit) {
  const std::string json = R"({
    "basic_info": {"n_steps": 4, "manip": "active"},
    "costs": [{"type": "joint_vel", "params": {"coeffs": [1, 1]}},
              {"type": "collision", "params": {"coeffs": [5, 5, 5, 5], "dist_pen": [0.1]}}],
    "constraints": [{"type": "joint_pos", "params": {"vals": [1, 2], "coeffs": [3]}}],
    "init_info": {"type": "straight_line", "endpoint": [1, 2]}})";
  auto request = Parse(json, {.group = "", .start = Eigen::Vector2d(0, 0)});
  ASSERT_TRUE(request.ok()) << request.status();
  EXPECT_EQ(request->init, planning::InitKind::kStraightLine);
  EXPECT_TRUE(request->collision.continuous) << "continuous defaults to true";
  EXPECT_DOUBLE_EQ(request->collision.coeff, 5);

  // A line towards another configuration is kept as a given trajectory.
  const std::string elsewhere = R"({
    "basic_info": {"n_steps": 3, "manip": "active"},
    "constraints": [{"type": "joint", "params": {"vals": [1, 2]}}],
    "init_info": {"type": "straight_line", "endpoint": [2, 0]}})";
  request = Parse(elsewhere, {.group = "", .start = Eigen::Vector2d(0, 0)});
  ASSERT_TRUE(request.ok()) << request.status();
  EXPECT_EQ(request->init, planning::InitKind::kGiven);
  EXPECT_EQ(request->initial_trajectory.row(1), Eigen::RowVector2d(1, 0));
  EXPECT_EQ(request->joint_velocity_coeff, 0) << "no joint_vel term, no velocity cost";
}

TEST_F(TrajOptJson, RejectsWhatThePlanRequestCannotHoldNamingTheField) {
  const std::string head = R"({"basic_info": {"n_steps": 3, "manip": "active"}, )";
  const std::string goal = R"("constraints": [{"type": "joint", "params": {"vals": [1, 2]}}])";
  const std::pair<std::string, std::string> cases[] = {
      {head + goal + R"(, "init_info": {"type": "given_traj", "data": [[0, 0], [1, 1]]}})",
       "p.json: init_info.data: 2 rows for n_steps 3"},
      {head +
           R"("costs": [{"type": "pose", "params": {"xyz": [0, 0, 0], "wxyz": [1, 0, 0, 0], "link": "box"}}]})",
       "p.json: costs[0].type: a pose cost (a soft goal) is not supported"},
      {head +
           R"("costs": [{"type": "collision", "params": {"coeffs": [1, 2, 3], "dist_pen": [0.1]}}], )" +
           goal + "}",
       "p.json: costs[0].params.coeffs: values must all be equal"},
      {head +
           R"("costs": [{"type": "collision", "params": {"coeffs": [1], "dist_pen": [0.1], "first_step": 1}}], )" +
           goal + "}",
       "p.json: costs[0].params.first_step: 1 given; only 0 (the first step) is supported"},
      {head + R"("costs": [{"type": "collision", "params": {"coeffs": [1], "distpen": [0.1]}}]})",
       "p.json: costs[0].params.distpen: unknown field"},
      {head + R"("costs": [{"type": "point_normal", "params": {}}]})",
       "p.json: costs[0].type: unsupported term type 'point_normal'"},
      {head + R"("constraints": [{"type": "joint", "params": {"vals": [1, 2, 3]}}]})",
       "p.json: constraints[0].params.vals: expected 2 numbers"},
      {head + R"("constraints": [{"type": "joint_vel_limits", "params": {"vals": [0.1, 0.2]}}, )" +
           R"({"type": "joint", "params": {"vals": [1, 2]}}]})",
       "p.json: constraints[0].params.vals: caps must be proportional to the URDF velocity limits"},
      {head + R"("costs": []})", "p.json: constraints: no goal"},
      {R"({"basic_info": {"n_steps": 3, "manip": "active", "start_fixed": false}})",
       "p.json: basic_info.start_fixed: false is not supported"},
      {R"({"basic_info": {"n_steps": 3, "manip": "arm"}})",
       "p.json: basic_info.manip: robot 'io_test_robot' has no group 'arm'"},
      {R"({"basic_info": {"n_steps": 3}})", "p.json: basic_info.manip: missing"},
      // Found by trajopt_json_fuzzer: 72342 steps took seconds to interpolate.
      {R"({"basic_info": {"n_steps": 72342, "manip": "active"}})",
       "p.json: basic_info.n_steps: 72342 steps; a trajectory has from 2 (start and goal) to 1000"},
      {R"({"basic_info": {"n_steps": 1, "manip": "active"}})",
       "p.json: basic_info.n_steps: 1 steps; a trajectory has from 2"},
      {R"({"basic_info": {"n_steps": 3, "manip": "active", "num_timesteps": 3, "interpolation": 1}})",
       "p.json: basic_info: unknown fields 'interpolation', 'num_timesteps'"},
      {R"({"basic_info": {"n_steps": 3, "manip": "active"}, "extra": 1})",
       "p.json: extra: unknown field"},
      {R"({"basic_info": {"n_steps": 3, "manip": "active",)",
       "p.json: [json.exception.parse_error"},
  };
  for (const auto& [json, message] : cases) {
    auto request = Parse(json, {.group = "", .start = Eigen::Vector2d(0, 0)});
    ASSERT_FALSE(request.ok()) << json;
    EXPECT_THAT(std::string(request.status().message()), HasSubstr(message)) << json;
  }
}

TEST_F(TrajOptJson, ExportRefusesFieldsWithoutACounterpart) {
  planning::PlanRequest multi = FullRequest();
  multi.init = planning::InitKind::kMultiInit;
  planning::PlanRequest acceleration = FullRequest();
  acceleration.joint_acceleration_coeff = 1;
  planning::PlanRequest held = FullRequest();
  held.fixed_positions = model_->default_configuration();
  held.fixed_positions[*model_->FindDof("torso")] = 0.1;
  planning::PlanRequest margins = FullRequest();
  margins.collision.link_safety_margins_m["r_link3"] = 0.05;
  const std::pair<planning::PlanRequest, std::string> cases[] = {
      {multi, "PlanRequest.init: multi-init"},
      {acceleration, "PlanRequest.joint_acceleration_coeff"},
      {held, "holding 'torso' off the model default"},
      {margins, "PlanRequest.collision.link_safety_margins_m"},
  };
  for (const auto& [request, message] : cases) {
    auto json = ToTrajOptJson(request, *model_);
    ASSERT_FALSE(json.ok()) << message;
    EXPECT_EQ(ReasonOf(json.status()), "TRAJOPT_JSON_UNSUPPORTED");
    EXPECT_THAT(std::string(json.status().message()), HasSubstr(message));
  }
}

// Every file of the original TrajOpt's data/ either imports or is rejected
// with a message naming what is not supported.
TEST_F(TrajOptJson, EveryOriginalProblemFileImportsOrIsRejectedByName) {
  TRAJOPT_REQUIRE_SHARED(dir, "trajopt_json");
  // OpenRAVE manipulator names are groups of the test robot of the same size.
  const std::map<std::string, std::string> rejected = {
      {"numerical_ik1.json", "numerical_ik1.json: basic_info.start_fixed: false is not supported"},
      {"point_normal1.json", "point_normal1.json: [json.exception.parse_error"},
      // Cut short at line 16.
      {"reqest1.json", "reqest1.json: [json.exception.parse_error"},
      {"request_example.json", "request_example.json: COMMENT_initialization: unknown field"},
  };
  const std::set<std::string> imported = {"arm_around_table.json",
                                          "arm_around_table_continuous.json", "box_cast_test.json"};
  int seen = 0;
  for (const auto& entry : std::filesystem::directory_iterator(dir)) {
    if (entry.path().extension() != ".json") continue;
    ++seen;
    const std::string name = entry.path().filename().string();
    auto request = LoadTrajOptJson(entry.path().string(), *model_);
    if (imported.count(name)) {
      ASSERT_TRUE(request.ok()) << request.status();
      EXPECT_TRUE(request->collision.enabled) << name;
      EXPECT_TRUE(request->collision.continuous) << name;
      EXPECT_EQ(request->init, planning::InitKind::kGiven) << name;
      EXPECT_EQ(request->start, request->initial_trajectory.row(0).transpose()) << name;
      // What the original planned is what is written back.
      auto json = ToTrajOptJson(*request, *model_);
      ASSERT_TRUE(json.ok()) << name << ": " << json.status();
      auto back = Parse(*json);
      ASSERT_TRUE(back.ok()) << name << ": " << back.status();
      EXPECT_EQ(back->initial_trajectory, request->initial_trajectory) << name;
    } else {
      ASSERT_TRUE(rejected.count(name)) << "new file " << name << ": " << request.status();
      ASSERT_FALSE(request.ok()) << name;
      EXPECT_THAT(std::string(request.status().message()), HasSubstr(rejected.at(name)));
    }
  }
  EXPECT_EQ(seen, 7);
}

TEST_F(TrajOptJson, ReadsArmAroundTableAsTheOriginalDefinesIt) {
  TRAJOPT_REQUIRE_SHARED(path, "trajopt_json/arm_around_table.json");
  auto request = LoadTrajOptJson(path, *model_);
  ASSERT_TRUE(request.ok()) << request.status();
  EXPECT_EQ(request->group, "rightarm");
  EXPECT_EQ(request->num_steps, 10);
  EXPECT_DOUBLE_EQ(request->joint_velocity_coeff, 1);
  EXPECT_DOUBLE_EQ(request->collision.coeff, 20);
  EXPECT_DOUBLE_EQ(request->collision.safety_margin_m, 0.025);
  Eigen::VectorXd goal(7);
  goal << 0.062, 1.287, 0.1, -1.554, -3.011, -0.268, 2.988;
  EXPECT_EQ(std::get<planning::JointGoal>(request->goal).positions, goal);
  EXPECT_EQ(request->initial_trajectory.row(9).transpose(), goal);
}

}  // namespace
}  // namespace trajopt::io

namespace trajopt::io {
namespace {

// The original problem on the robot it was written for: OpenRAVE's
// "rightarm" is the SRDF's right_arm, whose DOFs come in the same order
// (shoulder pan first, wrist roll last), so the file's vectors apply as is.
TEST(TrajOptJsonPr2, ImportsArmAroundTableForThePr2RightArm) {
  TRAJOPT_REQUIRE_SHARED(problem, "trajopt_json/arm_around_table.json");
  TRAJOPT_REQUIRE_SHARED(urdf, "robots/pr2/pr2_description/urdf/robot.xml");
  TRAJOPT_REQUIRE_SHARED(srdf, "robots/pr2/supplemental_tesseract_trajopt/pr2.srdf");
  auto source = kinematics::RobotSourceFromFiles(urdf, srdf);
  ASSERT_TRUE(source.ok()) << source.status();
  // The tesseract SRDF disables pairs with the world's table_link: a warning.
  auto model = kinematics::RobotModel::Load(*source, {.max_hull_vertices = 32});
  ASSERT_TRUE(model.ok()) << model.status();

  auto request = LoadTrajOptJson(problem, **model, {.group = "right_arm", .start = {}});
  ASSERT_TRUE(request.ok()) << request.status();
  const kinematics::Group* group = (*model)->FindGroup("right_arm");
  ASSERT_NE(group, nullptr);
  ASSERT_EQ(group->dofs.size(), 7u);
  EXPECT_EQ((*model)->dof_name(group->dofs.front()), "r_shoulder_pan_joint");
  EXPECT_EQ((*model)->dof_name(group->dofs.back()), "r_wrist_roll_joint");
  EXPECT_EQ(request->start.size(), 7);
  EXPECT_DOUBLE_EQ(request->start[0], -1.832);

  auto unnamed = LoadTrajOptJson(problem, **model);
  ASSERT_FALSE(unnamed.ok());
  EXPECT_THAT(
      std::string(unnamed.status().message()),
      HasSubstr("arm_around_table.json: basic_info.manip: robot 'pr2' has no group 'rightarm'"));
}

}  // namespace
}  // namespace trajopt::io
