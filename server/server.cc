#include "server/server.h"

#include <arpa/inet.h>
#include <fmt/format.h>
#include <grpcpp/ext/proto_server_reflection_plugin.h>
#include <grpcpp/grpcpp.h>
#include <grpcpp/health_check_service_interface.h>

#include <algorithm>
#include <filesystem>

#include "server/logging.h"
#include "server/malformed_request.h"
#include "server/metrics.h"
#include "server/services.h"
#include "server/viewer.h"
#include "server/worker_pool.h"

// Last: httplib.h leaves macros behind that break Eigen headers included
// after it.
#include <httplib.h>

namespace trajopt::server {
namespace {

namespace fs = std::filesystem;

// "host:port" -> (host, port); the host may be an IPv6 literal in brackets.
StatusOr<std::pair<std::string, int>> SplitHostPort(const std::string& address) {
  const size_t colon = address.rfind(':');
  if (colon == std::string::npos || colon + 1 == address.size()) {
    return InvalidArgument("INVALID_ADDRESS",
                           fmt::format("--metrics-listen = '{}'; expected host:port", address));
  }
  std::string host = address.substr(0, colon);
  if (host.size() >= 2 && host.front() == '[' && host.back() == ']')
    host = host.substr(1, host.size() - 2);
  try {
    return std::make_pair(host, std::stoi(address.substr(colon + 1)));
  } catch (const std::exception&) {
    return InvalidArgument(
        "INVALID_ADDRESS",
        fmt::format("--metrics-listen = '{}': the port is not a number", address));
  }
}

// grpc++_reflection registers its plugin with every ServerBuilder from a
// static initializer of its own, so linking it turns reflection on: off
// means taking the plugin out again.
class WithoutReflection final : public grpc::ServerBuilderOption {
 public:
  void UpdateArguments(grpc::ChannelArguments*) override {}
  void UpdatePlugins(std::vector<std::unique_ptr<grpc::ServerBuilderPlugin>>* plugins) override {
    std::erase_if(*plugins, [](const std::unique_ptr<grpc::ServerBuilderPlugin>& plugin) {
      return dynamic_cast<grpc::reflection::ProtoServerReflectionPlugin*>(plugin.get()) != nullptr;
    });
  }
};

}  // namespace

bool IsLoopback(const std::string& address) {
  if (address.starts_with("unix:") || address.starts_with("unix-abstract:")) return true;
  auto host_port = SplitHostPort(address);
  if (!host_port.ok()) return false;
  const std::string& host = host_port->first;
  if (host == "localhost") return true;
  in_addr v4{};
  if (inet_pton(AF_INET, host.c_str(), &v4) == 1) return (ntohl(v4.s_addr) >> 24) == 127;
  in6_addr v6{};
  if (inet_pton(AF_INET6, host.c_str(), &v6) == 1) {
    return IN6_IS_ADDR_LOOPBACK(&v6) || (IN6_IS_ADDR_V4MAPPED(&v6) && v6.s6_addr[12] == 127);
  }
  return false;
}

Status LoadModelDir(const std::string& dir, const std::vector<std::string>& package_paths,
                    RobotRegistry* robots) {
  std::error_code error;
  if (!fs::is_directory(dir, error)) {
    return NotFound("MODEL_DIR_NOT_FOUND", fmt::format("--model-dir '{}' is not a directory", dir));
  }
  std::vector<fs::path> urdfs;
  for (const auto& entry : fs::directory_iterator(dir, error)) {
    if (entry.is_directory()) {
      for (const auto& inner : fs::directory_iterator(entry.path(), error)) {
        if (inner.path().extension() == ".urdf") urdfs.push_back(inner.path());
      }
    } else if (entry.path().extension() == ".urdf") {
      urdfs.push_back(entry.path());
    }
  }
  std::sort(urdfs.begin(), urdfs.end());
  for (const fs::path& urdf : urdfs) {
    fs::path srdf = urdf;
    srdf.replace_extension(".srdf");
    TRAJOPT_ASSIGN_OR_RETURN(
        kinematics::RobotSource source,
        kinematics::RobotSourceFromFiles(urdf.string(), fs::exists(srdf) ? srdf.string() : "",
                                         package_paths));
    // In the scope "": every tenant's to read, no tenant's to delete.
    TRAJOPT_ASSIGN_OR_RETURN(auto registered,
                             robots->Register("", source, v1::BASE_JOINT_TYPE_UNSPECIFIED));
    LogInfo("robot_loaded", {{"robot_id", registered.robot->info.robot_id()},
                             {"name", registered.robot->info.name()},
                             {"urdf", urdf.string()}});
  }
  return absl::OkStatus();
}

Server::Server(const ServerOptions& options) : options_(options) {}

// Threads serving /metrics connections.
constexpr size_t kHttpThreads = 64;

StatusOr<std::unique_ptr<Server>> Server::Start(const ServerOptions& options) {
  if (options.workers < 1) {
    return InvalidArgument("INVALID_FLAG",
                           fmt::format("--workers = {}; must be >= 1", options.workers));
  }
  if (options.queue_depth < 0) {
    return InvalidArgument("INVALID_FLAG",
                           fmt::format("--queue-depth = {}; must be >= 0", options.queue_depth));
  }
  if (options.max_message_bytes < 1024 || options.max_message_bytes > (1ll << 30)) {
    return InvalidArgument("INVALID_FLAG",
                           fmt::format("--max-message-bytes = {}; must be in [1 KiB, "
                                       "1 GiB]",
                                       options.max_message_bytes));
  }
  if (options.memory_budget_bytes < 0) {
    return InvalidArgument("INVALID_FLAG", "--memory-budget-mb must be >= 0 (0: half the memory)");
  }
  if (options.plan_limits.max_time.count() <= 0 || options.plan_limits.max_iterations < 1) {
    return InvalidArgument("INVALID_FLAG",
                           "--max-plan-time-s must be > 0 and --max-plan-iterations >= 1");
  }
  if (!options.etcd.endpoints.empty() && options.etcd.prefix.empty()) {
    return InvalidArgument("INVALID_FLAG",
                           "--etcd-prefix is empty; the cells need a prefix of their own");
  }
  for (const auto& [flag, bytes] :
       {std::pair{"--max-robot-bytes", options.robot_limits.max_stored_bytes},
        std::pair{"--max-scene-bytes", options.scene_limits.max_stored_bytes},
        std::pair{"--max-inline-scene-bytes", options.scene_limits.max_inline_bytes},
        std::pair{"--tenant-max-robot-bytes", options.robot_limits.max_tenant_bytes},
        std::pair{"--tenant-max-scene-bytes", options.scene_limits.max_tenant_bytes},
        std::pair{"--tenant-max-plans", int64_t{options.tenant_max_plans}}}) {
    if (bytes < 0) {
      return InvalidArgument("INVALID_FLAG", fmt::format("{} = {}; must be >= 0", flag, bytes));
    }
  }
  if (options.tokens_file.empty() &&
      (options.tenant_max_plans > 0 || options.robot_limits.max_tenant_bytes > 0 ||
       options.scene_limits.max_tenant_bytes > 0)) {
    return InvalidArgument("INVALID_FLAG",
                           "--tenant-max-plans, --tenant-max-robot-bytes and "
                           "--tenant-max-scene-bytes limit the tenants of --tokens; without "
                           "--tokens there are none");
  }
  if (!options.tokens_file.empty() && !options.tls.enabled() && !IsLoopback(options.listen)) {
    return InvalidArgument(
        "TOKENS_NEED_TLS",
        fmt::format("--tokens with --listen = '{}' and no --tls-cert: the bearer tokens would "
                    "cross the network in plaintext. Add --tls-cert and --tls-key, or listen "
                    "on a loopback address",
                    options.listen));
  }
  std::unique_ptr<Server> server(new Server(options));
  // First, while the process has one thread (gRPC's credentials start its
  // executors): the registry's mesh parser forks its fork server now.
  server->robots_ = std::make_unique<RobotRegistry>(options.robot_limits);
  // The files next: a bad one stops the start before any model loads.
  TRAJOPT_ASSIGN_OR_RETURN(std::shared_ptr<grpc::ServerCredentials> credentials,
                           ServerCredentialsFor(options.tls));
  if (!options.tokens_file.empty()) {
    TRAJOPT_ASSIGN_OR_RETURN(TenantTokens tokens, TenantTokens::Load(options.tokens_file));
    server->tokens_ = std::make_unique<TenantTokens>(std::move(tokens));
    server->tenant_plans_ = std::make_unique<TenantPlanLimit>(options.tenant_max_plans);
  }
  server->scenes_ = std::make_unique<SceneRegistry>(server->robots_.get(), options.scene_limits);
  for (const std::string& dir : options.model_dirs) {
    TRAJOPT_RETURN_IF_ERROR(LoadModelDir(dir, options.package_paths, server->robots_.get()));
  }
  const auto restore_start = std::chrono::steady_clock::now();
  int restored_robots = 0, restored_scenes = 0, restored_cells = 0;
  if (!options.data_dir.empty()) {
    TRAJOPT_ASSIGN_OR_RETURN(server->store_, DurableStore::Open(options.data_dir));
    // After the models, which the stored scenes and cells may name.
    restored_robots = server->robots_->Restore(server->store_.get());
    restored_scenes = server->scenes_->Restore(server->store_.get());
  }
  // After the models: the cells stored in etcd are built from them.
  if (options.etcd.endpoints.empty()) {
    server->cells_ = std::make_unique<CellStore>(server->robots_.get(), server->scenes_.get());
    if (server->store_ != nullptr) restored_cells = server->cells_->Restore(server->store_.get());
  } else {
    TRAJOPT_ASSIGN_OR_RETURN(
        server->cells_,
        CellStore::Connect(server->robots_.get(), server->scenes_.get(), options.etcd));
  }
  if (server->store_ != nullptr) {
    LogInfo("data_dir_restored",
            {{"data_dir", options.data_dir},
             {"robots", std::to_string(restored_robots)},
             {"scenes", std::to_string(restored_scenes)},
             {"cells", options.etcd.endpoints.empty() ? std::to_string(restored_cells) : "etcd"},
             {"ms", std::to_string(std::chrono::duration_cast<std::chrono::milliseconds>(
                                       std::chrono::steady_clock::now() - restore_start)
                                       .count())}});
  }
  server->metrics_ = std::make_unique<Metrics>();
  server->memory_ = std::make_unique<MemoryGovernor>(
      options.memory_budget_bytes > 0 ? options.memory_budget_bytes : DefaultMemoryBudgetBytes());
  server->pool_ = std::make_unique<WorkerPool>(options.workers, options.queue_depth);
  WorkerPool* pool = server->pool_.get();
  RobotRegistry* robots = server->robots_.get();
  SceneRegistry* scenes = server->scenes_.get();
  CellStore* cells = server->cells_.get();
  server->metrics_->SetGauges({
      .queue_depth = [pool] { return static_cast<double>(pool->queued()); },
      .busy_workers = [pool] { return static_cast<double>(pool->busy()); },
      .workers = [pool] { return static_cast<double>(pool->workers()); },
      .robots_loaded = [robots] { return static_cast<double>(robots->size()); },
      .scenes_loaded = [scenes] { return static_cast<double>(scenes->size()); },
      .cells_loaded = [cells] { return static_cast<double>(cells->size()); },
      .robot_bytes = [robots] { return static_cast<double>(robots->stored_bytes()); },
      .scene_bytes = [scenes] { return static_cast<double>(scenes->stored_bytes()); },
  });

  ServiceContext context{robots,
                         scenes,
                         cells,
                         pool,
                         server->metrics_.get(),
                         options.max_message_bytes,
                         options.plan_limits,
                         server->tokens_.get(),
                         server->tenant_plans_.get()};
  // The viewer on the HTTP port; with --tokens only on a loopback one, since
  // the port has no TLS for the tokens (server/viewer.h).
  if (!options.metrics_listen.empty() &&
      (server->tokens_ == nullptr || IsLoopback(options.metrics_listen))) {
    server->viewer_ = std::make_unique<Viewer>(robots, scenes, server->tokens_.get());
    context.plan_tap = server->viewer_.get();
  }
  context.memory = server->memory_.get();
  server->robot_service_ = std::make_unique<RobotServiceImpl>(context);
  server->scene_service_ = std::make_unique<SceneServiceImpl>(context);
  server->planner_service_ = std::make_unique<PlannerServiceImpl>(context);
  server->cell_service_ = std::make_unique<CellServiceImpl>(context);
  server->needle_service_ = std::make_unique<NeedlePlannerServiceImpl>(context);
  server->humanoid_service_ = std::make_unique<HumanoidPlannerServiceImpl>(context);

  grpc::EnableDefaultHealthCheckService(true);
  const bool reflection = options.reflection.value_or(IsLoopback(options.listen));
  grpc::reflection::InitProtoReflectionServerBuilderPlugin();
  grpc::ServerBuilder builder;
  if (!reflection) builder.SetOption(std::make_unique<WithoutReflection>());
  builder.AddListeningPort(options.listen, credentials, &server->grpc_port_);
  // Twice the service's own limit, so that moderately oversized requests
  // reach the handlers and get a reason (MESSAGE_TOO_LARGE).
  const int transport_limit =
      static_cast<int>(std::min<int64_t>(2 * options.max_message_bytes, INT32_MAX));
  builder.SetMaxReceiveMessageSize(transport_limit);
  builder.SetMaxSendMessageSize(transport_limit);
  // gRPC 1.51 checks a compressed message against the limit above, then
  // inflates it in full: 500 KB of gzip became 500 MiB. Compressed requests
  // are refused instead, before their message is read: UNIMPLEMENTED
  // "Compression algorithm 'gzip' is disabled." (no client here sends one).
  builder.SetCompressionAlgorithmSupportStatus(GRPC_COMPRESS_GZIP, false);
  builder.SetCompressionAlgorithmSupportStatus(GRPC_COMPRESS_DEFLATE, false);
  // Undecodable requests are INVALID_ARGUMENT / MALFORMED_REQUEST.
  std::vector<std::unique_ptr<grpc::experimental::ServerInterceptorFactoryInterface>> interceptors;
  interceptors.push_back(MalformedRequestInterceptorFactory(server->metrics_.get()));
  builder.experimental().SetInterceptorCreators(std::move(interceptors));
  builder.RegisterService(server->robot_service_.get());
  builder.RegisterService(server->scene_service_.get());
  builder.RegisterService(server->planner_service_.get());
  builder.RegisterService(server->cell_service_.get());
  builder.RegisterService(server->needle_service_.get());
  builder.RegisterService(server->humanoid_service_.get());
  server->grpc_ = builder.BuildAndStart();
  if (server->grpc_ == nullptr || server->grpc_port_ == 0) {
    return WithReason(
        absl::UnavailableError(fmt::format("cannot listen on --listen = '{}'", options.listen)),
        "LISTEN_FAILED");
  }
  server->grpc_->GetHealthCheckService()->SetServingStatus(true);

  if (!options.metrics_listen.empty()) {
    TRAJOPT_ASSIGN_OR_RETURN(auto host_port, SplitHostPort(options.metrics_listen));
    server->http_ = std::make_unique<httplib::Server>();
    // cpp-httplib gives each connection a thread of its pool (8 by default)
    // until it reads a request or times out (5 s): eight idle connections
    // held /metrics shut. A larger pool and short timeouts keep a scraper's
    // request answered beside dozens of idle or slow connections.
    server->http_->new_task_queue = [] { return new httplib::ThreadPool(kHttpThreads); };
    server->http_->set_read_timeout(std::chrono::seconds(2));
    server->http_->set_write_timeout(std::chrono::seconds(2));
    server->http_->set_keep_alive_timeout(2);
    Metrics* metrics = server->metrics_.get();
    server->http_->Get("/metrics", [metrics](const httplib::Request&, httplib::Response& response) {
      response.set_content(metrics->Exposition(), "text/plain; version=0.0.4; charset=utf-8");
    });
    if (server->viewer_ != nullptr) server->viewer_->Mount(server->http_.get());
    const auto& [host, port] = host_port;
    server->metrics_port_ = port == 0 ? server->http_->bind_to_any_port(host)
                                      : (server->http_->bind_to_port(host, port) ? port : -1);
    if (server->metrics_port_ <= 0) {
      return WithReason(absl::UnavailableError(fmt::format(
                            "cannot listen on --metrics-listen = '{}'", options.metrics_listen)),
                        "LISTEN_FAILED");
    }
    httplib::Server* http = server->http_.get();
    server->http_thread_ = std::thread([http] { http->listen_after_bind(); });
  }
  LogInfo("listening",
          {{"grpc_port", std::to_string(server->grpc_port_)},
           {"metrics_port", std::to_string(server->metrics_port_)},
           {"workers", std::to_string(options.workers)},
           {"queue_depth", std::to_string(options.queue_depth)},
           {"memory_budget_mb", std::to_string(server->memory_->budget() >> 20)},
           {"robots", std::to_string(robots->size())},
           {"tls", !options.tls.enabled()          ? "off"
                   : options.tls.client_ca.empty() ? "on"
                                                   : "mutual"},
           {"tenants",
            server->tokens_ == nullptr ? "off" : std::to_string(server->tokens_->tenant_count())},
           {"reflection", reflection ? "on" : "off"},
           {"viewer", server->viewer_ != nullptr ? "/viewer/" : "off"},
           {"cells",
            options.etcd.endpoints.empty() ? "in process" : "etcd " + options.etcd.endpoints}});
  return server;
}

void Server::Shutdown() {
  if (shut_down_) return;
  shut_down_ = true;
  if (grpc_ != nullptr) {
    grpc_->GetHealthCheckService()->SetServingStatus(false);
    LogInfo("draining", {{"grace_ms", std::to_string(options_.drain_grace.count())},
                         {"busy_workers", std::to_string(pool_->busy())},
                         {"queued", std::to_string(pool_->queued())}});
    // Plans not yet on a worker are answered SHUTTING_DOWN now; new calls
    // are refused from here on; calls still running at the deadline are
    // cancelled, which stops their solves via the progress callback.
    pool_->StopAndDropQueued();
    grpc_->Shutdown(std::chrono::system_clock::now() + options_.drain_grace);
  }
  if (pool_ != nullptr) pool_->Stop();
  pool_.reset();
  if (http_ != nullptr) {
    if (viewer_ != nullptr) viewer_->Stop();  // ends its event streams
    http_->stop();
    if (http_thread_.joinable()) http_thread_.join();
  }
  LogInfo("stopped");
}

Server::~Server() { Shutdown(); }

}  // namespace trajopt::server
