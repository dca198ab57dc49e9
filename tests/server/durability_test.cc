// --data-dir over loopback, with real trajopt-server processes: SIGKILLed at
// random moments during a burst of robot and scene changes and restarted on
// the same folder, 50 times; damaged and leftover files; tenants and cells;
// a folder the server cannot use.

#include <signal.h>
#include <stdlib.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <map>
#include <optional>
#include <random>
#include <set>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <fmt/format.h>
#include <gmock/gmock.h>
#include <google/protobuf/util/message_differencer.h>
#include <grpcpp/grpcpp.h>
#include <gtest/gtest.h>

#include "client/client.h"
#include "tests/server/server_process.h"

namespace trajopt::testing {
namespace {

namespace fs = std::filesystem;
using google::protobuf::util::MessageDifferencer;
using ::testing::HasSubstr;
using ::testing::Not;
using Clock = std::chrono::steady_clock;

// The robot and scene calls as the wire has them (the client library has
// no deletes), with a bearer token when given.
class Api {
 public:
  explicit Api(const std::string& address, std::string token = "")
      : channel_(grpc::CreateChannel(address, grpc::InsecureChannelCredentials())),
        robots_(v1::RobotService::NewStub(channel_)),
        scenes_(v1::SceneService::NewStub(channel_)),
        token_(std::move(token)) {}

  StatusOr<v1::RegisterRobotResponse> RegisterRobot(const v1::RegisterRobotRequest& request) {
    return Call(*robots_, &v1::RobotService::Stub::RegisterRobot, request);
  }
  StatusOr<v1::Robot> GetRobot(const std::string& robot_id) {
    v1::GetRobotRequest request;
    request.set_robot_id(robot_id);
    return Call(*robots_, &v1::RobotService::Stub::GetRobot, request);
  }
  Status DeleteRobot(const std::string& robot_id) {
    v1::DeleteRobotRequest request;
    request.set_robot_id(robot_id);
    return Call(*robots_, &v1::RobotService::Stub::DeleteRobot, request).status();
  }
  StatusOr<v1::Scene> CreateScene(const v1::Scene& scene) {
    v1::CreateSceneRequest request;
    *request.mutable_scene() = scene;
    return Call(*scenes_, &v1::SceneService::Stub::CreateScene, request);
  }
  StatusOr<v1::Scene> GetScene(const std::string& scene_id) {
    v1::GetSceneRequest request;
    request.set_scene_id(scene_id);
    return Call(*scenes_, &v1::SceneService::Stub::GetScene, request);
  }
  StatusOr<v1::Scene> UpdateScene(const v1::UpdateSceneRequest& request) {
    return Call(*scenes_, &v1::SceneService::Stub::UpdateScene, request);
  }
  Status DeleteScene(const std::string& scene_id) {
    v1::DeleteSceneRequest request;
    request.set_scene_id(scene_id);
    return Call(*scenes_, &v1::SceneService::Stub::DeleteScene, request).status();
  }

 private:
  template <typename Stub, typename Request, typename Response>
  StatusOr<Response> Call(Stub& stub,
                          grpc::Status (Stub::*method)(grpc::ClientContext*, const Request&,
                                                       Response*),
                          const Request& request) {
    grpc::ClientContext context;
    context.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(60));
    if (!token_.empty()) context.AddMetadata("authorization", "Bearer " + token_);
    Response response;
    TRAJOPT_RETURN_IF_ERROR(client::FromGrpc((stub.*method)(&context, request, &response)));
    return response;
  }

