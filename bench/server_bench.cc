// The service's own cost: an in-process trajopt-server on a loopback port
// and the C++ client.
//
//   BM_PlanRoundTripOverhead  wall time of a Plan RPC minus the engine's
//                             total_time (validation, queueing, conversion,
//                             serialization, HTTP/2 over loopback); manual
//                             time, so the reported time is the overhead.
//   BM_PlanThroughput/W       plans per second with W workers and 2W client
//                             threads sending the demo problem.
//   BM_StreamSoak/S           32 concurrent PlanStream clients for S seconds
//                             on 2 workers (queue deep enough for all):
//                             counts errors and the resident-memory change
//                             between the first and the last quarter.

#include <benchmark/benchmark.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <thread>

#include <unistd.h>

#include "client/client.h"
#include "engine/io/moveit_yaml.h"
#include "server/logging.h"
#include "server/server.h"

namespace {

using trajopt::client::Client;
namespace v1 = trajopt::v1;

// The demo robot as installed beside the binaries (bin/../share/trajopt/
// models, copied there when trajopt-server is built).
std::string DemoDir() {
  const auto exe = std::filesystem::read_symlink("/proc/self/exe");
  const auto dir = exe.parent_path().parent_path() / "share/trajopt/models/demo_arm/";
  if (!std::filesystem::is_directory(dir)) {
    std::fprintf(stderr, "server_bench: %s is missing; build trajopt-server first\n", dir.c_str());
    std::exit(2);
  }
  return dir.string();
}

struct Service {
  std::unique_ptr<trajopt::server::Server> server;
  std::unique_ptr<Client> client;
  v1::PlanRequest request;
};

// Starts a server with `workers`, registers the demo robot and scene, and
// returns the demo plan request.
Service StartService(int workers) {
  (void)trajopt::server::ConfigureLogging("warn", trajopt::server::LogFormat::kText);
  trajopt::server::ServerOptions options;
  options.listen = "127.0.0.1:0";
  options.metrics_listen = "";
  options.workers = workers;
  options.queue_depth = 64;
  Service service;
  service.server = *trajopt::server::Server::Start(options);
  trajopt::client::ClientOptions client_options;
  client_options.addresses = {"127.0.0.1:" + std::to_string(service.server->grpc_port())};
  service.client = *Client::Connect(client_options);

  const std::string demo = DemoDir();
  const std::string urdf = demo + "demo_arm.urdf", srdf = demo + "demo_arm.srdf";
  auto robot = *service.client->RegisterRobot(*trajopt::client::RobotRequestFromFiles(urdf, srdf));
  auto scene = *service.client->PushScene(demo + "scene.yaml");
  auto model = *trajopt::kinematics::RobotModel::Load(
      *trajopt::kinematics::RobotSourceFromFiles(urdf, srdf));
  auto motion = *trajopt::io::LoadMotionPlanRequestYaml(demo + "request.yaml");
  auto plan = *trajopt::io::ToPlanRequest(motion, *model, "request.yaml");
  trajopt::client::ToProto(plan, *model, &service.request);
  service.request.set_robot_id(robot.robot_id());
  service.request.mutable_scene()->set_scene_id(scene.scene_id());
  return service;
}

double Seconds(const google::protobuf::Duration& d) { return d.seconds() + d.nanos() * 1e-9; }

void BM_PlanRoundTripOverhead(benchmark::State& state) {
  Service service = StartService(1);
  // The smallest real plan: two waypoints, collision off, one iteration, so
  // that the overhead is not lost in the noise of the solve.
  v1::PlanRequest request = service.request;
  request.set_num_steps(2);
  request.set_init_strategy(v1::INIT_STRATEGY_STRAIGHT_LINE);
  request.mutable_collision()->mutable_enabled()->set_value(false);
  request.mutable_sco()->mutable_max_iterations()->set_value(1);
  std::vector<double> overheads;
  for (auto _ : state) {
    const auto start = std::chrono::steady_clock::now();
    auto response = service.client->Plan(request);
    const std::chrono::duration<double> wall = std::chrono::steady_clock::now() - start;
    if (!response.ok()) {
      state.SkipWithError(std::string(response.status().message()).c_str());
      break;
    }
    const double overhead = wall.count() - Seconds(response->result().timings().total_time());
    overheads.push_back(overhead);
    state.SetIterationTime(overhead);
  }
  if (!overheads.empty()) {
    std::sort(overheads.begin(), overheads.end());
    state.counters["median_overhead_us"] = overheads[overheads.size() / 2] * 1e6;
    state.counters["p95_overhead_us"] = overheads[overheads.size() * 95 / 100] * 1e6;
  }
  service.server->Shutdown();
}
BENCHMARK(BM_PlanRoundTripOverhead)->UseManualTime()->Unit(benchmark::kMicrosecond)->MinTime(3.0);

void BM_PlanThroughput(benchmark::State& state) {
  const int workers = static_cast<int>(state.range(0));
  Service service = StartService(workers);
  const int clients = 2 * workers;
  constexpr int kPlansPerClient = 8;
  int64_t plans = 0;
  for (auto _ : state) {
    std::vector<std::thread> threads;
    std::atomic<int> failures{0};
    for (int c = 0; c < clients; ++c) {
      threads.emplace_back([&] {
        for (int i = 0; i < kPlansPerClient; ++i) {
          if (!service.client->Plan(service.request).ok()) ++failures;
        }
      });
    }
    for (std::thread& t : threads) t.join();
    if (failures > 0) state.SkipWithError("a plan failed");
    plans += clients * kPlansPerClient;
  }
  state.counters["plans_per_s"] =
      benchmark::Counter(static_cast<double>(plans), benchmark::Counter::kIsRate);
  service.server->Shutdown();
}
BENCHMARK(BM_PlanThroughput)
    ->Arg(1)
    ->Arg(2)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime()
    ->Iterations(2);

double ResidentMegabytes() {
  std::ifstream statm("/proc/self/statm");
  double pages = 0, resident = 0;
  statm >> pages >> resident;
  return resident * static_cast<double>(sysconf(_SC_PAGESIZE)) / (1 << 20);
}

void BM_StreamSoak(benchmark::State& state) {
  const auto duration = std::chrono::seconds(state.range(0));
  constexpr int kClients = 32;
  Service service = StartService(2);
  int64_t plans = 0, errors = 0, events = 0;
  double rss_early = 0, rss_late = 0;
  for (auto _ : state) {
    std::atomic<int64_t> done{0}, failed{0}, progress{0};
    const auto start = std::chrono::steady_clock::now();
    const auto stop = start + duration;
    std::vector<std::thread> threads;
    for (int c = 0; c < kClients; ++c) {
      threads.emplace_back([&] {
        while (std::chrono::steady_clock::now() < stop) {
          auto result =
              service.client->PlanStream(service.request, [&](const v1::IterationProgress&) {
                ++progress;
                return true;
              });
          ++(result.ok() ? done : failed);
        }
      });
    }
    std::this_thread::sleep_for(duration / 4);
    rss_early = ResidentMegabytes();
    std::this_thread::sleep_for(duration / 2);
    rss_late = ResidentMegabytes();
    for (std::thread& t : threads) t.join();
    plans += done;
    errors += failed;
    events += progress;
  }
  state.counters["plans"] = static_cast<double>(plans);
  state.counters["errors"] = static_cast<double>(errors);
  state.counters["progress_events"] = static_cast<double>(events);
  state.counters["rss_mb_q1"] = rss_early;
  state.counters["rss_mb_q3"] = rss_late;
  service.server->Shutdown();
}
BENCHMARK(BM_StreamSoak)->Arg(60)->Unit(benchmark::kSecond)->UseRealTime()->Iterations(1);

}  // namespace

BENCHMARK_MAIN();
