#pragma once
// The trajopt-server process minus flag parsing: registries, cells, worker
// pool, gRPC services (with the standard health service and, on loopback or
// when asked, reflection; TLS and bearer tokens per tenant when configured)
// and the Prometheus /metrics endpoint.

#include <chrono>
#include <memory>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "engine/common/status.h"
#include "server/humanoid_service.h"
#include "server/needle_service.h"
#include "server/registry.h"
#include "server/services.h"
#include "server/tenants.h"
#include "server/tls.h"

namespace grpc {
class Server;
}
namespace httplib {
class Server;
}

namespace trajopt::server {

class Metrics;
class WorkerPool;
class RobotServiceImpl;
class SceneServiceImpl;
class PlannerServiceImpl;
class CellServiceImpl;
class CellStore;
class Viewer;

struct ServerOptions {
  std::string listen = "127.0.0.1:50051";         // port 0 picks a free one
  std::string metrics_listen = "127.0.0.1:9464";  // empty: no /metrics endpoint (flag: "off")
  int workers = 1;
  // Plans that may wait for a worker; one more is RESOURCE_EXHAUSTED.
  int queue_depth = 16;
  int64_t max_message_bytes = 64 << 20;
  // Every robot found here is registered at start: <dir>/*.urdf and
  // <dir>/*/*.urdf, each with the .srdf of the same name when present.
  std::vector<std::string> model_dirs;
  // Where their package:// URIs find packages besides above each URDF (as
  // ROS_PACKAGE_PATH; kinematics::RobotSourceFromFiles).
  std::vector<std::string> package_paths;
  // SIGTERM lets running plans finish for this long, then cancels them.
  std::chrono::milliseconds drain_grace{10'000};
  RobotLimits robot_limits;
  SceneLimits scene_limits;
  PlanLimits plan_limits;
  // The estimated peaks of the plans admitted at once (--memory-budget-mb,
  // server/memory_governor.h); 0: DefaultMemoryBudgetBytes().
  int64_t memory_budget_bytes = 0;
  // Cells in etcd, shared with the replicas that name the same endpoints and
  // prefix (--etcd, --etcd-prefix); no endpoints: in this process only.
  EtcdCellOptions etcd;
  // --data-dir: the robots clients register, the scenes and (without etcd)
  // the cells are kept here (server/durable_store.h), each change before it
  // is acknowledged, and restored at start; empty: in memory only.
  std::string data_dir;
  // TLS on the gRPC port, mutual when a client CA is named (--tls-cert,
  // --tls-key, --tls-client-ca). /metrics stays plain HTTP.
  TlsFiles tls;
  // The tenants and their tokens' hashes (--tokens, tenants.h); empty: one
  // tenant and no token. Refused without TLS unless `listen` is loopback: a
  // token sent in plaintext is anyone's who can read the network.
  std::string tokens_file;
  // Plans one tenant may have queued or running; 0: no limit
  // (--tenant-max-plans). RobotLimits and SceneLimits hold the per-tenant
  // byte limits. All three need tokens.
  int tenant_max_plans = 0;
  // gRPC server reflection (--reflection); unset: on only when `listen` is
  // a loopback address, so that a public port does not describe its API to
  // whoever asks.
  std::optional<bool> reflection;
};

// Whether a --listen address is reachable from this host only: 127.0.0.0/8,
// ::1, localhost, or a unix socket.
bool IsLoopback(const std::string& address);

// Registers the robots under `dir` (see ServerOptions::model_dirs); the
// error names the file that failed to load.
Status LoadModelDir(const std::string& dir, RobotRegistry* robots);

class Server {
 public:
  static StatusOr<std::unique_ptr<Server>> Start(const ServerOptions& options);
  ~Server();  // Shutdown()

  int grpc_port() const { return grpc_port_; }
  int metrics_port() const { return metrics_port_; }
  RobotRegistry& robots() { return *robots_; }

  // Reports NOT_SERVING, stops accepting calls, lets in-flight ones finish
  // within drain_grace, then cancels the rest (their solves stop at the next
  // iteration) and joins the workers. Idempotent.
  void Shutdown();

 private:
  explicit Server(const ServerOptions& options);

  ServerOptions options_;
  std::unique_ptr<DurableStore> store_;  // before the registries that write to it
  std::unique_ptr<RobotRegistry> robots_;
  std::unique_ptr<SceneRegistry> scenes_;
  std::unique_ptr<CellStore> cells_;
  std::unique_ptr<TenantTokens> tokens_;           // null without --tokens
  std::unique_ptr<TenantPlanLimit> tenant_plans_;  // null without --tokens
  std::unique_ptr<Metrics> metrics_;
  std::unique_ptr<MemoryGovernor> memory_;  // outlives the plans it admits
  std::unique_ptr<Viewer> viewer_;  // null when /viewer/ is not served (server/viewer.h)
  std::unique_ptr<WorkerPool> pool_;
  std::unique_ptr<RobotServiceImpl> robot_service_;
  std::unique_ptr<SceneServiceImpl> scene_service_;
  std::unique_ptr<PlannerServiceImpl> planner_service_;
  std::unique_ptr<CellServiceImpl> cell_service_;
  std::unique_ptr<NeedlePlannerServiceImpl> needle_service_;
  std::unique_ptr<HumanoidPlannerServiceImpl> humanoid_service_;
  std::unique_ptr<grpc::Server> grpc_;
  std::unique_ptr<httplib::Server> http_;
  std::thread http_thread_;
  int grpc_port_ = 0;
  int metrics_port_ = 0;
  bool shut_down_ = false;
};

}  // namespace trajopt::server
