// NeedlePlanner over loopback: a real trajopt-server process, the C++
// client and the `trajopt needle` CLI.

#include <cmath>
#include <limits>
#include <string>

#include <fmt/format.h>
#include <gtest/gtest.h>

#include "client/client.h"
#include "tests/server/server_process.h"

namespace trajopt::testing {
namespace {

namespace v1 = ::trajopt::v1;

void Set(double x, double y, double z, v1::Vector3* v) {
  v->set_x(x);
  v->set_y(y);
  v->set_z(z);
}

Eigen::Vector3d PositionOf(const v1::Pose& pose) {
  return {pose.position_m().x(), pose.position_m().y(), pose.position_m().z()};
}

// A target of the built-in pelvis that tests/needle plans to as well.
constexpr double kTarget[3] = {0.008, -0.004, 0.10};

v1::PlanNeedlesRequest PelvisNeedle() {
  v1::PlanNeedlesRequest request;
  request.set_kind(v1::NEEDLE_PROBLEM_KIND_SINGLE_NEEDLE);
  request.set_builtin_scene(v1::BUILTIN_NEEDLE_SCENE_PELVIS);
  Set(kTarget[0], kTarget[1], kTarget[2], request.add_targets()->mutable_center_m());
  return request;
}

class NeedleServiceTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() { server_ = new ServerProcess({"--workers=2"}); }
  static void TearDownTestSuite() {
    delete server_;
    server_ = nullptr;
  }
  void SetUp() override {
    ASSERT_TRUE(server_->ready()) << server_->logs();
    client_ = server_->Connect();
  }
  void TearDown() override {
    if (HasFailure()) std::cerr << "server log:\n" << server_->logs();
  }

