// HumanoidPlanner over loopback: a real trajopt-server process with the
// Atlas of ../shared/robots/atlas_v3 registered with a floating base, the
// C++ client and the `trajopt walk` CLI, remote and in process. The walk is
// the first footstep of the Fig. 8 walk (bench/atlas_walks.h).

#include <cmath>
#include <fstream>
#include <functional>
#include <limits>
#include <string>
#include <vector>

#include <fmt/format.h>
#include <google/protobuf/util/json_util.h>
#include <google/protobuf/util/time_util.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "bench/atlas_walks.h"
#include "client/client.h"
#include "tests/server/server_process.h"
#include "tests/support/shared_data.h"

namespace trajopt::testing {
namespace {

namespace v1 = ::trajopt::v1;
using google::protobuf::util::TimeUtil;

constexpr const char* kAtlasUrdf = "robots/atlas_v3/Atlas/urdf/atlas_convex_hull.relobj.urdf";

double Seconds(const google::protobuf::Duration& d) {
  return TimeUtil::DurationToNanoseconds(d) * 1e-9;
}

class HumanoidServiceTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    TRAJOPT_REQUIRE_SHARED(urdf, kAtlasUrdf);
    urdf_ = urdf;
    srdf_ = SourceDir() + "/models/atlas/atlas.srdf";
    auto model = bench::LoadAtlas(urdf_, srdf_);
    ASSERT_TRUE(model.ok()) << model.status();
    // The first footstep: both feet planted while the weight shifts onto
    // the left foot, then the right foot's step.
    bench::AtlasWalk walk = bench::Fig8Walk(**model);
    walk.request.phases.resize(2);
    client::ToProto(walk.request, **model, &walk_);
    client::ToProto(walk.scene, walk_.mutable_inline_scene()->mutable_objects());
    velocity_limits_ = (*model)->velocity_limits();
    group_dofs_ = (*model)->FindGroup("whole_body")->dofs;

    server_ = new ServerProcess({"--workers=2"});
    ASSERT_TRUE(server_->ready()) << server_->logs();
    auto client = server_->Connect();
    auto request = client::RobotRequestFromFiles(urdf_, srdf_);
    ASSERT_TRUE(request.ok()) << request.status();
    request->set_base_joint_type(v1::BASE_JOINT_TYPE_FLOATING);
    auto robot = client->RegisterRobot(*request);
    ASSERT_TRUE(robot.ok()) << robot.status();
    walk_.set_robot_id(robot->robot_id());
  }
  static void TearDownTestSuite() {
    delete server_;
    server_ = nullptr;
  }
  void SetUp() override {
    if (server_ == nullptr || walk_.robot_id().empty()) {
      GTEST_SKIP() << "the Atlas or the server did not come up (see the suite's message)";
    }
    client_ = server_->Connect();
  }
  void TearDown() override {
    if (HasFailure() && server_ != nullptr) std::cerr << "server log:\n" << server_->logs();
  }

  static inline ServerProcess* server_ = nullptr;
  static inline std::string urdf_, srdf_;
  static inline v1::PlanWalkRequest walk_;
  static inline Eigen::VectorXd velocity_limits_;
  static inline std::vector<int> group_dofs_;
  std::unique_ptr<client::Client> client_;
};

