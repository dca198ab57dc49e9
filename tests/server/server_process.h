#pragma once
// Starts trajopt-server ($TRAJOPT_BIN_DIR/trajopt-server) as a real process
// on free loopback ports, waits (bounded) until its health service reports
// SERVING, and kills it when destroyed. Logs go to a temp file that is
// printed when a test fails.

#include <sys/types.h>

#include <chrono>
#include <string>
#include <vector>

#include "client/client.h"
#include "tests/support/free_port.h"

namespace trajopt::testing {

// $TRAJOPT_BIN_DIR (set by tests/CMakeLists.txt for every test).
std::string BinDir();

// The demo robot, scene and request in the source tree (models/demo_arm).
struct DemoFiles {
  std::string urdf, srdf, scene, request;
};
DemoFiles Demo();

class ServerProcess {
 public:
  // `flags` are added after --listen/--metrics-listen. `client` is how
  // Connect() (and the wait for SERVING) talks to it: TLS, a token; its
  // addresses are ignored. The gRPC port listens on `listen_host`, and is
  // reached on 127.0.0.1.
  explicit ServerProcess(std::vector<std::string> flags = {}, client::ClientOptions client = {},
                         const std::string& listen_host = "127.0.0.1");
  ~ServerProcess();  // SIGKILL if still running
  ServerProcess(const ServerProcess&) = delete;
  ServerProcess& operator=(const ServerProcess&) = delete;

  // True once the health service said SERVING (within 30 s).
  bool ready() const { return ready_; }
  std::string address() const;
  int grpc_port() const { return grpc_port_; }
  int metrics_port() const { return metrics_port_; }
  pid_t pid() const { return pid_; }
  std::string logs() const;

  // Sends `signal` and waits (bounded) for the exit; the exit status, or
  // -1 when it did not exit within `timeout`.
  int SignalAndWait(int signal, std::chrono::milliseconds timeout);

  std::unique_ptr<client::Client> Connect(
      std::chrono::milliseconds timeout = std::chrono::seconds(60)) const;

 private:
  int grpc_port_ = 0;
  int metrics_port_ = 0;
  pid_t pid_ = -1;
  bool ready_ = false;
  std::string log_path_;
  client::ClientOptions client_;
};

// The robot, scene and plan request of one problem, registered on a server:
// the MoveIt request mapped onto the model as the CLI does. Failures are
// reported as test failures.
struct Problem {
  v1::Robot robot;
  v1::Scene scene;
  v1::PlanRequest request;
};
Problem Register(client::Client& client, const std::string& urdf, const std::string& srdf,
                 const std::string& scene_yaml, const std::string& request_yaml);
// The demo problem (models/demo_arm).
Problem RegisterDemo(client::Client& client);

// `request` made slow enough to hold a worker until it is stopped: the most
// waypoints a request may have and tolerances it cannot reach early. (With
// 400 waypoints it converged in 280 ms in a Debug build.)
v1::PlanRequest Slow(v1::PlanRequest request,
                     v1::InitStrategy init = v1::INIT_STRATEGY_MULTI_INIT);

// The value of the unlabelled sample `name` in a Prometheus exposition, or
// NaN when it is absent.
double MetricValue(const std::string& exposition, const std::string& name);

// GET http://127.0.0.1:port/path; "" on failure.
std::string HttpGet(int port, const std::string& path);

// Runs a shell command, returns (exit status, stdout+stderr).
std::pair<int, std::string> RunCommand(const std::string& command);

}  // namespace trajopt::testing