  std::shared_ptr<grpc::Channel> channel_;
  std::unique_ptr<v1::RobotService::Stub> robots_;
  std::unique_ptr<v1::SceneService::Stub> scenes_;
  std::string token_;
};

// The demo arm with a comment of its own: another robot id, the same load.
v1::RegisterRobotRequest DemoVariant(int n) {
  static const v1::RegisterRobotRequest demo =
      client::RobotRequestFromFiles(Demo().urdf, Demo().srdf).value();
  v1::RegisterRobotRequest request = demo;
  request.set_urdf(request.urdf() + fmt::format("\n<!-- variant {} -->\n", n));
  return request;
}

// One to three spheres and boxes away from the arm, in the world frame or
// in `frame_robot`'s.
void RandomObjects(std::mt19937& rng, google::protobuf::RepeatedPtrField<v1::SceneObject>* out) {
  std::uniform_int_distribution<int> count(1, 3);
  std::uniform_real_distribution<double> coordinate(2.0, 4.0), size(0.05, 0.3);
  const int n = count(rng);
  for (int i = 0; i < n; ++i) {
    v1::SceneObject* object = out->Add();
    object->set_id(fmt::format("object-{}", i));
    v1::Vector3* p = object->mutable_pose()->mutable_position_m();
    p->set_x(coordinate(rng));
    p->set_y(coordinate(rng));
    p->set_z(coordinate(rng));
    object->mutable_pose()->mutable_orientation()->set_w(1.0);
    if (i % 2 == 0) {
      object->mutable_sphere()->set_radius_m(size(rng));
    } else {
      v1::Vector3* box = object->mutable_box()->mutable_size_m();
      box->set_x(size(rng));
      box->set_y(size(rng));
      box->set_z(size(rng));
    }
  }
}

// `n` of RandomObjects' objects, with ids of their own.
void Objects(std::mt19937& rng, int n, google::protobuf::RepeatedPtrField<v1::SceneObject>* out) {
  out->Clear();
  while (out->size() < n) RandomObjects(rng, out);
  out->DeleteSubrange(n, out->size() - n);
  for (int i = 0; i < n; ++i) out->Mutable(i)->set_id(fmt::format("object-{}", i));
}

bool Same(const google::protobuf::Message& a, const google::protobuf::Message& b) {
  return MessageDifferencer::Equals(a, b);
}

// What a scene holds: id, version, frame and objects (not what an answer
// adds about them, such as a count).
bool Same(const v1::Scene& a, const v1::Scene& b) {
  return a.scene_id() == b.scene_id() && a.version() == b.version() && Same(a.frame(), b.frame()) &&
         a.objects_size() == b.objects_size() &&
         std::equal(a.objects().begin(), a.objects().end(), b.objects().begin(),
                    [](const v1::SceneObject& x, const v1::SceneObject& y) { return Same(x, y); });
}

// What the server answers when it died under a call (or before it).
bool Interrupted(const Status& status) {
  return (status.code() == absl::StatusCode::kUnavailable &&
          ReasonOf(status) != "DURABLE_WRITE_FAILED") ||
         status.code() == absl::StatusCode::kCancelled;
}

// The robots and scenes of one client thread, ids of its own: what the
// server acknowledged, and the change it was making when the server died.
struct Shard {
  int index = 0;
  std::string anchor;                       // a robot never deleted, the frame of half the scenes
  std::map<std::string, v1::Robot> robots;  // acknowledged, anchor included
  std::map<std::string, v1::Scene> scenes;
  std::set<std::string> deleted_robots, deleted_scenes;  // or never created
  int robots_made = 0, scenes_made = 0;

  enum class Change { kNone, kRegister, kDeleteRobot, kCreate, kUpdate, kDelete };
  Change pending = Change::kNone;
  v1::RegisterRobotRequest pending_robot;
  std::string pending_id;
  v1::Scene before, after;  // of the scene the pending change is about