TEST_F(HumanoidServiceTest, PlansAFootstepTimedFromRestToRestAtEveryPhase) {
  v1::PlanWalkRequest request = walk_;
  request.set_request_id("walk-1");
  const auto response = client_->PlanWalk(request);
  ASSERT_TRUE(response.ok()) << response.status();
  EXPECT_EQ(response->request_id(), "walk-1");
  ASSERT_EQ(response->phases_size(), 2);
  for (const v1::WalkPhaseResult& phase : response->phases()) {
    SCOPED_TRACE(phase.name() + ": " + phase.message());
    EXPECT_TRUE(phase.success());
    EXPECT_TRUE(phase.collision_free() && phase.within_limits());
    EXPECT_LE(phase.hold_error_m(), 1e-3);
    EXPECT_GE(phase.min_stability_depth_m(), 0);
    EXPECT_GT(phase.iteration_count(), 0);
    EXPECT_GT(Seconds(phase.duration()), 0);
  }
  EXPECT_TRUE(response->success());
  const int T = walk_.num_steps();
  ASSERT_EQ(response->waypoints().points_size(), 2 * (T - 1) + 1);
  EXPECT_EQ(response->phases(1).first_waypoint(), T - 1);

  // One timed trajectory: strictly increasing times, at rest where each
  // phase starts and where the walk ends, within the velocity limits (the
  // URDF's, 1 where it has none) and the default 1 rad/s^2.
  const v1::JointTrajectory& trajectory = response->trajectory();
  ASSERT_GE(trajectory.points_size(), 3);
  const int K = trajectory.joint_names_size();
  ASSERT_EQ(K, static_cast<int>(group_dofs_.size()));
  EXPECT_EQ(Seconds(trajectory.points(0).time_from_start()), 0);
  for (int i = 1; i < trajectory.points_size(); ++i) {
    EXPECT_GT(Seconds(trajectory.points(i).time_from_start()),
              Seconds(trajectory.points(i - 1).time_from_start()))
        << i;
  }
  for (const v1::TrajectoryPoint& point : trajectory.points()) {
    ASSERT_EQ(point.velocities_size(), K);
    for (int k = 0; k < K; ++k) {
      const double v = velocity_limits_(group_dofs_[k]);
      EXPECT_LE(std::abs(point.velocities(k)), (std::isfinite(v) ? v : 1.0) * (1 + 1e-3));
      EXPECT_LE(std::abs(point.accelerations(k)), 1.0 * (1 + 1e-3));
    }
  }
  double start_s = 0;
  for (const v1::WalkPhaseResult& phase : response->phases()) {
    EXPECT_NEAR(Seconds(phase.start_time()), start_s, 1e-6);
    start_s += Seconds(phase.duration());
    ASSERT_LT(phase.first_point(), trajectory.points_size());
    const v1::TrajectoryPoint& rest = trajectory.points(phase.first_point());
    EXPECT_NEAR(Seconds(rest.time_from_start()), Seconds(phase.start_time()), 1e-6);
    const v1::TrajectoryPoint& waypoint = response->waypoints().points(phase.first_waypoint());
    for (int k = 0; k < K; ++k) {
      EXPECT_EQ(rest.velocities(k), 0) << phase.name() << " " << k;
      EXPECT_NEAR(rest.positions(k), waypoint.positions(k), 1e-9);
    }
  }
  const v1::TrajectoryPoint& end = trajectory.points(trajectory.points_size() - 1);
  for (int k = 0; k < K; ++k) EXPECT_EQ(end.velocities(k), 0);
  EXPECT_NEAR(Seconds(end.time_from_start()), start_s, 1e-6);
  EXPECT_NEAR(Seconds(response->duration()), start_s, 1e-6);
}

