// Scale-out over real processes on loopback: three trajopt-server replicas
// behind a real gRPC load balancer (nginx grpc_pass, config generated here)
// and behind the C++ client's own round_robin over their addresses. Each run
// sends 300 small plans from several threads while one replica joins late
// (it never saw the robot and scene: the client re-registers) and another is
// killed with SIGKILL (its running calls fail UNAVAILABLE and are retried on
// the others).

#include <signal.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <filesystem>
#include <fstream>
#include <map>
#include <mutex>
#include <regex>
#include <sstream>
#include <thread>

#include <fmt/format.h>
#include <fmt/ranges.h>
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "client/client.h"
#include "engine/io/moveit_yaml.h"
#include "tests/server/server_process.h"
#include "tests/support/shared_data.h"

namespace trajopt::testing {
namespace {

namespace fs = std::filesystem;
namespace v1 = ::trajopt::v1;
using ::trajopt::client::Client;

constexpr int kPlans = 300;
constexpr int kClientThreads = 8;
constexpr int kPlansBeforeKill = 120;
constexpr int kAttemptsPerPlan = 3;
const char* const kSceneId = "demo-table-shelf";

// A fresh directory under the test temp dir, removed when destroyed.
class TempDir {
 public:
  explicit TempDir(const std::string& name) {
    std::string pattern = ::testing::TempDir() + "/" + name + "-XXXXXX";
    path_ = mkdtemp(pattern.data());
  }
  ~TempDir() { fs::remove_all(path_); }
  const std::string& path() const { return path_; }

 private:
  std::string path_;
};

// The demo arm's robot, scene and a small plan (few waypoints) from its
// request, so that 300 of them take seconds.
struct DemoProblem {
  v1::RegisterRobotRequest robot;
  v1::Scene scene;
  v1::PlanRequest plan;  // robot_id filled in once registered
};

DemoProblem SmallDemoProblem() {
  const DemoFiles demo = Demo();
  DemoProblem problem;
  auto robot = client::RobotRequestFromFiles(demo.urdf, demo.srdf);
  EXPECT_TRUE(robot.ok()) << robot.status();
  problem.robot = *robot;
  auto scene = io::LoadPlanningSceneYaml(demo.scene);
  EXPECT_TRUE(scene.ok()) << scene.status();
  problem.scene.set_scene_id(kSceneId);
  client::ToProto(*scene, problem.scene.mutable_objects());

  auto source = kinematics::RobotSourceFromFiles(demo.urdf, demo.srdf);
  auto model = kinematics::RobotModel::Load(*source);
  auto motion = io::LoadMotionPlanRequestYaml(demo.request);
  auto plan = io::ToPlanRequest(*motion, **model, demo.request);
  EXPECT_TRUE(plan.ok()) << plan.status();
  client::ToProto(*plan, **model, &problem.plan);
  problem.plan.set_num_steps(8);
  problem.plan.set_init_strategy(v1::INIT_STRATEGY_STRAIGHT_LINE);
  problem.plan.mutable_scene()->set_scene_id(kSceneId);
  return problem;
}

// A replica with no robots preloaded (an empty --model-dir) and JSON logs,
// one worker so that calls queue up on it.
std::unique_ptr<ServerProcess> StartReplica(const std::string& empty_model_dir) {
  auto replica = std::make_unique<ServerProcess>(std::vector<std::string>{
      "--workers=1", "--queue-depth=32", "--log-format=json", "--model-dir=" + empty_model_dir});
  EXPECT_TRUE(replica->ready()) << replica->logs();
  return replica;
}

// Registers the robot and creates the scene directly on one replica.
void RegisterDirectly(const ServerProcess& replica, const DemoProblem& problem) {
  auto direct = replica.Connect(std::chrono::seconds(10));
  auto robot = direct->RegisterRobot(problem.robot);
  ASSERT_TRUE(robot.ok()) << robot.status();
  auto scene = direct->CreateScene(problem.scene);
  ASSERT_TRUE(scene.ok() || scene.status().code() == absl::StatusCode::kAlreadyExists)
      << scene.status();
}

// Plan calls a replica logged, by gRPC code (and NOT_FOUND by reason). Read
// from its JSON log lines, which survive a SIGKILL.
struct Served {
  int ok = 0;
  std::map<std::string, int> not_found_by_reason;
};

Served ServedBy(const ServerProcess& replica) {
  Served served;
  std::istringstream lines(replica.logs());
  for (std::string line; std::getline(lines, line);) {
    const auto entry = nlohmann::json::parse(line, nullptr, /*allow_exceptions=*/false);
    if (!entry.is_object() || entry.value("event", "") != "request" ||
        entry.value("method", "") != "Plan") {
      continue;
    }
    const std::string code = entry.value("code", "");
    if (code == "OK") ++served.ok;
    if (code == "NOT_FOUND") ++served.not_found_by_reason[entry.value("reason", "")];
  }
  return served;
}

// Plans running or queued on a replica, from its /metrics.
int Outstanding(const ServerProcess& replica) {
  const std::string metrics = HttpGet(replica.metrics_port(), "/metrics");
  int outstanding = 0;
  static const std::regex gauge(R"((?:^|\n)trajopt_(?:busy_workers|queue_depth) (\d+))");
  for (auto it = std::sregex_iterator(metrics.begin(), metrics.end(), gauge);
       it != std::sregex_iterator(); ++it) {
    outstanding += std::stoi((*it)[1]);
  }
  return outstanding;
}

// nginx with an upstream of the replicas, an HTTP/2 listener on a free
// loopback port, everything (config, logs, temp files) in a temp dir.
class Nginx {
 public:
  explicit Nginx(const std::vector<int>& upstream_ports) : dir_("trajopt-nginx") {
    port_ = FreePort();
    // Workers may run as nobody when the test runs as root.
    chmod(dir_.path().c_str(), 0755);
    fs::create_directories(dir_.path() + "/logs");
    fs::create_directories(dir_.path() + "/tmp");
    WriteConfig(upstream_ports);
    pid_ = fork();
    if (pid_ == 0) {
      const std::string directives = fmt::format(
          "daemon off; pid {0}/nginx.pid; error_log {0}/logs/error.log notice;", dir_.path());
      execl("/usr/sbin/nginx", "nginx", "-p", dir_.path().c_str(), "-c",
            (dir_.path() + "/nginx.conf").c_str(), "-g", directives.c_str(),
            static_cast<char*>(nullptr));
      _exit(127);
    }
  }
  ~Nginx() {
    if (pid_ > 0) {
      kill(pid_, SIGQUIT);  // graceful; SIGKILL if it hangs
      for (int i = 0; i < 100 && waitpid(pid_, nullptr, WNOHANG) == 0; ++i) {
        std::this_thread::sleep_for(std::chrono::milliseconds(20));
      }
      if (waitpid(pid_, nullptr, WNOHANG) == 0) {
        kill(pid_, SIGKILL);
        waitpid(pid_, nullptr, 0);
      }
    }
  }
  Nginx(const Nginx&) = delete;
  Nginx& operator=(const Nginx&) = delete;

