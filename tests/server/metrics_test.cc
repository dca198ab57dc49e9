// /metrics checked by the Prometheus tools themselves: promtool lints the
// exposition, and a real Prometheus server scrapes it.

#include <signal.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <limits>
#include <sstream>
#include <thread>
#include <vector>

#include <fmt/format.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "client/client.h"
#include "tests/server/server_process.h"
#include "tests/support/child_process.h"

namespace trajopt::testing {
namespace {

std::string UrlEncode(const std::string& text) {
  std::string out;
  for (unsigned char c : text) {
    if (std::isalnum(c) || c == '_' || c == '-' || c == '.') {
      out += static_cast<char>(c);
    } else {
      out += fmt::format("%{:02X}", c);
    }
  }
  return out;
}

// promtool's verdict on an exposition: (exit status, its output).
std::pair<int, std::string> Promtool(const std::string& metrics) {
  const std::string path = ::testing::TempDir() + "/trajopt-metrics-" + std::to_string(getpid());
  std::ofstream(path) << metrics;
  auto verdict = RunCommand("promtool check metrics < " + path);
  std::filesystem::remove(path);
  return verdict;
}

class MetricsTest : public ::testing::Test {
 protected:
  void SetUp() override {
    server_ = std::make_unique<ServerProcess>(std::vector<std::string>{"--workers=1"});
    ASSERT_TRUE(server_->ready()) << server_->logs();
    client_ = server_->Connect();
  }
  std::unique_ptr<ServerProcess> server_;
  std::unique_ptr<client::Client> client_;
};

TEST_F(MetricsTest, PromtoolAcceptsTheExpositionWithEveryFamily) {
  ASSERT_TRUE(client_->Health().ok());
  auto robot = client_->GetRobot("sha256:unknown");
  ASSERT_FALSE(robot.ok());
  const std::string metrics = HttpGet(server_->metrics_port(), "/metrics");
  ASSERT_FALSE(metrics.empty());
  for (const char* family : {"trajopt_requests_total{method=\"GetRobot\",code=\"NOT_FOUND\"} 1",
                             "# TYPE trajopt_plan_duration_seconds histogram",
                             "trajopt_plan_duration_seconds_bucket{le=\"+Inf\"} 0",
                             "# TYPE trajopt_collision_queries_total counter",
                             "trajopt_collision_queries_total 0",
                             "# TYPE trajopt_sco_iterations histogram",
                             "# TYPE trajopt_plans_total counter",
                             "# TYPE trajopt_queue_wait_seconds histogram",
                             "trajopt_queue_wait_seconds_count 0",
                             "# TYPE trajopt_scene_preparation_seconds histogram",
                             "trajopt_scene_preparation_seconds_count{kind=\"stored\"} 0",
                             "trajopt_scene_preparation_seconds_count{kind=\"inline\"} 0",
                             "trajopt_queue_depth 0",
                             "trajopt_busy_workers 0",
                             "trajopt_workers 1",
                             "trajopt_robots_loaded 1",
                             "trajopt_scenes_loaded 0",
                             "trajopt_cells_loaded 0",
                             "trajopt_robot_bytes",
                             "trajopt_scene_bytes 0",
                             "process_resident_memory_bytes",
                             "process_cpu_seconds_total",
                             "process_start_time_seconds"}) {
    EXPECT_NE(metrics.find(family), std::string::npos) << family << "\n" << metrics;
  }
  auto [code, output] = Promtool(metrics);
  EXPECT_EQ(code, 0) << output;
}

// The demo plan bends the arm around the shelf, so the optimizer's Bullet
// checker computes contact pairs at every iteration.
TEST_F(MetricsTest, APlanWithCollisionCountsItsNarrowphaseQueriesAndPromtoolStillAccepts) {
  const v1::PlanRequest request = RegisterDemo(*client_).request;
  ASSERT_FALSE(HasFailure());
  auto response = client_->Plan(request);
  ASSERT_TRUE(response.ok()) << response.status() << "\n" << server_->logs();
  EXPECT_TRUE(response->result().collision_free()) << response->result().message();
  const std::string metrics = HttpGet(server_->metrics_port(), "/metrics");
  EXPECT_EQ(MetricValue(metrics, "trajopt_plan_duration_seconds_count"), 1) << metrics;
  EXPECT_GT(MetricValue(metrics, "trajopt_collision_queries_total"), 0) << metrics;
  auto [code, output] = Promtool(metrics);
  EXPECT_EQ(code, 0) << output;
}

// A Prometheus server with a generated config scrapes the service every
// second; the test asks its HTTP API (bounded waits).
TEST_F(MetricsTest, PrometheusScrapesTheTargetAsUpAndSeesTheRequestCounterMove) {
  const std::string dir = ::testing::TempDir() + "/trajopt-prometheus-" + std::to_string(getpid());
  std::filesystem::create_directories(dir + "/data");
  std::ofstream(dir + "/prometheus.yml")
      << "global:\n  scrape_interval: 1s\n  evaluation_interval: 1s\n"
      << "scrape_configs:\n  - job_name: trajopt\n    static_configs:\n      - targets: "
         "['127.0.0.1:"
      << server_->metrics_port() << "']\n";
  const int port = FreePort();
  const std::string log = dir + "/prometheus.log";
  const std::vector<std::string> args = {"/usr/bin/prometheus",
                                         "--config.file=" + dir + "/prometheus.yml",
                                         "--storage.tsdb.path=" + dir + "/data",
                                         "--web.listen-address=127.0.0.1:" + std::to_string(port)};
  const pid_t prometheus = StartProcess(args, log, /*die_with_caller=*/true);
  // The first sample of `promql`, or NaN while there is none.
  auto query = [&](const std::string& promql) {
    const std::string body = HttpGet(port, "/api/v1/query?query=" + UrlEncode(promql));
    auto json = nlohmann::json::parse(body, nullptr, false);
    if (json.is_discarded() || json["status"] != "success" || json["data"]["result"].empty()) {
      return std::numeric_limits<double>::quiet_NaN();
    }
    return std::stod(json["data"]["result"][0]["value"][1].get<std::string>());
  };
  auto wait_for = [&](const std::function<bool()>& condition) {
    const auto give_up = std::chrono::steady_clock::now() + std::chrono::seconds(60);
    while (std::chrono::steady_clock::now() < give_up) {
      if (condition()) return true;
      std::this_thread::sleep_for(std::chrono::milliseconds(250));
    }
    return false;
  };

  const std::string list = "sum(trajopt_requests_total{method=\"GetRobot\"})";
  ASSERT_FALSE(client_->GetRobot("sha256:unknown").ok());
  EXPECT_TRUE(wait_for([&] { return query("up{job=\"trajopt\"}") == 1; }));
  EXPECT_TRUE(wait_for([&] { return query(list) == 1; }));
  for (int i = 0; i < 3; ++i) ASSERT_FALSE(client_->GetRobot("sha256:unknown").ok());
  EXPECT_TRUE(wait_for([&] { return query(list) == 4; }));

  kill(prometheus, SIGTERM);
  waitpid(prometheus, nullptr, 0);
  if (HasFailure()) {
    std::ifstream file(log);
    std::cerr << "prometheus log:\n" << file.rdbuf();
  }
  std::filesystem::remove_all(dir);
}

// Connections that send nothing (a half-open scanner, a stalled client) used
// to hold every thread of the HTTP server: eight of them shut /metrics out.
TEST_F(MetricsTest, IdleConnectionsDoNotShutAScrapeOut) {
  std::vector<int> idle;
  for (int i = 0; i < 16; ++i) {
    const int fd = socket(AF_INET, SOCK_STREAM, 0);
    ASSERT_GE(fd, 0);
    sockaddr_in address{};
    address.sin_family = AF_INET;
    address.sin_port = htons(static_cast<uint16_t>(server_->metrics_port()));
    address.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    ASSERT_EQ(connect(fd, reinterpret_cast<sockaddr*>(&address), sizeof(address)), 0);
    idle.push_back(fd);
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(200));  // all accepted
  const auto start = std::chrono::steady_clock::now();
  const std::string metrics = HttpGet(server_->metrics_port(), "/metrics");
  EXPECT_NE(metrics.find("trajopt_requests_total"), std::string::npos);
  EXPECT_LT(std::chrono::steady_clock::now() - start, std::chrono::seconds(1));
  for (int fd : idle) close(fd);
}

}  // namespace
}  // namespace trajopt::testing
