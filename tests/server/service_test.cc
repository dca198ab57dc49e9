// The service end to end: real trajopt-server processes over loopback,
// driven by the C++ client library.

#include <signal.h>

#include <atomic>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <future>
#include <limits>
#include <thread>

#include <fmt/format.h>
#include <gmock/gmock.h>
#include <grpcpp/grpcpp.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "client/client.h"
#include "engine/planning/planner.h"
#include "google/rpc/error_details.pb.h"
#include "google/rpc/status.pb.h"
#include "tests/server/server_process.h"
#include "tests/support/mesh_files.h"
#include "tests/support/shared_data.h"

namespace trajopt::testing {
namespace {

using ::testing::HasSubstr;
using ::trajopt::client::Client;
namespace v1 = ::trajopt::v1;

// The (code, reason) a failed call carries.
std::pair<absl::StatusCode, std::string> CodeAndReason(const Status& status) {
  return {status.code(), ReasonOf(status)};
}

// Waits (bounded) until `condition` holds.
bool Eventually(const std::function<bool()>& condition,
                std::chrono::milliseconds timeout = std::chrono::seconds(30)) {
  const auto give_up = std::chrono::steady_clock::now() + timeout;
  while (std::chrono::steady_clock::now() < give_up) {
    if (condition()) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  return condition();
}

class ServiceTest : public ::testing::Test {
 protected:
  void TearDown() override {
    if (HasFailure() && server_ != nullptr) std::cerr << "server log:\n" << server_->logs();
  }
  void Start(std::vector<std::string> flags = {}) {
    server_ = std::make_unique<ServerProcess>(std::move(flags));
    ASSERT_TRUE(server_->ready()) << server_->logs();
    client_ = server_->Connect();
  }
  // Starts Slow(request) streaming and returns once its first iteration has
  // arrived, so it holds a worker until `stop` is set (the client then
  // stops it with CancelPlan, and gets its best result so far).
  std::future<StatusOr<v1::PlanResult>> StartSlowPlan(const v1::PlanRequest& request,
                                                      const std::atomic<bool>* stop) {
    auto started = std::make_shared<std::promise<void>>();
    auto running = std::async(std::launch::async, [this, request, stop, started] {
      bool first = true;
      return client_->PlanStream(Slow(request), [&](const v1::IterationProgress&) {
        if (first) started->set_value();
        first = false;
        return !stop->load();
      });
    });
    EXPECT_EQ(started->get_future().wait_for(std::chrono::seconds(60)),
              std::future_status::ready);
    return running;
  }
  // What the server's scene budget holds, from its /metrics.
  double SceneBytes() const {
    return MetricValue(HttpGet(server_->metrics_port(), "/metrics"), "trajopt_scene_bytes");
  }
  std::unique_ptr<ServerProcess> server_;
  std::unique_ptr<Client> client_;
};

TEST_F(ServiceTest, LoadsTheDemoRobotAtStartAndRegistrationIsIdempotent) {
  Start({"--workers=1"});
  const DemoFiles demo = Demo();
  auto request = client::RobotRequestFromFiles(demo.urdf, demo.srdf);
  ASSERT_TRUE(request.ok()) << request.status();
  auto first = client_->RegisterRobot(*request);
  auto second = client_->RegisterRobot(*request);
  ASSERT_TRUE(first.ok()) << first.status();
  ASSERT_TRUE(second.ok()) << second.status();
  EXPECT_EQ(first->robot_id(), second->robot_id());
  EXPECT_EQ(first->robot_id().rfind("sha256:", 0), 0u);
  // The default --model-dir loaded the same files: same content id.
  auto loaded = client_->GetRobot(first->robot_id());
  ASSERT_TRUE(loaded.ok()) << loaded.status();
  EXPECT_EQ(loaded->name(), "demo_arm");
  EXPECT_GT(loaded->dof_count(), 0);
}

// A --model-dir robot whose meshes live in another ROS package, found below
// --package-path by its package.xml name as ROS_PACKAGE_PATH finds it; without
// the flag the start fails naming the mesh, instead of loading a robot without it.
TEST_F(ServiceTest, ModelDirRobotsFindTheirPackagesBelowPackagePath) {
  const std::filesystem::path root = std::filesystem::path(::testing::TempDir()) /
                                     fmt::format("package_path_{}", getpid());
  std::filesystem::create_directories(root / "models");
  std::filesystem::create_directories(root / "opt" / "share" / "box_meshes" / "meshes");
  std::ofstream(root / "opt" / "share" / "box_meshes" / "package.xml")
      << "<package format=\"2\"><name>box_meshes</name></package>\n";
  std::ofstream(root / "opt" / "share" / "box_meshes" / "meshes" / "box.stl") << CubeStl();
  std::ofstream(root / "models" / "boxbot.urdf") << R"(<robot name="boxbot">
  <link name="base"/>
  <link name="arm"><collision><geometry>
    <mesh filename="package://box_meshes/meshes/box.stl" scale="0.1 0.1 0.1"/>
  </geometry></collision></link>
  <joint name="j" type="revolute"><parent link="base"/><child link="arm"/>
    <axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
</robot>
)";
  const std::string model_dir = "--model-dir=" + (root / "models").string();
  Start({model_dir, "--package-path=" + (root / "opt").string()});
  auto robots = client_->ListRobots();
  ASSERT_TRUE(robots.ok()) << robots.status();
  ASSERT_EQ(robots->size(), 1u);
  EXPECT_EQ(robots->front().name(), "boxbot");

  ServerProcess without_path({model_dir});
  EXPECT_FALSE(without_path.ready());
  EXPECT_THAT(without_path.logs(), HasSubstr("MESH_NOT_FOUND"));
  EXPECT_THAT(without_path.logs(), HasSubstr("package://box_meshes/meshes/box.stl"));
}

TEST_F(ServiceTest, PlansTheDemoProblemCollisionFree) {
  Start({"--workers=1"});
  Problem problem = RegisterDemo(*client_);
  auto response = client_->Plan(problem.request);
  ASSERT_TRUE(response.ok()) << response.status();
  const v1::PlanResult& result = response->result();
  EXPECT_TRUE(result.collision_free()) << result.message();
  EXPECT_EQ(result.trajectory().points_size(), problem.request.num_steps());
  EXPECT_EQ(result.trajectory().joint_names_size(), problem.request.start().joint_names_size());
  EXPECT_GT(result.iteration_count(), 0);
  EXPECT_NE(result.termination(), v1::TERMINATION_UNSPECIFIED);
  EXPECT_FALSE(response->request_id().empty());
}

// A stored scene's collision worlds are built when it is stored: plans in it
// match plans given the same objects inline, and after an update they see
// the new objects, and after another the old ones again.
TEST_F(ServiceTest, PlansSeeTheSceneVersionTheyName) {
  Start({"--workers=2"});
  Problem problem = RegisterDemo(*client_);
  auto positions = [](const v1::PlanResult& result) {
    std::vector<double> all;
    for (const auto& point : result.trajectory().points()) {
      all.insert(all.end(), point.positions().begin(), point.positions().end());
    }
    return all;
  };
  auto stored = client_->Plan(problem.request);
  ASSERT_TRUE(stored.ok()) << stored.status();
  ASSERT_TRUE(stored->result().collision_free());
  // Each result names the scene version it was planned against.
  EXPECT_EQ(stored->result().scene().source(), v1::SCENE_SOURCE_STORED);
  EXPECT_EQ(stored->result().scene().scene_id(), problem.scene.scene_id());
  EXPECT_EQ(stored->result().scene().version(), problem.scene.version());

  v1::PlanRequest inline_request = problem.request;
  *inline_request.mutable_inline_scene()->mutable_frame() = problem.scene.frame();
  *inline_request.mutable_inline_scene()->mutable_objects() = problem.scene.objects();
  auto given_inline = client_->Plan(inline_request);
  ASSERT_TRUE(given_inline.ok()) << given_inline.status();
  EXPECT_EQ(positions(given_inline->result()), positions(stored->result()));
  EXPECT_EQ(given_inline->result().scene().source(), v1::SCENE_SOURCE_INLINE);
  EXPECT_EQ(given_inline->result().scene().scene_id(), "");

  // Version 2 encloses the whole arm in a solid box: no plan is collision-free.
  v1::UpdateSceneRequest update;
  update.set_scene_id(problem.scene.scene_id());
  update.set_expected_version(problem.scene.version());
  *update.mutable_frame() = problem.scene.frame();
  *update.mutable_objects() = problem.scene.objects();
  v1::SceneObject* box = update.add_objects();
  box->set_id("enclosure");
  box->mutable_box()->mutable_size_m()->set_x(4);
  box->mutable_box()->mutable_size_m()->set_y(4);
  box->mutable_box()->mutable_size_m()->set_z(4);
  box->mutable_pose()->mutable_orientation()->set_w(1);
  ASSERT_TRUE(client_->UpdateScene(update).ok());
  auto enclosed = client_->Plan(problem.request);  // version 0: the current one
  ASSERT_TRUE(enclosed.ok()) << enclosed.status();
  EXPECT_FALSE(enclosed->result().collision_free());
  EXPECT_EQ(enclosed->result().scene().version(), problem.scene.version() + 1);

  // Version 3 has the original objects again, and the original plan.
  update.set_expected_version(problem.scene.version() + 1);
  *update.mutable_objects() = problem.scene.objects();
  ASSERT_TRUE(client_->UpdateScene(update).ok());
  v1::PlanRequest current = problem.request;
  current.mutable_scene()->set_version(problem.scene.version() + 2);
  auto again = client_->Plan(current);
  ASSERT_TRUE(again.ok()) << again.status();
  EXPECT_TRUE(again->result().collision_free());
  EXPECT_EQ(positions(again->result()), positions(stored->result()));
}

TEST_F(ServiceTest, PlansAPandaMotionBenchMakerProblemCollisionFree) {
  TRAJOPT_REQUIRE_SHARED(panda, "robots/panda");
  TRAJOPT_REQUIRE_SHARED(mbm, "benchmarks/mbm_panda/bookshelf_small_panda");
  Start({"--workers=1"});
  Problem problem = Register(*client_, panda + "/panda.urdf", panda + "/panda.srdf",
                             mbm + "/scene0001.yaml", mbm + "/request0001.yaml");
  auto result = client_->PlanStream(problem.request, {});
  ASSERT_TRUE(result.ok()) << result.status();
  EXPECT_TRUE(result->collision_free()) << result->message();
}

// MoveIt requests list the Panda's fingers, which this URDF fixes: a fixed
// joint at its one position (0) is accepted, anywhere else refused by name.
TEST_F(ServiceTest, FixedUrdfJointsAreAcceptedAtTheirFixedPosition) {
  TRAJOPT_REQUIRE_SHARED(panda, "robots/panda");
  TRAJOPT_REQUIRE_SHARED(mbm, "benchmarks/mbm_panda/bookshelf_small_panda");
  Start({"--workers=1"});
  Problem problem = Register(*client_, panda + "/panda.urdf", panda + "/panda.srdf",
                             mbm + "/scene0001.yaml", mbm + "/request0001.yaml");
  v1::PlanRequest request = problem.request;
  request.mutable_fixed_joints()->Clear();
  for (const char* finger : {"panda_finger_joint1", "panda_finger_joint2"}) {
    request.mutable_fixed_joints()->add_joint_names(finger);
    request.mutable_fixed_joints()->add_positions(0.0);
  }
  auto planned = client_->Plan(request);
  ASSERT_TRUE(planned.ok()) << planned.status();
  EXPECT_TRUE(planned->result().collision_free()) << planned->result().message();

  request.mutable_fixed_joints()->set_positions(1, 0.065);
  auto refused = client_->Plan(request);
  EXPECT_EQ(CodeAndReason(refused.status()), std::make_pair(absl::StatusCode::kInvalidArgument,
                                                            std::string("FIXED_JOINT_POSITION")));
  EXPECT_EQ(FieldOf(refused.status()), "fixed_joints.positions[1]");
  EXPECT_THAT(std::string(refused.status().message()), HasSubstr("panda_finger_joint2"));
  // Not a joint at all stays UNKNOWN_JOINT.
  request.mutable_fixed_joints()->set_joint_names(1, "panda_thumb");
  EXPECT_EQ(CodeAndReason(client_->Plan(request).status()),
            std::make_pair(absl::StatusCode::kInvalidArgument, std::string("UNKNOWN_JOINT")));
}

TEST_F(ServiceTest, StreamSendsIncreasingIterationsThenExactlyOneResult) {
  Start({"--workers=1"});
  Problem problem = RegisterDemo(*client_);
  std::vector<int> iterations;
  auto result = client_->PlanStream(problem.request, [&](const v1::IterationProgress& p) {
    iterations.push_back(p.iteration());
    return true;
  });
  // PlanStream itself fails unless exactly one result event arrived.
  ASSERT_TRUE(result.ok()) << result.status();
  ASSERT_FALSE(iterations.empty());
  for (size_t i = 1; i < iterations.size(); ++i) EXPECT_GT(iterations[i], iterations[i - 1]);
  EXPECT_EQ(static_cast<int>(iterations.size()), result->iteration_count());
}

// CancelPlan stops a stream without losing its work: the last event is the
// result, with the best trajectory so far, validated.
TEST_F(ServiceTest, AStoppedStreamEndsWithItsBestResultSoFar) {
  Start({"--workers=1"});
  Problem problem = RegisterDemo(*client_);
  auto channel = grpc::CreateChannel(server_->address(), grpc::InsecureChannelCredentials());
  auto stub = v1::PlannerService::NewStub(channel);
  grpc::ClientContext context;
  context.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(120));
  v1::PlanRequest request = Slow(problem.request);
  request.set_request_id("stop-me");
  auto reader = stub->PlanStream(&context, request);
  std::vector<v1::PlanEvent> events;
  v1::PlanEvent event;
  while (reader->Read(&event)) {
    if (events.empty()) {
      ASSERT_TRUE(event.has_progress());
      EXPECT_EQ(event.request_id(), "stop-me");
      auto stopped = client_->CancelPlan(event.request_id());
      ASSERT_TRUE(stopped.ok()) << stopped.status();
      EXPECT_EQ(*stopped, 1);
    }
    events.push_back(event);
  }
  const grpc::Status status = reader->Finish();
  ASSERT_TRUE(status.ok()) << status.error_message();
  ASSERT_GE(events.size(), 2u);
  ASSERT_TRUE(events.back().has_result());
  const v1::PlanResult& result = events.back().result();
  EXPECT_EQ(result.termination(), v1::TERMINATION_CANCELLED) << result.message();
  EXPECT_EQ(result.trajectory().points_size(), request.num_steps());
  EXPECT_EQ(result.trajectory().joint_names_size(), request.start().joint_names_size());
  EXPECT_GT(result.duration().seconds() + result.duration().nanos(), 0);
  EXPECT_GT(result.timings().validate_time().seconds() + result.timings().validate_time().nanos(),
            0);  // the validator checked it
  EXPECT_EQ(result.scene().scene_id(), problem.scene.scene_id());
  EXPECT_LT(result.iteration_count(), 1000);
  // Only the last event is a result.
  for (size_t i = 0; i + 1 < events.size(); ++i) EXPECT_TRUE(events[i].has_progress());
  // The plan is no longer in flight.
  EXPECT_EQ(CodeAndReason(client_->CancelPlan("stop-me").status()),
            std::make_pair(absl::StatusCode::kNotFound, std::string("UNKNOWN_PLAN")));
  // The client library stops a stream that way when its callback says so.
  int seen = 0;
  auto stopped = client_->PlanStream(Slow(problem.request),
                                     [&](const v1::IterationProgress&) { return ++seen < 2; });
  ASSERT_TRUE(stopped.ok()) << stopped.status();
  EXPECT_EQ(stopped->termination(), v1::TERMINATION_CANCELLED);
  EXPECT_EQ(stopped->trajectory().points_size(), 1000);
}

// A unary plan stopped by CancelPlan answers with its best result too.
TEST_F(ServiceTest, AStoppedPlanAnswersWithItsBestResultSoFar) {
  Start({"--workers=1"});
  Problem problem = RegisterDemo(*client_);
  v1::PlanRequest request = Slow(problem.request);
  request.set_request_id("unary-stop");
  auto running = std::async(std::launch::async, [&] { return client_->Plan(request); });
  // Stopped once a worker runs it (a queued one would end PLAN_CANCELLED).
  ASSERT_TRUE(Eventually([&] {
    return MetricValue(HttpGet(server_->metrics_port(), "/metrics"), "trajopt_busy_workers") == 1;
  }));
  auto stopped = client_->CancelPlan("unary-stop");
  ASSERT_TRUE(stopped.ok()) << stopped.status();
  auto response = running.get();
  ASSERT_TRUE(response.ok()) << response.status();
  EXPECT_EQ(response->request_id(), "unary-stop");
  EXPECT_EQ(response->result().termination(), v1::TERMINATION_CANCELLED);
  EXPECT_EQ(response->result().trajectory().points_size(), 1000);
}

// A client that cancels the call itself is gone: no result, and the worker
// lets go of the solve.
TEST_F(ServiceTest, CancellingTheCallMidSolveFreesTheWorker) {
  Start({"--workers=1", "--queue-depth=0"});
  Problem problem = RegisterDemo(*client_);
  const auto start = std::chrono::steady_clock::now();
  auto channel = grpc::CreateChannel(server_->address(), grpc::InsecureChannelCredentials());
  auto stub = v1::PlannerService::NewStub(channel);
  grpc::ClientContext context;
  auto reader = stub->PlanStream(&context, Slow(problem.request));
  v1::PlanEvent event;
  int events = 0;
  while (reader->Read(&event)) {
    if (++events == 2) context.TryCancel();  // at the second iteration
  }
  EXPECT_EQ(reader->Finish().error_code(), grpc::StatusCode::CANCELLED);
  // The single worker takes the next plan: the cancelled solve let go.
  EXPECT_TRUE(Eventually([&] {
    return MetricValue(HttpGet(server_->metrics_port(), "/metrics"), "trajopt_busy_workers") == 0;
  }));
  auto next = client_->Plan(problem.request);
  EXPECT_TRUE(next.ok()) << next.status();
  EXPECT_LT(std::chrono::steady_clock::now() - start, std::chrono::seconds(60));
}

TEST_F(ServiceTest, UnsetNumStepsPlansWithThePlannersDefault) {
  Start({"--workers=1"});
  Problem problem = RegisterDemo(*client_);
  problem.request.clear_num_steps();
  auto response = client_->Plan(problem.request);
  ASSERT_TRUE(response.ok()) << response.status();
  EXPECT_TRUE(response->result().success()) << response->result().message();
  EXPECT_EQ(response->result().trajectory().points_size(), planning::PlanRequest().num_steps);
}

// A scene of `boxes` unit boxes, as CreateScene takes it.
v1::Scene Boxes(const std::string& id, int boxes) {
  v1::Scene scene;
  scene.set_scene_id(id);
  for (int i = 0; i < boxes; ++i) {
    v1::SceneObject* box = scene.add_objects();
    box->set_id(fmt::format("box{}", i));
    box->mutable_box()->mutable_size_m()->set_x(1);
    box->mutable_box()->mutable_size_m()->set_y(1);
    box->mutable_box()->mutable_size_m()->set_z(1);
    box->mutable_pose()->mutable_position_m()->set_x(3 + i);
  }
  return scene;
}

// The deadline bounds the solve, which stops early enough to answer in time
// with its best result so far, unary and streamed.
TEST_F(ServiceTest, ADeadlineEndsThePlanWithItsBestResultInTime) {
  Start({"--workers=1", "--queue-depth=0"});
  Problem problem = RegisterDemo(*client_);
  // Slow() with a trust region that must shrink to 1e-9 before it counts
  // as converged takes longer than this in the ASan build; its solve gets
  // three quarters of it.
  constexpr auto kDeadline = std::chrono::seconds(4);
  client::ClientOptions options;
  options.addresses = {server_->address()};
  options.timeout = kDeadline;
  auto hurried = *Client::Connect(options);
  const auto start = std::chrono::steady_clock::now();
  v1::PlanRequest slower = Slow(problem.request);
  slower.mutable_sco()->mutable_min_trust_region()->set_value(1e-9);
  slower.mutable_sco()->mutable_improve_ratio_threshold()->set_value(0.9);
  auto bounded = hurried->Plan(slower);
  ASSERT_TRUE(bounded.ok()) << bounded.status();
  std::cout << "unary plan answered after "
            << std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count()
            << " s of a " << kDeadline.count() << " s deadline\n";
  EXPECT_EQ(bounded->result().termination(), v1::TERMINATION_TIME_LIMIT)
      << bounded->result().message();
  EXPECT_EQ(bounded->result().trajectory().points_size(), 1000);
  auto streamed = hurried->PlanStream(slower, {});
  ASSERT_TRUE(streamed.ok()) << streamed.status();
  EXPECT_EQ(streamed->termination(), v1::TERMINATION_TIME_LIMIT);
  EXPECT_EQ(streamed->trajectory().points_size(), 1000);
  EXPECT_TRUE(Eventually([&] {
    return MetricValue(HttpGet(server_->metrics_port(), "/metrics"), "trajopt_busy_workers") == 0;
  }));
  auto next = client_->Plan(problem.request);
  EXPECT_TRUE(next.ok()) << next.status();
}

// Lists page in id order (AIP-158) and return summaries unless asked for
// the full view; a token they did not make is refused.
TEST_F(ServiceTest, ListsPageInIdOrderWithSummariesByDefault) {
  Start({"--workers=1"});
  Problem problem = RegisterDemo(*client_);
  for (int i = 0; i < 4; ++i) {
    ASSERT_TRUE(client_->CreateScene(Boxes(fmt::format("page-{}", i), 3)).ok());
  }
  auto channel = grpc::CreateChannel(server_->address(), grpc::InsecureChannelCredentials());
  auto scenes = v1::SceneService::NewStub(channel);
  std::vector<std::string> ids;
  v1::ListScenesRequest request;
  request.set_page_size(2);
  int pages = 0;
  do {
    grpc::ClientContext context;
    v1::ListScenesResponse response;
    ASSERT_TRUE(scenes->ListScenes(&context, request, &response).ok());
    EXPECT_LE(response.scenes_size(), 2);
    for (const v1::Scene& scene : response.scenes()) {
      ids.push_back(scene.scene_id());
      EXPECT_EQ(scene.objects_size(), 0);  // a summary
      EXPECT_GT(scene.object_count(), 0);
      EXPECT_GT(scene.version(), 0);
    }
    request.set_page_token(response.next_page_token());
    ++pages;
  } while (!request.page_token().empty() && pages < 10);
  EXPECT_EQ(pages, 3);  // 5 scenes: the demo's and four
  ASSERT_EQ(ids.size(), 5u);
  EXPECT_TRUE(std::is_sorted(ids.begin(), ids.end()));

  auto full = client_->ListScenes(v1::LIST_VIEW_FULL);
  ASSERT_TRUE(full.ok()) << full.status();
  ASSERT_EQ(full->size(), 5u);
  for (const v1::Scene& scene : *full) EXPECT_EQ(scene.objects_size(), scene.object_count());

  auto bad_list = [&](const v1::ListScenesRequest& bad) {
    grpc::ClientContext context;
    v1::ListScenesResponse response;
    return CodeAndReason(client::FromGrpc(scenes->ListScenes(&context, bad, &response)));
  };
  v1::ListScenesRequest bad;
  bad.set_page_token("not-a-token");
  EXPECT_EQ(bad_list(bad),
            std::make_pair(absl::StatusCode::kInvalidArgument, std::string("INVALID_PAGE_TOKEN")));
  // A token of one view is not one of the other.
  request.Clear();
  request.set_page_size(1);
  {
    grpc::ClientContext context;
    v1::ListScenesResponse response;
    ASSERT_TRUE(scenes->ListScenes(&context, request, &response).ok());
    bad.set_page_token(response.next_page_token());
  }
  bad.set_view(v1::LIST_VIEW_FULL);
  EXPECT_EQ(bad_list(bad),
            std::make_pair(absl::StatusCode::kInvalidArgument, std::string("INVALID_PAGE_TOKEN")));
  bad.Clear();
  bad.set_page_size(-1);
  EXPECT_EQ(bad_list(bad),
            std::make_pair(absl::StatusCode::kInvalidArgument, std::string("INVALID_PAGE_SIZE")));

  auto summaries = client_->ListRobots();
  ASSERT_TRUE(summaries.ok()) << summaries.status();
  ASSERT_EQ(summaries->size(), 1u);
  EXPECT_EQ(summaries->front().robot_id(), problem.robot.robot_id());
  EXPECT_EQ(summaries->front().joints_size(), 0);
  EXPECT_GT(summaries->front().dof_count(), 0);
  auto robots = client_->ListRobots(v1::LIST_VIEW_FULL);
  ASSERT_TRUE(robots.ok()) << robots.status();
  EXPECT_EQ(robots->front().joints_size(), robots->front().dof_count());
}

// What a service owner watches: queue waits, plans by termination and
// success, and the time scenes take to prepare.
TEST_F(ServiceTest, MetricsCountPlansByOutcomeAndTimeQueuesAndScenes) {
  Start({"--workers=1"});
  Problem problem = RegisterDemo(*client_);
  ASSERT_TRUE(client_->Plan(problem.request).ok());
  v1::PlanRequest inline_request = problem.request;
  *inline_request.mutable_inline_scene()->mutable_objects() = problem.scene.objects();
  ASSERT_TRUE(client_->Plan(inline_request).ok());
  const std::string metrics = HttpGet(server_->metrics_port(), "/metrics");
  EXPECT_THAT(metrics, HasSubstr("trajopt_plans_total{termination=\"TERMINATION_CONVERGED\","
                                 "success=\"true\"} 2"));
  EXPECT_EQ(MetricValue(metrics, "trajopt_queue_wait_seconds_count"), 2);
  EXPECT_THAT(metrics, HasSubstr("trajopt_scene_preparation_seconds_count{kind=\"stored\"} 1"));
  EXPECT_THAT(metrics, HasSubstr("trajopt_scene_preparation_seconds_count{kind=\"inline\"} 1"));
}

TEST_F(ServiceTest, StoredScenesAreHeldToTheirByteBudget) {
  // What the budget counts, and /metrics shows (server/README.md): the scene
  // as stored, at version 1, plus 2,500 bytes for each object's collision
  // worlds (these boxes have no mesh triangles).
  auto held = [](v1::Scene scene, int version = 1) {
    scene.set_version(version);
    return static_cast<double>(scene.ByteSizeLong() + 2'500 * scene.objects_size());
  };
  ASSERT_LT(held(Boxes("a", 10)), 40'000);
  ASSERT_GT(held(Boxes("a", 10)) + held(Boxes("b", 10)), 40'000);
  Start({"--workers=1", "--max-scene-bytes=40000"});
  ASSERT_TRUE(client_->CreateScene(Boxes("a", 10)).ok());
  EXPECT_EQ(SceneBytes(), held(Boxes("a", 10)));
  auto full = client_->CreateScene(Boxes("b", 10));
  EXPECT_EQ(CodeAndReason(full.status()),
            std::make_pair(absl::StatusCode::kResourceExhausted, std::string("STORAGE_FULL")));
  EXPECT_THAT(std::string(full.status().message()), HasSubstr("(--max-scene-bytes)"));

  // An update that would pass the budget leaves the scene as it was.
  v1::UpdateSceneRequest grow;
  grow.set_scene_id("a");
  grow.set_expected_version(1);
  *grow.mutable_objects() = Boxes("a", 30).objects();
  EXPECT_EQ(CodeAndReason(client_->UpdateScene(grow).status()),
            std::make_pair(absl::StatusCode::kResourceExhausted, std::string("STORAGE_FULL")));
  auto scenes = v1::SceneService::NewStub(
      grpc::CreateChannel(server_->address(), grpc::InsecureChannelCredentials()));
  {
    grpc::ClientContext context;
    v1::GetSceneRequest get;
    get.set_scene_id("a");
    v1::Scene a;
    ASSERT_TRUE(scenes->GetScene(&context, get, &a).ok());
    EXPECT_EQ(a.version(), 1);
    EXPECT_EQ(a.objects_size(), 10);
  }
  // One that fits once the scene's own bytes are freed replaces them.
  *grow.mutable_objects() = Boxes("a", 12).objects();
  ASSERT_GT(held(Boxes("a", 10)) + held(Boxes("a", 12)), 40'000);
  ASSERT_TRUE(client_->UpdateScene(grow).ok());
  v1::Scene updated = Boxes("a", 12);
  updated.mutable_frame();  // an update stores the frame it names, here the world's
  EXPECT_EQ(SceneBytes(), held(updated, 2));
  // Deleting a scene frees its bytes.
  grpc::ClientContext context;
  v1::DeleteSceneRequest remove;
  remove.set_scene_id("a");
  v1::DeleteSceneResponse removed;
  ASSERT_TRUE(scenes->DeleteScene(&context, remove, &removed).ok());
  EXPECT_EQ(SceneBytes(), 0);
  EXPECT_TRUE(client_->CreateScene(Boxes("b", 10)).ok());
  EXPECT_EQ(SceneBytes(), held(Boxes("b", 10)));
}

// An inline scene is counted as a stored one would be, against its own
// per-plan limit; the stored scenes' budget is not touched.
TEST_F(ServiceTest, InlineScenesAreHeldToTheirPerPlanLimit) {
  Start({"--workers=1", "--max-inline-scene-bytes=40000"});
  const Problem demo = RegisterDemo(*client_);
  const double stored = SceneBytes();  // the demo's scene
  v1::PlanRequest request = demo.request;
  *request.mutable_inline_scene() = Boxes("inline", 20);  // ~52,000 bytes counted
  auto refused = client_->Plan(request);
  EXPECT_EQ(CodeAndReason(refused.status()), std::make_pair(absl::StatusCode::kResourceExhausted,
                                                            std::string("INLINE_SCENE_TOO_LARGE")));
  EXPECT_THAT(std::string(refused.status().message()), HasSubstr("(--max-inline-scene-bytes)"));
  *request.mutable_inline_scene() = Boxes("inline", 10);  // ~26,000, and out of the arm's way
  auto planned = client_->Plan(request);
  ASSERT_TRUE(planned.ok()) << planned.status();
  EXPECT_TRUE(planned->result().success()) << planned->result().message();
  EXPECT_EQ(SceneBytes(), stored);
}

TEST_F(ServiceTest, RobotsAreHeldToTheirByteBudget) {
  // Room for the demo robot, which the server loads at start, and no more.
  const DemoFiles demo = Demo();
  const auto demo_bytes =
      std::filesystem::file_size(demo.urdf) + std::filesystem::file_size(demo.srdf);
  Start({"--workers=1", fmt::format("--max-robot-bytes={}", demo_bytes + 100)});
  v1::RegisterRobotRequest other;
  other.set_urdf(
      "<robot name='block'><link name='base'><collision><geometry><box size='1 1 1'/>"
      "</geometry></collision></link></robot>");
  auto full = client_->RegisterRobot(other);
  EXPECT_EQ(CodeAndReason(full.status()),
            std::make_pair(absl::StatusCode::kResourceExhausted, std::string("STORAGE_FULL")));
  EXPECT_THAT(std::string(full.status().message()), HasSubstr("(--max-robot-bytes)"));
  // Registering what is already held still succeeds.
  auto again = client::RobotRequestFromFiles(demo.urdf, demo.srdf);
  ASSERT_TRUE(again.ok()) << again.status();
  EXPECT_TRUE(client_->RegisterRobot(*again).ok());
}

TEST_F(ServiceTest, FullQueueGivesResourceExhaustedWithARetryHint) {
  Start({"--workers=1", "--queue-depth=0"});
  Problem problem = RegisterDemo(*client_);
  std::atomic<bool> stop{false};
  auto running = StartSlowPlan(problem.request, &stop);

  // Raw stub: the details must carry ErrorInfo and RetryInfo.
  auto channel = grpc::CreateChannel(server_->address(), grpc::InsecureChannelCredentials());
  auto stub = v1::PlannerService::NewStub(channel);
  grpc::ClientContext context;
  v1::PlanResponse response;
  const grpc::Status status = stub->Plan(&context, problem.request, &response);
  stop = true;
  EXPECT_EQ(status.error_code(), grpc::StatusCode::RESOURCE_EXHAUSTED);
  google::rpc::Status details;
  ASSERT_TRUE(details.ParseFromString(status.error_details()));
  bool has_reason = false, has_retry = false;
  for (const auto& any : details.details()) {
    google::rpc::ErrorInfo info;
    google::rpc::RetryInfo retry;
    if (any.UnpackTo(&info))
      has_reason = info.reason() == "QUEUE_FULL" && info.domain() == "trajopt.dev";
    if (any.UnpackTo(&retry))
      has_retry = retry.retry_delay().seconds() > 0 || retry.retry_delay().nanos() > 0;
  }
  EXPECT_TRUE(has_reason);
  EXPECT_TRUE(has_retry);
  auto stopped = running.get();
  ASSERT_TRUE(stopped.ok()) << stopped.status();
  EXPECT_EQ(stopped->termination(), v1::TERMINATION_CANCELLED);
}

// An inline scene's convex hulls are computed by a worker, after admission:
// with every worker busy, a plan whose scene would take seconds to convert
// is refused at once instead of converting it first on the gRPC thread.
TEST_F(ServiceTest, InlineScenesAreConvertedOnlyOnceAdmitted) {
  Start({"--workers=1", "--queue-depth=0"});
  Problem problem = RegisterDemo(*client_);
  std::atomic<bool> stop{false};
  auto running = StartSlowPlan(problem.request, &stop);
  v1::PlanRequest heavy = problem.request;
  v1::SceneObject* rings = heavy.mutable_inline_scene()->add_objects();
  rings->set_id("rings");
  rings->mutable_pose()->mutable_position_m()->set_x(5);  // far from the arm
  for (int i = 0; i < 8000; ++i) {  // two thin rings: qhull's slow case (seconds)
    const double angle = 2 * M_PI * (i / 2) / 4000.0;
    auto* v = rings->mutable_convex_mesh();
    v->add_vertices_m(0.5 * std::cos(angle));
    v->add_vertices_m(0.5 * std::sin(angle));
    v->add_vertices_m(i % 2 == 0 ? 0.0 : 1e-3);
  }
  const auto start = std::chrono::steady_clock::now();
  auto refused = client_->Plan(heavy);
  // Converting first took 2.1 s here (ASan build).
  EXPECT_LT(std::chrono::steady_clock::now() - start, std::chrono::seconds(1));
  EXPECT_EQ(CodeAndReason(refused.status()),
            std::make_pair(absl::StatusCode::kResourceExhausted, std::string("QUEUE_FULL")));
  stop = true;
  auto stopped = running.get();
  ASSERT_TRUE(stopped.ok()) << stopped.status();
  EXPECT_EQ(stopped->termination(), v1::TERMINATION_CANCELLED);
}

TEST_F(ServiceTest, SigtermLetsTheRunningPlanFinishAndExitsZero) {
  Start({"--workers=1", "--drain-grace-s=60"});
  Problem problem = RegisterDemo(*client_);
  std::promise<void> started;
  auto running = std::async(std::launch::async, [&] {
    bool first = true;
    return client_->PlanStream(problem.request, [&](const v1::IterationProgress&) {
      if (first) started.set_value();
      first = false;
      return true;
    });
  });
  ASSERT_EQ(started.get_future().wait_for(std::chrono::seconds(60)), std::future_status::ready);
  EXPECT_EQ(server_->SignalAndWait(SIGTERM, std::chrono::seconds(60)), 0) << server_->logs();
  auto result = running.get();
  EXPECT_TRUE(result.ok()) << result.status();
  EXPECT_NE(server_->logs().find("draining"), std::string::npos);
}

// A plan still queued when the drain starts is answered at once, with the
// documented reason, while the running one may use the whole grace period.
TEST_F(ServiceTest, SigtermAnswersQueuedPlansShuttingDownAtOnce) {
  Start({"--workers=1", "--drain-grace-s=60"});
  Problem problem = RegisterDemo(*client_);
  std::atomic<bool> stop{false};
  auto running = StartSlowPlan(problem.request, &stop);
  auto queued = std::async(std::launch::async, [&] { return client_->Plan(problem.request); });
  ASSERT_TRUE(Eventually([&] {
    return MetricValue(HttpGet(server_->metrics_port(), "/metrics"), "trajopt_queue_depth") == 1;
  }));
  const auto signalled = std::chrono::steady_clock::now();
  ASSERT_EQ(kill(server_->pid(), SIGTERM), 0);
  ASSERT_EQ(queued.wait_for(std::chrono::seconds(20)), std::future_status::ready);
  EXPECT_LT(std::chrono::steady_clock::now() - signalled, std::chrono::seconds(20));
  EXPECT_EQ(CodeAndReason(queued.get().status()),
            std::make_pair(absl::StatusCode::kUnavailable, std::string("SHUTTING_DOWN")));
  stop = true;  // the client stops the running plan; the server then exits
  // Its best result so far, or CANCELLED when the draining server no
  // longer took the CancelPlan and the client cancelled the call.
  auto stopped = running.get();
  EXPECT_TRUE(stopped.ok() ? stopped->termination() == v1::TERMINATION_CANCELLED
                           : stopped.status().code() == absl::StatusCode::kCancelled)
      << stopped.status();
  EXPECT_EQ(server_->SignalAndWait(SIGTERM, std::chrono::seconds(60)), 0) << server_->logs();
}

TEST_F(ServiceTest, SigtermCancelsPlansStillRunningAfterTheGracePeriod) {
  Start({"--workers=1", "--drain-grace-s=0.2"});
  Problem problem = RegisterDemo(*client_);
  std::promise<void> started;
  auto running = std::async(std::launch::async, [&] {
    bool first = true;
    return client_->PlanStream(Slow(problem.request), [&](const v1::IterationProgress&) {
      if (first) started.set_value();
      first = false;
      return true;
    });
  });
  ASSERT_EQ(started.get_future().wait_for(std::chrono::seconds(60)), std::future_status::ready);
  EXPECT_EQ(server_->SignalAndWait(SIGTERM, std::chrono::seconds(60)), 0) << server_->logs();
  EXPECT_FALSE(running.get().ok());
}

// The CLI against a server and in-process: same JSON fields, both plans
// collision-free; errors exit non-zero with the code and reason.
TEST_F(ServiceTest, CliPlansOverTheServerAndInProcessWithTheSameJson) {
  Start({"--workers=1"});
  const DemoFiles demo = Demo();
  const std::string cli = BinDir() + "/trajopt";
  const std::string server = " --server " + server_->address();
  const std::string problem = " plan --robot " + demo.urdf + " --srdf " + demo.srdf + " --scene " +
                              demo.scene + " --request " + demo.request + " --json";

  auto [health_code, health] = RunCommand(cli + server + " health");
  EXPECT_EQ(health_code, 0) << health;
  EXPECT_NE(health.find("SERVING"), std::string::npos);
  auto [add_code, added] =
      RunCommand(cli + server + " robots add " + demo.urdf + " --srdf " + demo.srdf);
  EXPECT_EQ(add_code, 0) << added;
  EXPECT_EQ(added.rfind("sha256:", 0), 0u) << added;
  auto [push_code, pushed] = RunCommand(cli + server + " scenes push " + demo.scene);
  EXPECT_EQ(push_code, 0) << pushed;
  EXPECT_NE(pushed.find("version 1"), std::string::npos) << pushed;

  for (const std::string& where : {server, std::string()}) {
    auto [code, output] = RunCommand(cli + where + problem);
    EXPECT_EQ(code, 0) << output;
    auto json = nlohmann::json::parse(output, nullptr, false);
    ASSERT_FALSE(json.is_discarded()) << output;
    for (const char* key :
         {"scene", "problem", "planner", "success", "collision_free", "time_s", "path_length_rad",
          "iterations", "termination", "joint_names", "trajectory"}) {
      EXPECT_TRUE(json.contains(key)) << key << " in " << output;
    }
    EXPECT_TRUE(json["collision_free"].get<bool>()) << output;
    EXPECT_EQ(json["trajectory"][0].size(), json["joint_names"].size());
  }

  auto [bad_code, bad] = RunCommand(cli + " --server 127.0.0.1:" + std::to_string(FreePort()) +
                                    " --timeout-s 2 health");
  EXPECT_NE(bad_code, 0);
  EXPECT_NE(bad.find("UNAVAILABLE"), std::string::npos) << bad;
}

// The CLI manages what the server holds, and `plan --server` stores no
// scene: it plans in the stored scene of the same content, or inline.
TEST_F(ServiceTest, CliListsShowsAndRemovesAndPlansWithoutStoringScenes) {
  Start({"--workers=1"});
  const DemoFiles demo = Demo();
  const std::string cli = BinDir() + "/trajopt --server " + server_->address();
  const std::string plan = " plan --robot " + demo.urdf + " --srdf " + demo.srdf + " --scene " +
                           demo.scene + " --request " + demo.request + " --json";
  auto scene_count = [&] {
    auto listed = client_->ListScenes();
    EXPECT_TRUE(listed.ok()) << listed.status();
    return listed.ok() ? static_cast<int>(listed->size()) : -1;
  };
  for (int i = 0; i < 2; ++i) {
    auto [code, output] = RunCommand(cli + plan);
    ASSERT_EQ(code, 0) << output;
    auto json = nlohmann::json::parse(output, nullptr, false);
    ASSERT_FALSE(json.is_discarded()) << output;
    EXPECT_EQ(json["scene_source"], "inline") << output;
  }
  EXPECT_EQ(scene_count(), 0);

  auto [push_code, pushed] = RunCommand(cli + " scenes push " + demo.scene);
  ASSERT_EQ(push_code, 0) << pushed;
  ASSERT_EQ(pushed.rfind("sha256:", 0), 0u) << pushed;
  const std::string scene_id = pushed.substr(0, pushed.find(' '));
  auto [again_code, again] = RunCommand(cli + " scenes push " + demo.scene);
  EXPECT_EQ(again_code, 0) << again;
  EXPECT_EQ(again, pushed);  // the same content is stored once
  auto [code, output] = RunCommand(cli + plan);
  ASSERT_EQ(code, 0) << output;
  auto json = nlohmann::json::parse(output, nullptr, false);
  ASSERT_FALSE(json.is_discarded()) << output;
  EXPECT_EQ(json["scene_source"], "stored") << output;
  EXPECT_EQ(json["scene_id"], scene_id) << output;
  EXPECT_EQ(json["scene_version"], 1) << output;
  EXPECT_EQ(scene_count(), 1);

  auto [list_code, listed] = RunCommand(cli + " scenes list");
  EXPECT_EQ(list_code, 0) << listed;
  EXPECT_THAT(listed, HasSubstr(scene_id + "  version 1  objects "));
  auto [show_code, shown] = RunCommand(cli + " scenes show " + scene_id);
  EXPECT_EQ(show_code, 0) << shown;
  EXPECT_THAT(shown, HasSubstr("\"objects\""));
  auto [rm_code, removed] = RunCommand(cli + " scenes rm " + scene_id);
  EXPECT_EQ(rm_code, 0) << removed;
  EXPECT_EQ(scene_count(), 0);
  auto [gone_code, gone] = RunCommand(cli + " scenes show " + scene_id);
  EXPECT_EQ(gone_code, 1);
  EXPECT_THAT(gone, HasSubstr("UNKNOWN_SCENE"));

  auto robot = client_->ListRobots();
  ASSERT_TRUE(robot.ok() && robot->size() == 1u);
  const std::string robot_id = robot->front().robot_id();
  auto [robots_code, robots] = RunCommand(cli + " robots list --json");
  EXPECT_EQ(robots_code, 0) << robots;
  auto robots_json = nlohmann::json::parse(robots, nullptr, false);
  ASSERT_TRUE(robots_json.is_array()) << robots;
  EXPECT_EQ(robots_json[0]["robot_id"], robot_id);
  EXPECT_EQ(robots_json[0]["name"], "demo_arm");
  auto [robot_code, shown_robot] = RunCommand(cli + " robots show " + robot_id);
  EXPECT_EQ(robot_code, 0) << shown_robot;
  EXPECT_THAT(shown_robot, HasSubstr("\"joints\""));
  auto [robot_rm_code, robot_removed] = RunCommand(cli + " robots rm " + robot_id);
  EXPECT_EQ(robot_rm_code, 0) << robot_removed;
  auto none = client_->ListRobots();
  ASSERT_TRUE(none.ok()) << none.status();
  EXPECT_TRUE(none->empty());
}

// ------------------------------------------------------------ bad input

class BadInputTest : public ServiceTest {
 protected:
  void SetUp() override {
    Start({"--workers=1", "--max-message-bytes=200000"});
    problem_ = RegisterDemo(*client_);
  }
  // The (reason, field) of a plan that must be INVALID_ARGUMENT.
  std::pair<std::string, std::string> ReasonAndField(const v1::PlanRequest& request) {
    auto response = client_->Plan(request);
    EXPECT_EQ(response.status().code(), absl::StatusCode::kInvalidArgument) << response.status();
    return {ReasonOf(response.status()), FieldOf(response.status())};
  }
  std::pair<absl::StatusCode, std::string> PlanError(const v1::PlanRequest& request) {
    auto response = client_->Plan(request);
    EXPECT_FALSE(response.ok());
    return CodeAndReason(response.status());
  }
  Problem problem_;
};

const auto kInvalid = absl::StatusCode::kInvalidArgument;

TEST_F(BadInputTest, UnknownRobotIsNotFound) {
  v1::PlanRequest request = problem_.request;
  request.set_robot_id("sha256:0000");
  EXPECT_EQ(PlanError(request),
            std::make_pair(absl::StatusCode::kNotFound, std::string("UNKNOWN_ROBOT")));
}

TEST_F(BadInputTest, UnknownSceneIsNotFound) {
  v1::PlanRequest request = problem_.request;
  request.mutable_scene()->set_scene_id("no-such-scene");
  EXPECT_EQ(PlanError(request),
            std::make_pair(absl::StatusCode::kNotFound, std::string("UNKNOWN_SCENE")));
}

TEST_F(BadInputTest, MalformedUrdfIsInvalidArgument) {
  v1::RegisterRobotRequest request;
  request.set_urdf("<robot name='broken'><link name='a'>");
  auto robot = client_->RegisterRobot(request);
  EXPECT_EQ(CodeAndReason(robot.status()),
            std::make_pair(kInvalid, std::string("URDF_PARSE_ERROR")));
}

TEST_F(BadInputTest, MeshTheBundleDoesNotCarryIsInvalidArgument) {
  v1::RegisterRobotRequest request;
  request.set_urdf(
      "<robot name='r'><link name='base'><collision><geometry>"
      "<mesh filename='package://../../etc/passwd'/></geometry></collision></link></robot>");
  auto robot = client_->RegisterRobot(request);
  EXPECT_EQ(CodeAndReason(robot.status()),
            std::make_pair(kInvalid, std::string("MESH_NOT_IN_BUNDLE")));
}

// A glTF buffer naming a file of the server: its bytes used to come back as
// the mesh's vertices (or an error told whether the file exists).
TEST_F(BadInputTest, AMeshCannotMakeTheServerReadItsFiles) {
  const std::string path = ::testing::TempDir() + "service_test_buffer.bin";
  std::ofstream(path, std::ios::binary) << TetrahedronGltfBuffer();
  v1::RegisterRobotRequest request;
  request.set_urdf(
      "<robot name='r'><link name='base'><collision><geometry>"
      "<mesh filename='package://r/tet.gltf'/></geometry></collision></link></robot>");
  (*request.mutable_meshes())["package://r/tet.gltf"] = TetrahedronGltf(path);
  auto robot = client_->RegisterRobot(request);
  EXPECT_EQ(CodeAndReason(robot.status()),
            std::make_pair(kInvalid, std::string("MESH_PARSE_ERROR")));
  (*request.mutable_meshes())["package://r/tet.gltf"] = EmbeddedTetrahedronGltf();
  auto embedded = client_->RegisterRobot(request);
  EXPECT_TRUE(embedded.ok()) << embedded.status();
}

// A collision element urdfdom cannot read used to vanish, leaving a link that
// plans passed through while reporting collision_free.
TEST_F(BadInputTest, CollisionGeometryIsReadOrRefusedNeverDropped) {
  v1::RegisterRobotRequest request;
  request.set_urdf(
      "<robot name='r'><link name='base'><collision><geometry><box size='0.1 0.1'/>"
      "</geometry></collision></link></robot>");
  auto robot = client_->RegisterRobot(request);
  EXPECT_EQ(CodeAndReason(robot.status()),
            std::make_pair(kInvalid, std::string("INVALID_GEOMETRY")));
  EXPECT_THAT(std::string(robot.status().message()), HasSubstr("link 'base' collision 0: <box>"));

  request.set_urdf("<robot name='r'><link name='base'/></robot>");
  robot = client_->RegisterRobot(request);
  EXPECT_EQ(CodeAndReason(robot.status()),
            std::make_pair(kInvalid, std::string("NO_COLLISION_GEOMETRY")));
  request.set_allow_no_collision_geometry(true);
  robot = client_->RegisterRobot(request);
  EXPECT_TRUE(robot.ok()) << robot.status();
}

TEST_F(BadInputTest, NonFiniteStartIsInvalidArgument) {
  v1::PlanRequest request = problem_.request;
  request.mutable_start()->set_positions(0, std::numeric_limits<double>::quiet_NaN());
  EXPECT_EQ(PlanError(request), std::make_pair(kInvalid, std::string("NON_FINITE_VALUE")));
}

TEST_F(BadInputTest, InfiniteObstaclePoseIsInvalidArgument) {
  v1::Scene scene;
  v1::SceneObject* box = scene.add_objects();
  box->set_id("box");
  box->mutable_box()->mutable_size_m()->set_x(1);
  box->mutable_box()->mutable_size_m()->set_y(1);
  box->mutable_box()->mutable_size_m()->set_z(1);
  box->mutable_pose()->mutable_position_m()->set_x(std::numeric_limits<double>::infinity());
  auto created = client_->CreateScene(scene);
  EXPECT_EQ(CodeAndReason(created.status()),
            std::make_pair(kInvalid, std::string("NON_FINITE_VALUE")));
}

// Found by fuzzing: FCL's AABB tree dereferenced null on an obstacle this
// far out, which took the whole server down.
TEST_F(BadInputTest, ObstacleBeyondTheLargestCoordinateIsInvalidArgumentAndTheServerLives) {
  v1::Scene scene;
  for (const char* id : {"near", "far", "other"}) {
    v1::SceneObject* box = scene.add_objects();
    box->set_id(id);
    box->mutable_box()->mutable_size_m()->set_x(0.1);
    box->mutable_box()->mutable_size_m()->set_y(0.1);
    box->mutable_box()->mutable_size_m()->set_z(0.1);
    box->mutable_pose()->mutable_position_m()->set_x(std::string(id) == "far" ? 1e160 : 1);
  }
  auto created = client_->CreateScene(scene);
  EXPECT_EQ(CodeAndReason(created.status()),
            std::make_pair(kInvalid, std::string("COORDINATE_OUT_OF_RANGE")));
  EXPECT_NE(created.status().message().find("scene object 'far'"), std::string::npos)
      << created.status();
  scene.mutable_objects(1)->mutable_pose()->mutable_position_m()->set_x(2);
  EXPECT_TRUE(client_->CreateScene(scene).ok());
}

// Found by fuzzing: the message, which quotes the id, went out whole, and
// the client's 8 KiB header limit turned the error into RESOURCE_EXHAUSTED.
TEST_F(BadInputTest, AnErrorQuotingALongIdReachesTheClientCut) {
  v1::PlanRequest request = problem_.request;
  request.set_robot_id(std::string(20000, 'r'));
  auto planned = client_->Plan(request);
  EXPECT_EQ(CodeAndReason(planned.status()),
            std::make_pair(absl::StatusCode::kNotFound, std::string("UNKNOWN_ROBOT")));
  EXPECT_NE(planned.status().message().find("'rrrrrr"), std::string::npos) << planned.status();
  EXPECT_NE(planned.status().message().find("more bytes)"), std::string::npos) << planned.status();
}

// Ids the client chooses are echoed in logs, errors and every progress
// event, so they are held to collision::kMaxIdBytes, naming the field.
TEST_F(BadInputTest, OverlongIdsAreInvalidArgument) {
  v1::PlanRequest request = problem_.request;
  request.set_request_id(std::string(257, 'q'));
  auto planned = client_->Plan(request);
  EXPECT_EQ(CodeAndReason(planned.status()), std::make_pair(kInvalid, std::string("ID_TOO_LONG")));
  EXPECT_EQ(planned.status().message(), "request_id has 257 bytes; at most 256");
  request.set_request_id(std::string(256, 'q'));
  auto at_limit = client_->Plan(request);
  ASSERT_TRUE(at_limit.ok()) << at_limit.status();
  EXPECT_EQ(at_limit->request_id(), request.request_id());

  v1::Scene scene = problem_.scene;
  scene.set_scene_id(std::string(300, 's'));
  EXPECT_EQ(CodeAndReason(client_->CreateScene(scene).status()),
            std::make_pair(kInvalid, std::string("ID_TOO_LONG")));
  scene.set_scene_id("");
  scene.mutable_objects(0)->set_id(std::string(20000, 'o'));
  auto created = client_->CreateScene(scene);
  EXPECT_EQ(CodeAndReason(created.status()), std::make_pair(kInvalid, std::string("ID_TOO_LONG")));
  EXPECT_EQ(created.status().message(), "scene object #0: id has 20000 bytes; at most 256");
}

TEST_F(BadInputTest, WrongJointCountIsInvalidArgument) {
  v1::PlanRequest request = problem_.request;
  request.mutable_start()->clear_joint_names();
  request.mutable_start()->mutable_positions()->RemoveLast();
  EXPECT_EQ(PlanError(request), std::make_pair(kInvalid, std::string("JOINT_COUNT_MISMATCH")));
}

TEST_F(BadInputTest, UnknownJointIsInvalidArgument) {
  v1::PlanRequest request = problem_.request;
  request.mutable_goal()->mutable_joint()->mutable_state()->set_joint_names(0, "no_such_joint");
  EXPECT_EQ(PlanError(request), std::make_pair(kInvalid, std::string("UNKNOWN_JOINT")));
}

TEST_F(BadInputTest, UnknownGroupIsInvalidArgument) {
  v1::PlanRequest request = problem_.request;
  request.set_group("no_such_group");
  EXPECT_EQ(PlanError(request), std::make_pair(kInvalid, std::string("UNKNOWN_GROUP")));
}

TEST_F(BadInputTest, OneOrHugeNumStepsIsInvalidArgument) {
  v1::PlanRequest request = problem_.request;
  request.set_num_steps(1);
  EXPECT_EQ(PlanError(request), std::make_pair(kInvalid, std::string("NUM_STEPS_OUT_OF_RANGE")));
  request.set_num_steps(1'000'000);
  EXPECT_EQ(PlanError(request), std::make_pair(kInvalid, std::string("NUM_STEPS_OUT_OF_RANGE")));
}

// The engine checks what only it knows (limits, weights, margins, SCO
// settings); its errors name the request field as the wire spells it.
TEST_F(BadInputTest, EngineChecksNameTheWireField) {
  v1::PlanRequest request = problem_.request;
  request.mutable_start()->set_positions(0, 100);
  EXPECT_EQ(ReasonAndField(request), std::pair(std::string("OUTSIDE_JOINT_LIMITS"),
                                         std::string("start.positions")));
  request = problem_.request;
  request.set_num_steps(1);
  EXPECT_EQ(ReasonAndField(request),
            std::pair(std::string("NUM_STEPS_OUT_OF_RANGE"), std::string("num_steps")));
  request = problem_.request;
  request.mutable_collision()->mutable_safety_margin_m()->set_value(-1);
  EXPECT_EQ(ReasonAndField(request), std::pair(std::string("INVALID_MARGIN"),
                                         std::string("collision.safety_margin_m")));
  request = problem_.request;
  request.mutable_sco()->mutable_function_tolerance()->set_value(-1);
  EXPECT_EQ(ReasonAndField(request), std::pair(std::string("INVALID_SCO_OPTIONS"),
                                         std::string("sco.function_tolerance")));
  request = problem_.request;
  request.mutable_costs()->mutable_joint_velocity_coeff()->set_value(1e300);
  EXPECT_EQ(ReasonAndField(request), std::pair(std::string("INVALID_WEIGHT"),
                                         std::string("costs.joint_velocity_coeff")));
}

// Durations are checked as protobuf defines them, and no request can buy
// more time or iterations than the server gives one plan.
TEST_F(BadInputTest, DurationsAndPlanBudgetsAreBounded) {
  const std::pair<int64_t, int32_t> bad_durations[] = {
      {-1, 0}, {0, -5}, {INT64_MAX, 0}, {1, 1'000'000'000}};
  for (const auto& [seconds, nanos] : bad_durations) {
    SCOPED_TRACE(seconds);
    v1::PlanRequest request = problem_.request;
    request.mutable_sco()->mutable_time_limit()->set_seconds(seconds);
    request.mutable_sco()->mutable_time_limit()->set_nanos(nanos);
    EXPECT_EQ(ReasonAndField(request),
              std::pair(std::string("INVALID_DURATION"), std::string("sco.time_limit")));
    request = problem_.request;
    request.mutable_costs()->mutable_max_step_time()->set_seconds(seconds);
    request.mutable_costs()->mutable_max_step_time()->set_nanos(nanos);
    EXPECT_EQ(ReasonAndField(request),
              std::pair(std::string("INVALID_DURATION"), std::string("costs.max_step_time")));
  }
  v1::PlanRequest request = problem_.request;
  request.mutable_sco()->mutable_time_limit()->set_seconds(1'000'000'000);
  EXPECT_EQ(ReasonAndField(request),
            std::pair(std::string("ABOVE_SERVER_LIMIT"), std::string("sco.time_limit")));
  request = problem_.request;
  request.mutable_sco()->mutable_max_iterations()->set_value(INT32_MAX);
  EXPECT_EQ(ReasonAndField(request),
            std::pair(std::string("ABOVE_SERVER_LIMIT"), std::string("sco.max_iterations")));
  // At the limits, a plan runs.
  request = problem_.request;
  request.mutable_sco()->mutable_time_limit()->set_seconds(300);
  request.mutable_sco()->mutable_max_iterations()->set_value(10'000);
  EXPECT_TRUE(client_->Plan(request).ok());
}

TEST_F(BadInputTest, ExtremeButFiniteValuesAreReadOrRefusedByName) {
  // A quaternion of 1e300 names a rotation as well as one of 1: its plain
  // norm overflowed.
  v1::PlanRequest unit = problem_.request;
  unit.set_init_strategy(v1::INIT_STRATEGY_STRAIGHT_LINE);
  unit.mutable_goal()->mutable_orientation()->set_link("tool_tip");
  unit.mutable_goal()->mutable_orientation()->mutable_target_orientation()->set_w(1);
  v1::PlanRequest huge = unit;
  huge.mutable_goal()->mutable_orientation()->mutable_target_orientation()->set_w(1e300);
  auto planned_unit = client_->Plan(unit);
  auto planned_huge = client_->Plan(huge);
  ASSERT_TRUE(planned_unit.ok()) << planned_unit.status();
  ASSERT_TRUE(planned_huge.ok()) << planned_huge.status();
  EXPECT_EQ(planned_huge->result().trajectory().SerializeAsString(),
            planned_unit->result().trajectory().SerializeAsString());

  // A joint the plan moves cannot also be held.
  v1::PlanRequest request = problem_.request;
  request.mutable_fixed_joints()->add_joint_names(request.start().joint_names(0));
  request.mutable_fixed_joints()->add_positions(0);
  auto response = client_->Plan(request);
  EXPECT_EQ(CodeAndReason(response.status()),
            std::make_pair(kInvalid, std::string("FIXED_JOINT_IN_GROUP")));

  // A given trajectory far outside the limits.
  request = problem_.request;
  request.set_init_strategy(v1::INIT_STRATEGY_GIVEN);
  auto* init = request.mutable_initial_trajectory();
  *init->mutable_joint_names() = request.start().joint_names();
  for (int t = 0; t < request.num_steps(); ++t) {
    *init->add_points()->mutable_positions() = request.start().positions();
  }
  init->mutable_points(1)->set_positions(0, 1e300);
  response = client_->Plan(request);
  EXPECT_EQ(CodeAndReason(response.status()),
            std::make_pair(kInvalid, std::string("OUTSIDE_JOINT_LIMITS")));
  EXPECT_EQ(FieldOf(response.status()), "initial_trajectory.points");
}

// A request id is the client's text: in a text log it must not start a line
// of its own or send a terminal escape.
TEST_F(BadInputTest, RequestIdsCannotForgeLogLines) {
  v1::PlanRequest request = problem_.request;
  request.set_request_id("evil\nforged_event code=OK\x1b[2J");
  EXPECT_TRUE(client_->Plan(request).ok());
  const std::string logs = server_->logs();
  EXPECT_NE(logs.find("evil"), std::string::npos);
  EXPECT_EQ(logs.find("\nforged_event"), std::string::npos);
  EXPECT_EQ(logs.find('\x1b'), std::string::npos);
}

// Each point of a result carries time_from_start, velocities and
// accelerations; a control period resamples; bad limits name their field.
TEST_F(BadInputTest, ResultsAreTimedAndBadTimingNamesItsField) {
  auto planned = client_->Plan(problem_.request);
  ASSERT_TRUE(planned.ok()) << planned.status();
  const v1::PlanResult& result = planned->result();
  const int K = result.trajectory().joint_names_size();
  ASSERT_EQ(result.trajectory().points_size(), problem_.request.num_steps());
  double last = -1;
  for (const auto& point : result.trajectory().points()) {
    EXPECT_EQ(point.velocities_size(), K);
    EXPECT_EQ(point.accelerations_size(), K);
    const double t = point.time_from_start().seconds() + point.time_from_start().nanos() * 1e-9;
    EXPECT_GT(t, last);
    last = t;
  }
  const double duration = result.duration().seconds() + result.duration().nanos() * 1e-9;
  EXPECT_GT(duration, 0);
  EXPECT_NEAR(last, duration, 1e-9);

  v1::PlanRequest request = problem_.request;
  request.mutable_timing()->mutable_control_period()->set_nanos(10'000'000);
  // The demo's motion is acceleration-bound (1 rad/s^2 by default): a
  // quarter of it doubles the duration.
  request.mutable_timing()->set_max_acceleration_scaling_factor(0.25);
  auto resampled = client_->Plan(request);
  ASSERT_TRUE(resampled.ok()) << resampled.status();
  const auto& slow = resampled->result();
  const double slow_duration = slow.duration().seconds() + slow.duration().nanos() * 1e-9;
  EXPECT_NEAR(slow_duration, 2 * duration, 0.01 * duration);
  EXPECT_NEAR(slow.trajectory().points_size(), slow_duration / 0.01 + 1, 1.0);

  request = problem_.request;
  request.mutable_timing()->set_max_velocity_scaling_factor(1.5);
  EXPECT_EQ(ReasonAndField(request), std::pair(std::string("INVALID_SCALING_FACTOR"),
                                                 std::string("timing.max_velocity_scaling_factor")));
  request = problem_.request;
  request.mutable_timing()->set_max_acceleration_scaling_factor(-0.5);
  EXPECT_EQ(ReasonAndField(request),
            std::pair(std::string("INVALID_SCALING_FACTOR"),
                      std::string("timing.max_acceleration_scaling_factor")));
  request = problem_.request;
  request.mutable_timing()->set_max_velocity_scaling_factor(std::nan(""));
  EXPECT_EQ(ReasonAndField(request).first, "NON_FINITE_VALUE");
  request = problem_.request;
  (*request.mutable_timing()->mutable_max_acceleration())[request.start().joint_names(0)] = 0;
  EXPECT_EQ(ReasonAndField(request), std::pair(std::string("INVALID_ACCELERATION_LIMIT"),
                                                 std::string("timing.max_acceleration")));
  request = problem_.request;
  (*request.mutable_timing()->mutable_max_acceleration())["no_such_joint"] = 1;
  EXPECT_EQ(ReasonAndField(request).first, "UNKNOWN_JOINT");
  request = problem_.request;
  request.mutable_timing()->mutable_control_period()->set_seconds(-1);
  EXPECT_EQ(ReasonAndField(request),
            std::pair(std::string("INVALID_DURATION"), std::string("timing.control_period")));
  request = problem_.request;
  request.mutable_timing()->mutable_control_period()->set_nanos(1000);
  EXPECT_EQ(ReasonAndField(request),
            std::pair(std::string("INVALID_CONTROL_PERIOD"), std::string("timing.control_period")));
}

// A robot registered with MoveIt's joint_limits.yaml is timed with its
// accelerations where a request names none; a bad file fails registration.
TEST_F(BadInputTest, RobotsCarryTheirAccelerationLimits) {
  const DemoFiles demo = Demo();
  auto robot_request = client::RobotRequestFromFiles(demo.urdf, demo.srdf);
  ASSERT_TRUE(robot_request.ok()) << robot_request.status();
  std::string yaml = "joint_limits:\n";
  for (const std::string& joint : problem_.request.start().joint_names()) {
    yaml += fmt::format("  {}: {{has_acceleration_limits: true, max_acceleration: 4}}\n", joint);
  }
  robot_request->set_joint_limits_yaml(yaml);
  auto robot = client_->RegisterRobot(*robot_request);
  ASSERT_TRUE(robot.ok()) << robot.status();
  EXPECT_NE(robot->robot_id(), problem_.robot.robot_id());
  auto max_acceleration = [&](const std::string& robot_id) {
    v1::PlanRequest request = problem_.request;
    request.set_robot_id(robot_id);
    request.mutable_timing()->mutable_control_period()->set_nanos(5'000'000);
    auto planned = client_->Plan(request);
    EXPECT_TRUE(planned.ok()) << planned.status();
    double largest = 0;
    for (const auto& point : planned->result().trajectory().points()) {
      for (double a : point.accelerations()) largest = std::max(largest, std::abs(a));
    }
    return largest;
  };
  EXPECT_LE(max_acceleration(problem_.robot.robot_id()), 1.0 + 1e-6);  // the default
  const double limited = max_acceleration(robot->robot_id());
  EXPECT_GT(limited, 1.5);
  EXPECT_LE(limited, 4.0 + 1e-6);

  robot_request->set_joint_limits_yaml("joint_limits:\n  ghost: {has_acceleration_limits: true}\n");
  auto bad = client_->RegisterRobot(*robot_request);
  EXPECT_EQ(CodeAndReason(bad.status()),
            std::make_pair(kInvalid, std::string("MOVEIT_YAML_INVALID_FIELD")));
  EXPECT_EQ(FieldOf(bad.status()), "joint_limits_yaml");
}

TEST_F(BadInputTest, CancelPlanNamesAPlanInFlight) {
  EXPECT_EQ(CodeAndReason(client_->CancelPlan("no-such-plan").status()),
            std::make_pair(absl::StatusCode::kNotFound, std::string("UNKNOWN_PLAN")));
  auto missing = client_->CancelPlan("");
  EXPECT_EQ(CodeAndReason(missing.status()),
            std::make_pair(kInvalid, std::string("MISSING_REQUEST_ID")));
  EXPECT_EQ(FieldOf(missing.status()), "request_id");
}

TEST_F(BadInputTest, StaleSceneVersionIsAborted) {
  v1::UpdateSceneRequest update;
  update.set_scene_id(problem_.scene.scene_id());
  update.set_expected_version(problem_.scene.version());
  *update.mutable_objects() = problem_.scene.objects();
  auto updated = client_->UpdateScene(update);
  ASSERT_TRUE(updated.ok()) << updated.status();
  EXPECT_EQ(updated->version(), problem_.scene.version() + 1);
  // The same update again names a version that is no longer current.
  auto stale = client_->UpdateScene(update);
  EXPECT_EQ(CodeAndReason(stale.status()),
            std::make_pair(absl::StatusCode::kAborted, std::string("SCENE_VERSION_STALE")));
  v1::PlanRequest request = problem_.request;
  request.mutable_scene()->set_version(problem_.scene.version());
  EXPECT_EQ(PlanError(request),
            std::make_pair(absl::StatusCode::kAborted, std::string("SCENE_VERSION_STALE")));
}

TEST_F(BadInputTest, OversizedMessageIsResourceExhausted) {
  v1::Scene scene;
  v1::SceneObject* mesh = scene.add_objects();
  mesh->set_id("big");
  for (int i = 0; i < 30'000; ++i) mesh->mutable_convex_mesh()->add_vertices_m(i * 1e-3);
  auto created = client_->CreateScene(scene);
  EXPECT_EQ(CodeAndReason(created.status()),
            std::make_pair(absl::StatusCode::kResourceExhausted, std::string("MESSAGE_TOO_LARGE")));
}

}  // namespace
}  // namespace trajopt::testing