  std::string address() const { return fmt::format("127.0.0.1:{}", port_); }

  // True once a call through nginx reaches a SERVING replica (bounded).
  bool WaitUntilServing() const {
    client::ClientOptions options;
    options.addresses = {address()};
    options.timeout = std::chrono::seconds(1);
    for (int i = 0; i < 100; ++i) {
      auto serving = (*Client::Connect(options))->Health();
      if (serving.ok() && *serving) return true;
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
    return false;
  }

  // Scale-out as an operator does it: a new upstream list and SIGHUP. Waits
  // (bounded) until the new worker process runs.
  bool Reload(const std::vector<int>& upstream_ports) {
    const int started = CountInErrorLog("start worker process");
    WriteConfig(upstream_ports);
    kill(pid_, SIGHUP);
    for (int i = 0; i < 200; ++i) {
      if (CountInErrorLog("start worker process") > started) return true;
      std::this_thread::sleep_for(std::chrono::milliseconds(25));
    }
    return false;
  }

  std::string error_log() const {
    std::ifstream file(dir_.path() + "/logs/error.log");
    std::stringstream text;
    text << file.rdbuf();
    return text.str();
  }

 private:
  // deploy/nginx/trajopt-grpc.conf.in with the replicas and port filled in,
  // inside a main config that keeps logs and temp files in the temp dir.
  void WriteConfig(const std::vector<int>& upstream_ports) const {
    std::ifstream file(SourceDir() + "/deploy/nginx/trajopt-grpc.conf.in");
    std::stringstream text;
    text << file.rdbuf();
    std::string site = text.str();
    std::string servers;
    for (int port : upstream_ports) {
      servers += fmt::format("  server 127.0.0.1:{} max_fails=0;\n", port);
    }
    Replace("@UPSTREAM_SERVERS@", servers, &site);
    Replace("@LISTEN@", address(), &site);
    std::ofstream(dir_.path() + "/trajopt-grpc.conf") << site;
    std::ofstream(dir_.path() + "/nginx.conf") << R"(worker_processes 1;
events { worker_connections 1024; }
http {
  client_body_temp_path tmp/body;
  proxy_temp_path tmp/proxy;
  fastcgi_temp_path tmp/fastcgi;
  uwsgi_temp_path tmp/uwsgi;
  scgi_temp_path tmp/scgi;
  log_format grpc '$upstream_addr $status $upstream_trailer_grpc_status';
  access_log logs/access.log grpc;
  include trajopt-grpc.conf;
}
)";
  }