TEST_F(HumanoidServiceTest, TheCliPlansOnTheServerAndInProcessAlike) {
  std::string json;
  ASSERT_TRUE(google::protobuf::util::MessageToJsonString(walk_, &json).ok());
  const std::string path = ::testing::TempDir() + "/walk.json";
  std::ofstream(path) << json;
  const std::string csv = ::testing::TempDir() + "/walk.csv";
  std::vector<nlohmann::json> answers;
  for (const std::string& server : {fmt::format("--server {} ", server_->address()),
                                   std::string()}) {
    SCOPED_TRACE(server);
    const auto [status, output] =
        RunCommand(fmt::format("{}/trajopt {}walk --robot {} --srdf {} --request {} --json",
                               BinDir(), server, urdf_, srdf_, path));
    EXPECT_EQ(status, 0) << output;
    ASSERT_NE(output.find('{'), std::string::npos) << output;
    answers.push_back(nlohmann::json::parse(output.substr(output.find('{')), nullptr, false));
    ASSERT_FALSE(answers.back().is_discarded()) << output;
  }
  // The same plan: the same conversion and engine on the same inputs.
  const auto& remote = answers[0]["waypoints"]["points"];
  const auto& local = answers[1]["waypoints"]["points"];
  ASSERT_EQ(remote.size(), local.size());
  for (size_t t = 0; t < remote.size(); ++t) {
    for (size_t k = 0; k < remote[t]["positions"].size(); ++k) {
      EXPECT_NEAR(remote[t]["positions"][k].get<double>(), local[t]["positions"][k].get<double>(),
                  1e-9)
          << t << " " << k;
    }
  }
  EXPECT_EQ(answers[0]["trajectory"]["points"].size(), answers[1]["trajectory"]["points"].size());
  EXPECT_EQ(answers[0]["duration"], answers[1]["duration"]);

  const auto [status, output] =
      RunCommand(fmt::format("{}/trajopt walk --robot {} --srdf {} --request {} --csv {}",
                             BinDir(), urdf_, srdf_, path, csv));
  EXPECT_EQ(status, 0) << output;
  EXPECT_NE(output.find("step r_foot"), std::string::npos) << output;
  std::ifstream in(csv);
  std::string header;
  std::getline(in, header);
  EXPECT_EQ(header.rfind("time_s,", 0), 0u) << header;
  int rows = 0;
  for (std::string line; std::getline(in, line);) ++rows;
  EXPECT_EQ(rows, static_cast<int>(answers[1]["trajectory"]["points"].size()));
}