  std::vector<double> ack_ms;  // every acknowledged change's round trip
  std::string failure;         // an answer that is not an interruption
};

// Changes `shard` on `address` until a call is interrupted, counting the
// acknowledged changes in `acks`.
void Burst(Shard* shard, const std::string& address, unsigned seed, std::atomic<int>* acks) {
  Api api(address);
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> uniform(0.0, 1.0);
  for (;;) {
    std::vector<std::string> deletable;
    for (const auto& [id, robot] : shard->robots) {
      if (id != shard->anchor) deletable.push_back(id);
    }
    std::vector<std::string> scenes;
    for (const auto& [id, scene] : shard->scenes) scenes.push_back(id);
    const auto pick = [&rng](const std::vector<std::string>& ids) {
      return ids[std::uniform_int_distribution<size_t>(0, ids.size() - 1)(rng)];
    };
    const double u = uniform(rng);
    const auto start = Clock::now();
    Status status;
    if ((u < 0.1 && deletable.size() < 3) || deletable.empty()) {
      shard->pending = Shard::Change::kRegister;
      shard->pending_robot = DemoVariant(1000 * shard->index + ++shard->robots_made);
      auto registered = api.RegisterRobot(shard->pending_robot);
      status = registered.status();
      if (registered.ok()) {
        if (registered->already_registered()) shard->failure = "a new variant was registered";
        shard->robots[registered->robot().robot_id()] = registered->robot();
      }
    } else if (u < 0.2) {
      shard->pending = Shard::Change::kDeleteRobot;
      shard->pending_id = pick(deletable);
      status = api.DeleteRobot(shard->pending_id);
      if (status.ok()) {
        shard->robots.erase(shard->pending_id);
        shard->deleted_robots.insert(shard->pending_id);
      }
    } else if (u < 0.55 || scenes.empty() || (u < 0.85 && scenes.size() < 3)) {
      shard->pending = Shard::Change::kCreate;
      v1::Scene& scene = shard->after;
      scene.Clear();
      scene.set_scene_id(fmt::format("shard-{}-scene-{}", shard->index, ++shard->scenes_made));
      scene.set_version(1);
      if (shard->scenes_made % 2 == 0) scene.mutable_frame()->set_robot_id(shard->anchor);
      RandomObjects(rng, scene.mutable_objects());
      shard->pending_id = scene.scene_id();
      auto created = api.CreateScene(scene);
      status = created.status();
      if (created.ok()) {
        if (!Same(*created, scene))
          shard->failure = "CreateScene answered " + created->DebugString();
        shard->scenes[scene.scene_id()] = *created;
      }
    } else if (u < 0.85 && scenes.size() < 10) {
      shard->pending = Shard::Change::kUpdate;
      shard->pending_id = pick(scenes);
      shard->before = shard->scenes[shard->pending_id];
      v1::UpdateSceneRequest request;
      request.set_scene_id(shard->pending_id);
      request.set_expected_version(shard->before.version());
      *request.mutable_frame() = shard->before.frame();
      RandomObjects(rng, request.mutable_objects());
      shard->after = shard->before;
      shard->after.set_version(shard->before.version() + 1);
      *shard->after.mutable_objects() = request.objects();
      auto updated = api.UpdateScene(request);
      status = updated.status();
      if (updated.ok()) {
        if (!Same(*updated, shard->after))
          shard->failure = "UpdateScene answered " + updated->DebugString();
        shard->scenes[shard->pending_id] = *updated;
      }
    } else {
      shard->pending = Shard::Change::kDelete;
      shard->pending_id = pick(scenes);
      shard->before = shard->scenes[shard->pending_id];
      status = api.DeleteScene(shard->pending_id);
      if (status.ok()) {
        shard->scenes.erase(shard->pending_id);
        shard->deleted_scenes.insert(shard->pending_id);
      }
    }
    if (!status.ok()) {
      if (!Interrupted(status)) shard->failure = fmt::format("{}", status.ToString());
      return;
    }
    shard->pending = Shard::Change::kNone;
    shard->ack_ms.push_back(
        std::chrono::duration<double, std::milli>(Clock::now() - start).count());
    ++*acks;
  }
}

// After a restart: the change in flight when the server died either landed
// whole or not at all. The shard then holds what the server holds.
void ResolvePending(Shard* shard, Api& api) {
  const std::string& id = shard->pending_id;
  switch (shard->pending) {
    case Shard::Change::kNone:
      return;
    case Shard::Change::kRegister: {
      // Registering it again says whether it had landed.
      auto registered = api.RegisterRobot(shard->pending_robot);
      ASSERT_TRUE(registered.ok()) << registered.status();
      shard->robots[registered->robot().robot_id()] = registered->robot();
      break;
    }
    case Shard::Change::kDeleteRobot: {
      auto robot = api.GetRobot(id);
      if (robot.ok()) {
        EXPECT_TRUE(Same(*robot, shard->robots[id])) << robot->DebugString();
      } else {
        EXPECT_EQ(ReasonOf(robot.status()), "UNKNOWN_ROBOT") << robot.status();
        shard->robots.erase(id);
        shard->deleted_robots.insert(id);
      }
      break;
    }
    case Shard::Change::kCreate:
    case Shard::Change::kUpdate:
    case Shard::Change::kDelete: {
      auto scene = api.GetScene(id);
      if (!scene.ok()) {
        EXPECT_NE(shard->pending, Shard::Change::kUpdate) << "an update lost scene " << id;
        EXPECT_EQ(ReasonOf(scene.status()), "UNKNOWN_SCENE") << scene.status();
        shard->scenes.erase(id);
        shard->deleted_scenes.insert(id);
        break;
      }
      const bool is_before =
          shard->pending != Shard::Change::kCreate && Same(*scene, shard->before);
      const bool is_after = shard->pending != Shard::Change::kDelete && Same(*scene, shard->after);
      EXPECT_TRUE(is_before || is_after)
          << "scene " << id << " is half of a change: " << scene->DebugString();
      shard->scenes[id] = *scene;
      shard->deleted_scenes.erase(id);
      break;
    }
  }
  shard->pending = Shard::Change::kNone;
}

// Every acknowledged robot and scene of the shard is there as acknowledged;
// every deleted one is not.
void ExpectHeld(const Shard& shard, Api& api) {
  for (const auto& [id, robot] : shard.robots) {
    auto held = api.GetRobot(id);
    ASSERT_TRUE(held.ok()) << "acknowledged robot " << id << ": " << held.status();
    EXPECT_TRUE(Same(*held, robot)) << held->DebugString();
  }
  for (const std::string& id : shard.deleted_robots) {
    EXPECT_EQ(ReasonOf(api.GetRobot(id).status()), "UNKNOWN_ROBOT") << "deleted robot " << id;
  }
  for (const auto& [id, scene] : shard.scenes) {
    auto held = api.GetScene(id);
    ASSERT_TRUE(held.ok()) << "acknowledged scene " << id << ": " << held.status();
    EXPECT_TRUE(Same(*held, scene)) << "scene " << id << " is " << held->DebugString()
                                    << "acknowledged as " << scene.DebugString();
  }
  for (const std::string& id : shard.deleted_scenes) {
    EXPECT_EQ(ReasonOf(api.GetScene(id).status()), "UNKNOWN_SCENE") << "deleted scene " << id;
  }
}

int FilesIn(const fs::path& folder, std::string_view prefix = "") {
  int n = 0;
  for (const auto& entry : fs::directory_iterator(folder)) {
    n += entry.path().filename().string().starts_with(prefix) ? 1 : 0;
  }
  return n;
}

// The value of `key` in the first log line of `event` (text format,
// key=value), or "".
std::string LogField(const std::string& logs, const std::string& event, const std::string& key) {
  std::istringstream lines(logs);
  std::string line;
  while (std::getline(lines, line)) {
    if (line.find(event) == std::string::npos) continue;
    const size_t at = line.find(" " + key + "=");
    if (at == std::string::npos) return "";
    const size_t from = at + key.size() + 2;
    return line.substr(from, line.find(' ', from) - from);
  }
  return "";
}

double Median(std::vector<double> values) {
  if (values.empty()) return 0;
  std::sort(values.begin(), values.end());
  return values[values.size() / 2];
}

class DurabilityTest : public ::testing::Test {
 protected:
  void SetUp() override {
    std::string pattern = ::testing::TempDir() + "/trajopt-durability-XXXXXX";
    ASSERT_NE(mkdtemp(pattern.data()), nullptr);
    root_ = pattern;
    data_ = root_ / "data";
    fs::create_directories(root_ / "no-models");
  }
  void TearDown() override {
    if (HasFailure() && server_ != nullptr) std::cerr << "server log:\n" << server_->logs();
    server_.reset();
    fs::remove_all(root_);
  }
  // A server on the data dir, --model-dir an empty folder: every robot it
  // holds was registered over the wire.
  void Start(std::vector<std::string> flags = {}) {
    flags.push_back("--data-dir=" + data_.string());
    flags.push_back("--model-dir=" + (root_ / "no-models").string());
    server_ = std::make_unique<ServerProcess>(flags);
    ASSERT_TRUE(server_->ready()) << server_->logs();
  }
  void Kill() {
    EXPECT_EQ(server_->SignalAndWait(SIGKILL, std::chrono::seconds(10)), 128 + SIGKILL);
  }
  double Gauge(const std::string& name) const {
    return MetricValue(HttpGet(server_->metrics_port(), "/metrics"), name);
  }