  // Every occurrence (the file's header names the placeholders too).
  static void Replace(const std::string& placeholder, const std::string& value, std::string* text) {
    size_t at = text->find(placeholder);
    ASSERT_NE(at, std::string::npos) << placeholder;
    for (; at != std::string::npos; at = text->find(placeholder, at + value.size())) {
      text->replace(at, placeholder.size(), value);
    }
  }

  int CountInErrorLog(const std::string& text) const {
    const std::string log = error_log();
    int count = 0;
    for (size_t at = log.find(text); at != std::string::npos; at = log.find(text, at + 1)) ++count;
    return count;
  }

  TempDir dir_;
  int port_ = 0;
  pid_t pid_ = -1;
};

// What the client threads saw.
struct LoadResult {
  std::atomic<int> ok{0};
  std::atomic<int> unavailable{0};  // attempts that failed UNAVAILABLE and were retried
  std::atomic<int> done{0};
  std::mutex mu;
  std::vector<std::string> failures;  // plans that did not succeed in kAttemptsPerPlan
};

// kPlans plans from kClientThreads threads; a plan that fails UNAVAILABLE
// (its replica died) is retried, as callers of the client library do: a plan
// has no side effects.
void RunLoad(Client& client, const v1::PlanRequest& request, LoadResult* result) {
  std::atomic<int> next{0};
  std::vector<std::thread> threads;
  for (int t = 0; t < kClientThreads; ++t) {
    threads.emplace_back([&] {
      while (next.fetch_add(1) < kPlans) {
        Status last;
        for (int attempt = 0; attempt < kAttemptsPerPlan; ++attempt) {
          auto response = client.Plan(request);
          last = response.status();
          if (response.ok()) break;
          if (last.code() != absl::StatusCode::kUnavailable) break;
          ++result->unavailable;
        }
        if (last.ok()) {
          ++result->ok;
        } else {
          std::lock_guard lock(result->mu);
          result->failures.push_back(fmt::format("{} [{}]", last.ToString(), ReasonOf(last)));
        }
        ++result->done;
      }
    });
  }
  for (std::thread& thread : threads) thread.join();
}

class ReplicasTest : public ::testing::Test {
 protected:
  void SetUp() override {
    problem_ = SmallDemoProblem();
    early_.push_back(StartReplica(models_.path()));
    early_.push_back(StartReplica(models_.path()));
    for (const auto& replica : early_) ASSERT_TRUE(replica->ready());
  }

  // The registrations through `client` (so that it remembers them) land on
  // one early replica; the direct ones make sure both have them.
  void RegisterOnEarlyReplicas(Client& client) {
    auto robot = client.RegisterRobot(problem_.robot);
    ASSERT_TRUE(robot.ok()) << robot.status();
    problem_.plan.set_robot_id(robot->robot_id());
    auto scene = client.CreateScene(problem_.scene);
    ASSERT_TRUE(scene.ok()) << scene.status();
    for (const auto& replica : early_) RegisterDirectly(*replica, problem_);
  }