TEST_F(HumanoidServiceTest, BadWalksAreRefusedNamingTheWireField) {
  struct Case {
    std::string name, reason, field;
    std::function<void(v1::PlanWalkRequest&)> edit;
  };
  const std::vector<Case> cases = {
      {"no phases", "NO_PHASES", "phases", [](auto& r) { r.clear_phases(); }},
      {"no support", "NO_SUPPORT_LINKS", "phases[1].support_links",
       [](auto& r) { r.mutable_phases(1)->clear_support_links(); }},
      {"unknown support link", "UNKNOWN_LINK", "phases[0].support_links",
       [](auto& r) { r.mutable_phases(0)->add_support_links("shoe"); }},
      {"final support not planted", "FINAL_SUPPORT_NOT_PLANTED", "phases[1].final_support_links",
       [](auto& r) { r.mutable_phases(1)->add_final_support_links("r_foot"); }},
      {"unknown target link", "UNKNOWN_LINK", "phases[1].targets[1].link",
       [](auto& r) {
         v1::WalkTarget* target = r.mutable_phases(1)->add_targets();
         *target = r.phases(1).targets(0);
         target->set_link("shoe");
       }},
      {"target step", "INVALID_STEP", "phases[1].targets[0].step",
       [](auto& r) { r.mutable_phases(1)->mutable_targets(0)->set_step(99); }},
      {"target weight", "INVALID_WEIGHT", "phases[1].targets[0].rotation_weights",
       [](auto& r) {
         r.mutable_phases(1)->mutable_targets(0)->mutable_rotation_weights()->set_y(-1);
       }},
      {"target pose", "NON_FINITE_VALUE", "phases[1].targets[0].pose.position_m.x",
       [](auto& r) {
         r.mutable_phases(1)->mutable_targets(0)->mutable_pose()->mutable_position_m()->set_x(
             std::numeric_limits<double>::quiet_NaN());
       }},
      {"too many support links", "ABOVE_SERVER_LIMIT", "phases[0].support_links",
       [](auto& r) {
         for (int i = 0; i < 33; ++i) r.mutable_phases(0)->add_support_links("l_foot");
       }},
      {"too many phases", "TOO_MANY_PHASES", "phases",
       [](auto& r) {
         while (r.phases_size() <= planning::kMaxHumanoidPhases) *r.add_phases() = r.phases(0);
       }},
      {"margin", "INVALID_MARGIN", "stability_margin_m",
       [](auto& r) { r.mutable_stability_margin_m()->set_value(0.7); }},
      {"posture joint", "UNKNOWN_JOINT", "nominal_posture.joint_names[0]",
       [](auto& r) {
         r.mutable_nominal_posture()->clear_positions();
         r.mutable_nominal_posture()->clear_joint_names();
         r.mutable_nominal_posture()->add_joint_names("tail");
         r.mutable_nominal_posture()->add_positions(0);
       }},
      {"posture size", "JOINT_COUNT_MISMATCH", "nominal_posture.positions",
       [](auto& r) {
         r.mutable_nominal_posture()->clear_joint_names();
         r.mutable_nominal_posture()->clear_positions();
         r.mutable_nominal_posture()->add_positions(0);
       }},
      {"posture coeff", "INVALID_WEIGHT", "posture_coeff", [](auto& r) { r.set_posture_coeff(-1); }},
      {"group", "UNKNOWN_GROUP", "group", [](auto& r) { r.set_group("tail"); }},
      {"steps", "NUM_STEPS_OUT_OF_RANGE", "num_steps", [](auto& r) { r.set_num_steps(1); }},
      {"scaling", "INVALID_SCALING_FACTOR", "timing.max_velocity_scaling_factor",
       [](auto& r) { r.mutable_timing()->set_max_velocity_scaling_factor(2); }},
      {"sco limit", "ABOVE_SERVER_LIMIT", "sco.max_iterations",
       [](auto& r) { r.mutable_sco()->mutable_max_iterations()->set_value(1'000'000); }},
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(c.name);
    v1::PlanWalkRequest request = walk_;
    c.edit(request);
    const auto response = client_->PlanWalk(request);
    ASSERT_FALSE(response.ok());
    EXPECT_EQ(response.status().code(), absl::StatusCode::kInvalidArgument) << response.status();
    EXPECT_EQ(ReasonOf(response.status()), c.reason) << response.status();
    EXPECT_EQ(FieldOf(response.status()), c.field) << response.status();
  }
  v1::PlanWalkRequest unknown = walk_;
  unknown.set_robot_id("sha256:none");
  const auto response = client_->PlanWalk(unknown);
  ASSERT_FALSE(response.ok());
  EXPECT_EQ(response.status().code(), absl::StatusCode::kNotFound);
  EXPECT_EQ(ReasonOf(response.status()), "UNKNOWN_ROBOT");
}

TEST_F(HumanoidServiceTest, AWalkPastItsDeadlineEndsInTime) {
  client::ClientOptions options;
  options.addresses = {server_->address()};
  options.timeout = std::chrono::milliseconds(300);
  auto client = client::Client::Connect(options);
  ASSERT_TRUE(client.ok());
  // 60 waypoints per phase instead of the walk's 8: seconds of planning even
  // where the walk itself fits in the deadline.
  v1::PlanWalkRequest request = walk_;
  request.set_num_steps(60);
  const auto start = std::chrono::steady_clock::now();
  const auto response = (*client)->PlanWalk(request);
  const auto elapsed = std::chrono::steady_clock::now() - start;
  // Stopped by the progress callback before the deadline: an honest
  // partial answer (TIME_LIMIT), or DEADLINE_EXCEEDED when even that
  // could not be sent in time.
  if (response.ok()) {
    ASSERT_GT(response->phases_size(), 0);
    EXPECT_FALSE(response->success());
    EXPECT_EQ(response->phases(response->phases_size() - 1).termination(),
              v1::TERMINATION_TIME_LIMIT);
  } else {
    EXPECT_EQ(response.status().code(), absl::StatusCode::kDeadlineExceeded) << response.status();
  }
  EXPECT_LT(elapsed, std::chrono::seconds(3));
}

}  // namespace
}  // namespace trajopt::testing
