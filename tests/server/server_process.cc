#include "tests/server/server_process.h"

#include <arpa/inet.h>
#include <netinet/in.h>
#include <signal.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <limits>
#include <sstream>
#include <thread>

#include <gtest/gtest.h>

#include "engine/io/moveit_yaml.h"
#include "tests/support/child_process.h"
#include "tests/support/shared_data.h"

// Last: httplib.h leaves macros behind that break Eigen headers.
#include <httplib.h>

namespace trajopt::testing {

std::string BinDir() {
  const char* dir = std::getenv("TRAJOPT_BIN_DIR");
  return dir != nullptr ? dir : "";
}

DemoFiles Demo() {
  const std::string dir = SourceDir() + "/models/demo_arm/";
  return {dir + "demo_arm.urdf", dir + "demo_arm.srdf", dir + "scene.yaml", dir + "request.yaml"};
}

ServerProcess::ServerProcess(std::vector<std::string> flags, client::ClientOptions client,
                             const std::string& listen_host)
    : client_(std::move(client)) {
  grpc_port_ = FreePort();
  metrics_port_ = FreePort();
  char log_template[] = "/tmp/trajopt-server-log-XXXXXX";
  close(mkstemp(log_template));
  log_path_ = log_template;

  std::vector<std::string> args = {BinDir() + "/trajopt-server",
                                   "--listen=" + listen_host + ":" + std::to_string(grpc_port_),
                                   "--metrics-listen=127.0.0.1:" + std::to_string(metrics_port_)};
  args.insert(args.end(), flags.begin(), flags.end());
  // Servers may be started from a test's helper threads and outlive them.
  pid_ = StartProcess(args, log_path_, /*die_with_caller=*/false);

  const auto give_up = std::chrono::steady_clock::now() + std::chrono::seconds(30);
  while (std::chrono::steady_clock::now() < give_up) {
    int status = 0;
    if (waitpid(pid_, &status, WNOHANG) == pid_) {
      pid_ = -1;
      return;  // exited during start: ready_ stays false, logs say why
    }
    // A fresh channel each time: one that failed to connect backs off for
    // a second or more before it tries again.
    auto serving = Connect(std::chrono::seconds(1))->Health();
    if (serving.ok() && *serving) {
      ready_ = true;
      return;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
}

ServerProcess::~ServerProcess() {
  if (pid_ > 0) {
    kill(pid_, SIGKILL);
    waitpid(pid_, nullptr, 0);
  }
  std::filesystem::remove(log_path_);
}

std::string ServerProcess::address() const { return "127.0.0.1:" + std::to_string(grpc_port_); }

std::string ServerProcess::logs() const {
  std::ifstream file(log_path_);
  std::stringstream text;
  text << file.rdbuf();
  return text.str();
}

int ServerProcess::SignalAndWait(int signal, std::chrono::milliseconds timeout) {
  if (pid_ <= 0) return -1;
  kill(pid_, signal);
  const auto give_up = std::chrono::steady_clock::now() + timeout;
  while (std::chrono::steady_clock::now() < give_up) {
    int status = 0;
    if (waitpid(pid_, &status, WNOHANG) == pid_) {
      pid_ = -1;
      return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  return -1;
}

std::unique_ptr<client::Client> ServerProcess::Connect(std::chrono::milliseconds timeout) const {
  client::ClientOptions options = client_;
  options.addresses = {address()};
  options.timeout = timeout;
  return *client::Client::Connect(options);
}

std::string HttpGet(int port, const std::string& path) {
  httplib::Client http("127.0.0.1", port);
  http.set_connection_timeout(5);
  http.set_read_timeout(10);
  auto response = http.Get(path.c_str());
  if (!response || response->status != 200) return "";
  return response->body;
}

std::pair<int, std::string> RunCommand(const std::string& command) {
  std::string output;
  FILE* pipe = popen((command + " 2>&1").c_str(), "r");
  if (pipe == nullptr) return {-1, ""};
  char buffer[4096];
  while (size_t n = fread(buffer, 1, sizeof(buffer), pipe)) output.append(buffer, n);
  const int status = pclose(pipe);
  return {WIFEXITED(status) ? WEXITSTATUS(status) : -1, output};
}

Problem Register(client::Client& client, const std::string& urdf, const std::string& srdf,
                 const std::string& scene_yaml, const std::string& request_yaml) {
  Problem problem;
  auto robot_request = client::RobotRequestFromFiles(urdf, srdf);
  EXPECT_TRUE(robot_request.ok()) << robot_request.status();
  auto robot = client.RegisterRobot(*robot_request);
  EXPECT_TRUE(robot.ok()) << robot.status();
  problem.robot = *robot;
  auto scene = client.PushScene(scene_yaml);
  EXPECT_TRUE(scene.ok()) << scene.status();
  problem.scene = *scene;

  auto source = kinematics::RobotSourceFromFiles(urdf, srdf);
  auto model = kinematics::RobotModel::Load(*source);
  auto motion = io::LoadMotionPlanRequestYaml(request_yaml);
  auto plan = io::ToPlanRequest(*motion, **model, request_yaml);
  EXPECT_TRUE(plan.ok()) << plan.status();
  client::ToProto(*plan, **model, &problem.request);
  problem.request.set_robot_id(problem.robot.robot_id());
  problem.request.mutable_scene()->set_scene_id(problem.scene.scene_id());
  return problem;
}

Problem RegisterDemo(client::Client& client) {
  const DemoFiles demo = Demo();
  return Register(client, demo.urdf, demo.srdf, demo.scene, demo.request);
}

double MetricValue(const std::string& exposition, const std::string& name) {
  std::istringstream lines(exposition);
  std::string line;
  while (std::getline(lines, line)) {
    if (line.rfind(name + " ", 0) == 0) return std::stod(line.substr(name.size() + 1));
  }
  return std::numeric_limits<double>::quiet_NaN();
}

v1::PlanRequest Slow(v1::PlanRequest request, v1::InitStrategy init) {
  request.set_num_steps(1000);
  request.set_init_strategy(init);
  request.mutable_sco()->mutable_max_iterations()->set_value(1000);
  request.mutable_sco()->mutable_function_tolerance()->set_value(1e-12);
  request.mutable_sco()->mutable_step_tolerance()->set_value(1e-12);
  request.mutable_sco()->mutable_time_limit()->set_seconds(120);
  return request;
}

}  // namespace trajopt::testing