  fs::path root_, data_;
  std::unique_ptr<ServerProcess> server_;
};

TEST_F(DurabilityTest, EveryAcknowledgedChangeSurvivesSigkillAtRandomMoments) {
  constexpr int kRounds = 50;
  constexpr int kShards = 3;
  ASSERT_NO_FATAL_FAILURE(Start());
  std::vector<Shard> shards(kShards);
  {
    Api api(server_->address());
    for (int s = 0; s < kShards; ++s) {
      shards[s].index = s;
      auto anchor = api.RegisterRobot(DemoVariant(1000 * s));
      ASSERT_TRUE(anchor.ok()) << anchor.status();
      shards[s].anchor = anchor->robot().robot_id();
      shards[s].robots[shards[s].anchor] = anchor->robot();
    }
  }
  std::mt19937 rng(20261222);
  std::vector<double> restore_ms, restart_ms;
  int interrupted = 0, most_robots = 0, most_scenes = 0;
  for (int round = 0; round < kRounds; ++round) {
    SCOPED_TRACE(fmt::format("round {}", round));
    std::vector<std::thread> threads;
    std::atomic<int> acks{0};
    for (Shard& shard : shards) {
      threads.emplace_back(Burst, &shard, server_->address(), static_cast<unsigned>(rng()), &acks);
    }
    // After a random number of acknowledged changes (however fast this
    // machine is today), at a random moment of the ones in flight.
    const int kill_after = std::uniform_int_distribution<int>(0, 8)(rng);
    const auto give_up = Clock::now() + std::chrono::seconds(20);
    while (acks < kill_after && Clock::now() < give_up) {
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
    }
    std::this_thread::sleep_for(
        std::chrono::microseconds(std::uniform_int_distribution<int>(0, 30'000)(rng)));
    Kill();
    for (std::thread& thread : threads) thread.join();
    for (const Shard& shard : shards) {
      ASSERT_EQ(shard.failure, "") << "shard " << shard.index;
      interrupted += shard.pending != Shard::Change::kNone ? 1 : 0;
    }

    const auto restart = Clock::now();
    ASSERT_NO_FATAL_FAILURE(Start());
    restart_ms.push_back(std::chrono::duration<double, std::milli>(Clock::now() - restart).count());
    const std::string logs = server_->logs();
    EXPECT_THAT(logs, Not(HasSubstr("data_file_skipped")));
    EXPECT_THAT(logs, Not(HasSubstr("not_restored")));
    restore_ms.push_back(std::stod(LogField(logs, "data_dir_restored", "ms")));
    Api api(server_->address());
    int robots = 0, scenes = 0;
    for (Shard& shard : shards) {
      ASSERT_NO_FATAL_FAILURE(ResolvePending(&shard, api));
      ASSERT_NO_FATAL_FAILURE(ExpectHeld(shard, api));
      robots += static_cast<int>(shard.robots.size());
      scenes += static_cast<int>(shard.scenes.size());
    }
    // Nothing else loaded, and one file each: no temporary file is left.
    EXPECT_EQ(Gauge("trajopt_robots_loaded"), static_cast<double>(robots));
    EXPECT_EQ(Gauge("trajopt_scenes_loaded"), static_cast<double>(scenes));
    EXPECT_EQ(FilesIn(data_ / "robots"), robots);
    EXPECT_EQ(FilesIn(data_ / "scenes"), scenes);
    most_robots = std::max(most_robots, robots);
    most_scenes = std::max(most_scenes, scenes);
    if (HasFailure()) return;
  }
  std::vector<double> ack_ms;
  int acknowledged = 0;
  for (const Shard& shard : shards) {
    ack_ms.insert(ack_ms.end(), shard.ack_ms.begin(), shard.ack_ms.end());
    acknowledged += static_cast<int>(shard.ack_ms.size());
  }
  std::cout << fmt::format(
      "{} rounds: {} acknowledged changes (median round trip {:.1f} ms), {} in flight at a "
      "SIGKILL; up to {} robots and {} scenes restored, median restore {:.0f} ms, median "
      "restart to SERVING {:.0f} ms\n",
      kRounds, acknowledged, Median(ack_ms), interrupted, most_robots, most_scenes,
      Median(restore_ms), Median(restart_ms));
}

// The file of the scene whose id is `scene_id` (its bytes name it).
fs::path FileHolding(const fs::path& folder, const std::string& scene_id) {
  for (const auto& entry : fs::directory_iterator(folder)) {
    std::ifstream file(entry.path(), std::ios::binary);
    const std::string bytes((std::istreambuf_iterator<char>(file)), {});
    if (bytes.find(scene_id) != std::string::npos) return entry.path();
  }
  return {};
}

TEST_F(DurabilityTest, DamagedFilesAreLoggedAndSkippedAndTheServerStillStarts) {
  ASSERT_NO_FATAL_FAILURE(Start());
  std::mt19937 rng(7);
  std::map<std::string, v1::Scene> created;
  {
    Api api(server_->address());
    ASSERT_TRUE(api.RegisterRobot(DemoVariant(1)).ok());
    for (const std::string id :
         {"scene-intact", "scene-flipped", "scene-truncated", "scene-copy"}) {
      v1::Scene scene;
      scene.set_scene_id(id);
      RandomObjects(rng, scene.mutable_objects());
      auto stored = api.CreateScene(scene);
      ASSERT_TRUE(stored.ok()) << stored.status();
      created[id] = *stored;
    }
  }
  Kill();
  const fs::path scenes = data_ / "scenes";
  const fs::path flipped = FileHolding(scenes, "scene-flipped");
  const fs::path truncated = FileHolding(scenes, "scene-truncated");
  const fs::path copy = FileHolding(scenes, "scene-copy");
  ASSERT_FALSE(flipped.empty() || truncated.empty() || copy.empty());
  {
    std::fstream file(flipped, std::ios::in | std::ios::out | std::ios::binary);
    file.seekg(static_cast<std::streamoff>(fs::file_size(flipped) / 2));
    const char byte = static_cast<char>(file.get());
    file.seekp(static_cast<std::streamoff>(fs::file_size(flipped) / 2));
    file.put(static_cast<char>(byte ^ 0x10));
  }
  fs::resize_file(truncated, fs::file_size(truncated) / 2);
  // A record under another record's name, and what a crash mid-write leaves.
  const fs::path misplaced = scenes / (std::string(64, 'a') + ".rec");
  fs::rename(copy, misplaced);
  std::ofstream(scenes / "tmp-9-leftover.rec") << "half a record";

  ASSERT_NO_FATAL_FAILURE(Start());
  const std::string logs = server_->logs();
  const auto skipped = [](const fs::path& file, const std::string& why) {
    return fmt::format("data_file_skipped file={} why=\"{}", file.string(), why);
  };
  EXPECT_THAT(logs, HasSubstr(skipped(flipped, "checksum mismatch")));
  EXPECT_THAT(logs, HasSubstr(skipped(truncated, "truncated")));
  EXPECT_THAT(logs, HasSubstr(skipped(misplaced, "holds tenant '' id 'scene-copy'")));
  EXPECT_THAT(logs,
              HasSubstr("data_temp_file_removed file=" + (scenes / "tmp-9-leftover.rec").string()));
  EXPECT_FALSE(fs::exists(scenes / "tmp-9-leftover.rec"));
  EXPECT_TRUE(fs::exists(flipped)) << "left for whoever looks into it";
  Api api(server_->address());
  auto intact = api.GetScene("scene-intact");
  ASSERT_TRUE(intact.ok()) << intact.status();
  EXPECT_TRUE(Same(*intact, created["scene-intact"]));
  for (const std::string id : {"scene-flipped", "scene-truncated", "scene-copy"}) {
    EXPECT_EQ(ReasonOf(api.GetScene(id).status()), "UNKNOWN_SCENE") << id;
  }
  EXPECT_EQ(Gauge("trajopt_robots_loaded"), 1);
  EXPECT_EQ(Gauge("trajopt_scenes_loaded"), 1);
  // A damaged scene's id can be used again; its new file replaces the bad one.
  ASSERT_TRUE(api.CreateScene(created["scene-flipped"]).ok());
  Kill();
  ASSERT_NO_FATAL_FAILURE(Start());
  EXPECT_TRUE(Api(server_->address()).GetScene("scene-flipped").ok());
  EXPECT_THAT(server_->logs(), Not(HasSubstr(flipped.string())));
}

// `printf %s TOKEN | sha256sum`, as --tokens holds it.
std::string TokenHash(const std::string& token) {
  auto [code, output] = RunCommand(fmt::format("printf %s '{}' | sha256sum", token));
  EXPECT_EQ(code, 0) << output;
  return output.substr(0, 64);
}

TEST_F(DurabilityTest, TenantsGetBackTheirOwnRobotsScenesAndCellsAndTheirQuotasCountThem) {
  const std::string kAlice = "alice-token-5e0b", kBob = "bob-token-91c4";
  std::ofstream(root_ / "tokens") << "alice " << TokenHash(kAlice) << "\nbob " << TokenHash(kBob)
                                  << "\n";
  const std::vector<std::string> flags = {"--tokens=" + (root_ / "tokens").string(),
                                          // Four objects hold some 10 KB.
                                          "--tenant-max-scene-bytes=15000"};
  ASSERT_NO_FATAL_FAILURE(Start(flags));
  client::ClientOptions options;
  options.addresses = {server_->address()};
  options.token = kAlice;
  const v1::RegisterRobotRequest arm = DemoVariant(0);
  std::string robot_id;
  v1::Scene alice_scene, bob_scene;
  v1::Cell cell;
  double robot_bytes = 0, scene_bytes = 0;
  {
    Api alice(server_->address(), kAlice), bob(server_->address(), kBob);
    auto registered = alice.RegisterRobot(arm);
    ASSERT_TRUE(registered.ok()) << registered.status();
    robot_id = registered->robot().robot_id();
    ASSERT_TRUE(bob.RegisterRobot(arm).ok());  // bob's own copy
    std::mt19937 rng(3);
    v1::Scene scene;
    scene.set_scene_id("workbench");
    Objects(rng, 4, scene.mutable_objects());
    alice_scene = alice.CreateScene(scene).value();
    Objects(rng, 4, scene.mutable_objects());
    bob_scene = bob.CreateScene(scene).value();
    EXPECT_FALSE(Same(alice_scene, bob_scene));

    auto cells = client::Client::Connect(options).value();
    v1::Cell wire;
    wire.set_cell_id("cell-1");
    v1::CellRobot* robot = wire.add_robots();
    robot->set_name("arm");
    robot->set_robot_id(robot_id);
    ASSERT_TRUE(cells->CreateCell(wire).ok());
    v1::PlanInCellRequest task;
    task.set_cell_id("cell-1");
    task.set_robot("arm");
    task.set_commit(true);
    task.mutable_plan()->set_group("arm");
    v1::JointState* goal = task.mutable_plan()->mutable_goal()->mutable_joint()->mutable_state();
    for (int k = 1; k <= 7; ++k) {
      goal->add_joint_names(fmt::format("joint_{}", k));
      goal->add_positions(k == 1 ? 0.5 : 0.0);
    }
    auto planned = cells->PlanInCell(task);
    ASSERT_TRUE(planned.ok()) << planned.status();
    ASSERT_EQ(planned->committed_revision(), 2);
    cell = *cells->GetCell("cell-1");
    robot_bytes = Gauge("trajopt_robot_bytes");
    scene_bytes = Gauge("trajopt_scene_bytes");
  }
  Kill();
  ASSERT_NO_FATAL_FAILURE(Start(flags));
  EXPECT_EQ(LogField(server_->logs(), "data_dir_restored", "cells"), "1");
  Api alice(server_->address(), kAlice), bob(server_->address(), kBob);
  EXPECT_TRUE(Same(alice.GetScene("workbench").value(), alice_scene));
  EXPECT_TRUE(Same(bob.GetScene("workbench").value(), bob_scene));
  EXPECT_TRUE(alice.GetRobot(robot_id).ok());
  EXPECT_TRUE(bob.GetRobot(robot_id).ok());
  options.addresses = {server_->address()};
  auto cells = client::Client::Connect(options).value();
  auto restored = cells->GetCell("cell-1");
  ASSERT_TRUE(restored.ok()) << restored.status();
  EXPECT_TRUE(Same(*restored, cell)) << restored->DebugString();
  options.token = kBob;
  EXPECT_EQ(ReasonOf(client::Client::Connect(options).value()->GetCell("cell-1").status()),
            "UNKNOWN_CELL");
  // The quotas hold what was restored: bob's budget is as full as before,
  // too full for a second scene of four objects.
  EXPECT_EQ(Gauge("trajopt_robot_bytes"), robot_bytes);
  EXPECT_EQ(Gauge("trajopt_scene_bytes"), scene_bytes);
  v1::Scene second;
  second.set_scene_id("second");
  std::mt19937 rng(5);
  Objects(rng, 4, second.mutable_objects());
  EXPECT_EQ(ReasonOf(bob.CreateScene(second).status()), "TENANT_STORAGE_FULL");

  // A delete is durable too, and only for the tenant that made it.
  ASSERT_TRUE(bob.DeleteRobot(robot_id).ok());
  ASSERT_TRUE(bob.DeleteScene("workbench").ok());
  Kill();
  ASSERT_NO_FATAL_FAILURE(Start(flags));
  Api alice_again(server_->address(), kAlice), bob_again(server_->address(), kBob);
  EXPECT_EQ(ReasonOf(bob_again.GetRobot(robot_id).status()), "UNKNOWN_ROBOT");
  EXPECT_EQ(ReasonOf(bob_again.GetScene("workbench").status()), "UNKNOWN_SCENE");
  EXPECT_TRUE(alice_again.GetRobot(robot_id).ok());
  EXPECT_TRUE(Same(alice_again.GetScene("workbench").value(), alice_scene));
}

TEST_F(DurabilityTest, AFolderTheServerCannotUseStopsTheStartNamingIt) {
  std::ofstream(root_ / "a-file") << "not a folder";
  const auto failed_start = [](const std::string& dir) {
    return RunCommand(
        fmt::format("{}/trajopt-server --listen=127.0.0.1:0 --metrics-listen=off "
                    "--data-dir='{}'",
                    BinDir(), dir));
  };
  for (const fs::path& dir : {root_ / "a-file", root_ / "a-file" / "data"}) {
    auto [code, output] = failed_start(dir.string());
    EXPECT_EQ(code, 1) << output;
    EXPECT_THAT(output, HasSubstr("[DATA_DIR_UNUSABLE]"));
    EXPECT_THAT(output, HasSubstr(dir.string()));
    EXPECT_THAT(output, Not(HasSubstr("listening")));
  }
  // One server per folder: a second one would interleave its writes.
  ASSERT_NO_FATAL_FAILURE(Start());
  auto [code, output] = failed_start(data_.string());
  EXPECT_EQ(code, 1) << output;
  EXPECT_THAT(output, HasSubstr("in use by another trajopt-server"));
}

}  // namespace
}  // namespace trajopt::testing