  // Runs the load, SIGKILLs early_[0] once kPlansBeforeKill plans are done
  // and it holds calls, and checks what the client saw and every replica
  // served.
  void RunLoadKillingAnEarlyReplica(Client& client, const ServerProcess& late) {
    LoadResult result;
    std::thread load([&] { RunLoad(client, problem_.plan, &result); });
    const auto give_up = std::chrono::steady_clock::now() + std::chrono::seconds(60);
    while (result.done < kPlansBeforeKill && std::chrono::steady_clock::now() < give_up) {
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
    }
    // Kill it while it holds calls: one running and at least one queued
    // behind it, so that one is still there when SIGKILL lands.
    while (Outstanding(*early_[0]) < 2 && std::chrono::steady_clock::now() < give_up) {
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
    }
    EXPECT_EQ(early_[0]->SignalAndWait(SIGKILL, std::chrono::seconds(5)), 128 + SIGKILL);
    load.join();

    std::lock_guard lock(result.mu);
    EXPECT_EQ(result.ok, kPlans) << fmt::format("{}", fmt::join(result.failures, "\n"));
    EXPECT_TRUE(result.failures.empty());
    // The killed replica's running and queued calls.
    EXPECT_GE(result.unavailable, 1);

    Served killed = ServedBy(*early_[0]);
    Served survivor = ServedBy(*early_[1]);
    Served joined = ServedBy(late);
    RecordProperty("served_killed", killed.ok);
    RecordProperty("served_survivor", survivor.ok);
    RecordProperty("served_late", joined.ok);
    RecordProperty("unavailable_retried", result.unavailable.load());
    RecordProperty("reregistrations", client.reregistrations());
    std::cout << fmt::format(
        "served OK: killed {}, survivor {}, late {}; UNAVAILABLE retried {}; "
        "re-registrations {}; late replica NOT_FOUND {}\n",
        killed.ok, survivor.ok, joined.ok, result.unavailable.load(), client.reregistrations(),
        joined.not_found_by_reason);
    // Every replica served a share; a call the killed replica finished but
    // could not answer was retried, so it may be counted twice.
    EXPECT_GE(killed.ok, 10);
    EXPECT_GE(survivor.ok, kPlans / 5);
    EXPECT_GE(joined.ok, kPlans / 5);
    EXPECT_GE(killed.ok + survivor.ok + joined.ok, kPlans);
    EXPECT_LE(killed.ok + survivor.ok + joined.ok, kPlans + result.unavailable);
    // The late replica never saw the robot: the client re-registered it.
    EXPECT_GE(joined.not_found_by_reason["UNKNOWN_ROBOT"], 1);
    EXPECT_GE(client.reregistrations(), 1);
    // The survivors never needed it.
    EXPECT_TRUE(survivor.not_found_by_reason.empty());
  }

  TempDir models_{"trajopt-empty-models"};
  DemoProblem problem_;
  std::vector<std::unique_ptr<ServerProcess>> early_;
};

TEST_F(ReplicasTest, BehindNginxEveryPlanSucceedsWhileAReplicaJoinsLateAndAnotherIsKilled) {
  Nginx nginx({early_[0]->grpc_port(), early_[1]->grpc_port()});
  ASSERT_TRUE(nginx.WaitUntilServing()) << nginx.error_log();
  client::ClientOptions options;
  options.addresses = {nginx.address()};
  options.timeout = std::chrono::seconds(30);
  auto client = *Client::Connect(options);
  RegisterOnEarlyReplicas(*client);

  auto late = StartReplica(models_.path());
  ASSERT_TRUE(late->ready());
  ASSERT_TRUE(nginx.Reload({early_[0]->grpc_port(), early_[1]->grpc_port(), late->grpc_port()}))
      << nginx.error_log();
  RunLoadKillingAnEarlyReplica(*client, *late);
}

TEST_F(ReplicasTest, ClientRoundRobinEveryPlanSucceedsWhileAReplicaJoinsLateAndAnotherIsKilled) {
  // The client names all three addresses from the start; the late replica is
  // paused (SIGSTOP) until the registrations are done, so round_robin sends
  // them to the two early ones and adds the late one to the rotation only
  // when it resumes and finishes the HTTP/2 handshake.
  auto late = StartReplica(models_.path());
  ASSERT_TRUE(late->ready());
  ASSERT_EQ(kill(late->pid(), SIGSTOP), 0);
  // kill() returns before the process has stopped: on a loaded machine it
  // could still answer the client's HTTP/2 handshake, become READY in
  // round_robin and then hang the registrations. Wait until it is stopped.
  int stop_status = 0;
  ASSERT_EQ(waitpid(late->pid(), &stop_status, WUNTRACED), late->pid());
  ASSERT_TRUE(WIFSTOPPED(stop_status));
  client::ClientOptions options;
  options.addresses = {early_[0]->address(), early_[1]->address(), late->address()};
  options.timeout = std::chrono::seconds(30);
  auto client = *Client::Connect(options);
  RegisterOnEarlyReplicas(*client);
  ASSERT_EQ(kill(late->pid(), SIGCONT), 0);
  RunLoadKillingAnEarlyReplica(*client, *late);
}

}  // namespace
}  // namespace trajopt::testing