  static ServerProcess* server_;
  std::unique_ptr<client::Client> client_;
};

ServerProcess* NeedleServiceTest::server_ = nullptr;

TEST_F(NeedleServiceTest, PlansASingleNeedleInTheBuiltInPelvis) {
  v1::PlanNeedlesRequest request = PelvisNeedle();
  request.set_request_id("needle-1");
  const auto response = client_->PlanNeedles(request);
  ASSERT_TRUE(response.ok()) << response.status();
  SCOPED_TRACE(response->message());
  EXPECT_EQ(response->request_id(), "needle-1");
  EXPECT_TRUE(response->success());
  EXPECT_GE(response->attempt_count(), 1);
  EXPECT_GT(response->iteration_count(), 0);
  EXPECT_NE(response->termination(), v1::TERMINATION_UNSPECIFIED);
  EXPECT_GT(response->timings().plan_time().seconds() + response->timings().plan_time().nanos(),
            0);
  ASSERT_EQ(response->curves_size(), 1);
  const v1::NeedleCurve& c = response->curves(0);
  EXPECT_TRUE(c.success());
  EXPECT_TRUE(c.collision_free());
  EXPECT_TRUE(c.start_reached() && c.goal_reached() && c.within_limits());
  // The paper's needle: T = 10 steps at kappa = 0.125 /cm.
  ASSERT_EQ(c.poses_size(), 11);
  ASSERT_EQ(c.twist_rad_size(), 10);
  ASSERT_EQ(c.curvature_per_m_size(), 10);
  for (const double kappa : c.curvature_per_m()) EXPECT_NEAR(kappa, 12.5, 1e-5);
  EXPECT_NEAR(c.path_length_m(), 10 * c.step_m(), 1e-12);
  double twist_cost = 0;
  for (const double phi : c.twist_rad()) twist_cost += phi * phi;
  EXPECT_NEAR(c.twist_cost(), twist_cost, 1e-9);
  // In the entry box (0.1 cm thick at z = 0), ending in the 2.5 mm target sphere.
  EXPECT_LE(std::abs(PositionOf(c.poses(0)).z()), 0.0005 + 1e-6);
  const Eigen::Vector3d target(kTarget[0], kTarget[1], kTarget[2]);
  EXPECT_LE((PositionOf(c.poses(10)) - target).norm(), 0.0025 + 1e-6);
  EXPECT_GT(c.clearance_m(), 0.0);
  EXPECT_FALSE(c.nearest().empty());
}

TEST_F(NeedleServiceTest, PlansASmallChannelLayoutJointlyInTheImplant) {
  v1::PlanNeedlesRequest request;
  request.set_kind(v1::NEEDLE_PROBLEM_KIND_CHANNEL_LAYOUT);
  request.set_builtin_scene(v1::BUILTIN_NEEDLE_SCENE_IMPLANT);
  for (int k = 0; k < 3; ++k) {
    const double a = 2 * M_PI * k / 3;
    v1::NeedleTarget* target = request.add_targets();
    Set(0.014 * std::cos(a), 0.014 * std::sin(a), 0.075, target->mutable_center_m());
    // Arriving moving inwards along the circumference and upwards.
    const Eigen::Vector3d arrival =
        (Eigen::Vector3d::UnitZ() - Eigen::Vector3d(-std::sin(a), std::cos(a), 0)).normalized();
    Set(arrival.x(), arrival.y(), arrival.z(), target->mutable_arrival_direction());
  }
  const auto response = client_->PlanNeedles(request);
  ASSERT_TRUE(response.ok()) << response.status();
  SCOPED_TRACE(response->message());
  EXPECT_TRUE(response->success());
  ASSERT_EQ(response->curves_size(), 3);
  for (const v1::NeedleCurve& c : response->curves()) {
    EXPECT_TRUE(c.collision_free());
    EXPECT_TRUE(c.goal_reached());
    EXPECT_LE(c.total_curvature_rad(), 1.57 + 1e-6);
    for (const double kappa : c.curvature_per_m()) {
      EXPECT_GE(kappa, -1e-9);
      EXPECT_LE(kappa, 100 * (1 + 1e-6));
    }
    // Planned backwards: each ends on the implant's base.
    EXPECT_LE(std::abs(PositionOf(c.poses(c.poses_size() - 1)).z()), 0.0005 + 1e-6);
  }
}

TEST_F(NeedleServiceTest, PlansAroundTheObstaclesOfAStoredScene) {
  v1::Scene scene;
  scene.set_scene_id("needle-wall");
  v1::SceneObject* box = scene.add_objects();
  box->set_id("wall");
  Set(0.02, 0, 0.05, box->mutable_pose()->mutable_position_m());
  Set(0.01, 0.01, 0.01, box->mutable_box()->mutable_size_m());
  ASSERT_TRUE(client_->CreateScene(scene).ok());
  v1::PlanNeedlesRequest request;
  request.set_kind(v1::NEEDLE_PROBLEM_KIND_SINGLE_NEEDLE);
  request.mutable_scene()->set_scene_id("needle-wall");
  Set(0, 0, 0, request.mutable_entry()->mutable_center_m());
  Set(0.002, 0.002, 0.001, request.mutable_entry()->mutable_size_m());
  Set(0, 0, 0.09, request.add_targets()->mutable_center_m());
  const auto response = client_->PlanNeedles(request);
  ASSERT_TRUE(response.ok()) << response.status();
  SCOPED_TRACE(response->message());
  ASSERT_EQ(response->curves_size(), 1);
  const v1::NeedleCurve& c = response->curves(0);
  EXPECT_TRUE(c.success());
  EXPECT_TRUE(c.collision_free());
  // The box (its face 1.5 cm from the straight line) is what the clearance is to.
  EXPECT_EQ(c.nearest(), "wall");
  EXPECT_GT(c.clearance_m(), 0.0);
  EXPECT_LT(c.clearance_m(), 0.03);
}

TEST_F(NeedleServiceTest, BadInputsAreInvalidArgumentsWithReasonAndField) {
  struct Case {
    std::string name;
    v1::PlanNeedlesRequest request;
    std::string reason, field;
    absl::StatusCode code = absl::StatusCode::kInvalidArgument;
  };
  std::vector<Case> cases;
  auto add = [&](std::string name, std::string reason, std::string field, auto edit) {
    Case c{std::move(name), PelvisNeedle(), std::move(reason), std::move(field)};
    edit(c.request);
    cases.push_back(std::move(c));
  };
  add("no kind", "UNKNOWN_PROBLEM_KIND", "kind",
      [](v1::PlanNeedlesRequest& r) { r.set_kind(v1::NEEDLE_PROBLEM_KIND_UNSPECIFIED); });
  add("bad method", "UNKNOWN_NEEDLE_METHOD", "method",
      [](v1::PlanNeedlesRequest& r) { r.set_method(static_cast<v1::NeedleMethod>(9)); });
  add("bad scene", "UNKNOWN_BUILTIN_SCENE", "builtin_scene", [](v1::PlanNeedlesRequest& r) {
    r.set_builtin_scene(static_cast<v1::BuiltinNeedleScene>(7));
  });
  add("two targets", "TARGET_COUNT_MISMATCH", "targets", [](v1::PlanNeedlesRequest& r) {
    *r.add_targets() = r.targets(0);
  });
  add("no entry", "MISSING_ENTRY", "entry",
      [](v1::PlanNeedlesRequest& r) { r.clear_builtin_scene(); });
  add("no targets", "NO_CURVES", "targets", [](v1::PlanNeedlesRequest& r) {
    r.set_kind(v1::NEEDLE_PROBLEM_KIND_SEQUENTIAL_NEEDLES);
    r.clear_targets();
  });
  add("negative radius", "INVALID_ZONE", "targets[0]",
      [](v1::PlanNeedlesRequest& r) { r.mutable_targets(0)->set_radius_m(-1); });
  add("non-finite entry", "INVALID_ZONE", "entry", [](v1::PlanNeedlesRequest& r) {
    Set(std::nan(""), 0, 0, r.mutable_entry()->mutable_center_m());
    Set(0.01, 0.01, 0.001, r.mutable_entry()->mutable_size_m());
  });
  add("no steps", "INVALID_NEEDLE_OPTION", "options.num_steps",
      [](v1::PlanNeedlesRequest& r) { r.mutable_options()->mutable_num_steps()->set_value(0); });
  add("needle direction", "DIRECTION_NOT_FOR_NEEDLES", "targets[0].arrival_direction",
      [](v1::PlanNeedlesRequest& r) {
        Set(0, 0, 1, r.mutable_targets(0)->mutable_arrival_direction());
      });
  add("zero direction", "INVALID_DIRECTION", "targets[0].arrival_direction",
      [](v1::PlanNeedlesRequest& r) {
        r.set_kind(v1::NEEDLE_PROBLEM_KIND_CHANNEL_LAYOUT);
        r.set_builtin_scene(v1::BUILTIN_NEEDLE_SCENE_IMPLANT);
        r.mutable_targets(0)->mutable_arrival_direction();
      });
  add("many targets", "ABOVE_SERVER_LIMIT", "targets", [](v1::PlanNeedlesRequest& r) {
    r.set_kind(v1::NEEDLE_PROBLEM_KIND_SEQUENTIAL_NEEDLES);
    while (r.targets_size() <= 32) *r.add_targets() = r.targets(0);
  });
  add("many attempts", "ABOVE_SERVER_LIMIT", "options.max_attempts",
      [](v1::PlanNeedlesRequest& r) { r.mutable_options()->mutable_max_attempts()->set_value(21); });
  add("unknown scene", "UNKNOWN_SCENE", "scene.scene_id",
      [](v1::PlanNeedlesRequest& r) { r.mutable_scene()->set_scene_id("no-such-scene"); });
  cases.back().code = absl::StatusCode::kNotFound;
  for (const Case& c : cases) {
    SCOPED_TRACE(c.name);
    const auto response = client_->PlanNeedles(c.request);
    ASSERT_FALSE(response.ok());
    EXPECT_EQ(response.status().code(), c.code) << response.status();
    EXPECT_EQ(ReasonOf(response.status()), c.reason) << response.status();
    EXPECT_EQ(FieldOf(response.status()), c.field) << response.status();
  }
}

TEST_F(NeedleServiceTest, TheCliPlansOnTheServerAndInProcessAlike) {
  const std::string args = fmt::format("needle --scene pelvis --target {},{},{} --json",
                                       kTarget[0], kTarget[1], kTarget[2]);
  for (const std::string& server : {fmt::format("--server {} ", server_->address()),
                                   std::string()}) {
    SCOPED_TRACE(server);
    const auto [status, output] = RunCommand(fmt::format("{}/trajopt {}{}", BinDir(), server, args));
    EXPECT_EQ(status, 0) << output;
    EXPECT_NE(output.find("\"collisionFree\": true"), std::string::npos) << output;
    EXPECT_NE(output.find("\"success\": true"), std::string::npos) << output;
  }
  const auto [status, output] = RunCommand(
      fmt::format("{}/trajopt --server {} needle --target 0,0,nope", BinDir(), server_->address()));
  EXPECT_EQ(status, 1) << output;
  EXPECT_NE(output.find("--target"), std::string::npos) << output;
}

}  // namespace
}  // namespace trajopt::testing
