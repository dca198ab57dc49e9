// trajopt-server: the planning service. Flags can also be given as
// environment variables (TRAJOPT_LISTEN, TRAJOPT_WORKERS, ...); a flag on the
// command line wins. SIGTERM or SIGINT drains and exits 0.

#include <signal.h>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <filesystem>
#include <iostream>
#include <thread>

#include "server/logging.h"
#include "server/server.h"

namespace {

// The demo robot is installed beside the binary: <prefix>/bin/trajopt-server
// and <prefix>/share/trajopt/models/ (the build tree has the same layout).
std::string DefaultModelDir() {
  std::error_code error;
  const auto exe = std::filesystem::read_symlink("/proc/self/exe", error);
  if (error) return "";
  return (exe.parent_path().parent_path() / "share" / "trajopt" / "models").string();
}

}  // namespace

int main(int argc, char** argv) {
  trajopt::server::ServerOptions options;
  options.workers = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  std::string log_level = "info";
  std::string log_format = "text";
  std::vector<std::string> model_dirs;
  double drain_grace_s = 10.0;
  double max_plan_time_s = 300.0;
  int64_t memory_budget_mb = 0;
  bool reflection = false;

  CLI::App app{"trajopt-server: TrajOpt motion planning over gRPC"};
  app.add_option("--listen", options.listen, "gRPC address (host:port; port 0 picks one)")
      ->envname("TRAJOPT_LISTEN")
      ->capture_default_str();
  app.add_option("--metrics-listen", options.metrics_listen,
                 "Prometheus /metrics address (host:port); \"off\" disables it")
      ->envname("TRAJOPT_METRICS_LISTEN")
      ->capture_default_str();
  app.add_option("--workers", options.workers, "planning threads (default: cores)")
      ->envname("TRAJOPT_WORKERS")
      ->capture_default_str();
  app.add_option("--queue-depth", options.queue_depth,
                 "plans that may wait for a worker before RESOURCE_EXHAUSTED")
      ->envname("TRAJOPT_QUEUE_DEPTH")
      ->capture_default_str();
  app.add_option("--max-message-bytes", options.max_message_bytes, "largest request accepted")
      ->envname("TRAJOPT_MAX_MESSAGE_BYTES")
      ->capture_default_str();
  app.add_option("--max-robot-bytes", options.robot_limits.max_stored_bytes,
                 "URDF, SRDF and mesh bytes of all robots held")
      ->envname("TRAJOPT_MAX_ROBOT_BYTES")
      ->capture_default_str();
  app.add_option("--max-scene-bytes", options.scene_limits.max_stored_bytes,
                 "memory of all stored scenes (serialized, plus collision worlds estimated)")
      ->envname("TRAJOPT_MAX_SCENE_BYTES")
      ->capture_default_str();
  app.add_option("--max-inline-scene-bytes", options.scene_limits.max_inline_bytes,
                 "memory of one plan's inline scene, counted as for stored scenes")
      ->envname("TRAJOPT_MAX_INLINE_SCENE_BYTES")
      ->capture_default_str();
  app.add_option("--drain-grace-s", drain_grace_s,
                 "on SIGTERM, how long running plans may finish before they are cancelled")
      ->envname("TRAJOPT_DRAIN_GRACE_S")
      ->capture_default_str();
  app.add_option("--max-plan-time-s", max_plan_time_s,
                 "the longest sco.time_limit a plan may ask for")
      ->envname("TRAJOPT_MAX_PLAN_TIME_S")
      ->capture_default_str();
  app.add_option("--max-plan-iterations", options.plan_limits.max_iterations,
                 "the most sco.max_iterations a plan may ask for")
      ->envname("TRAJOPT_MAX_PLAN_ITERATIONS")
      ->capture_default_str();
  app.add_option("--memory-budget-mb", memory_budget_mb,
                 "estimated peak memory of the plans admitted at once; 0: half the machine's "
                 "(or the cgroup's) memory")
      ->envname("TRAJOPT_MEMORY_BUDGET_MB")
      ->capture_default_str();
  app.add_option("--log-level", log_level, "trace, debug, info, warn, error, critical, off")
      ->envname("TRAJOPT_LOG_LEVEL")
      ->capture_default_str();
  app.add_option("--log-format", log_format, "text or json (one object per line)")
      ->envname("TRAJOPT_LOG_FORMAT")
      ->check(CLI::IsMember({"text", "json"}))
      ->capture_default_str();
  app.add_option("--model-dir", model_dirs,
                 "register every robot found here at start (repeatable; default: the demo "
                 "robot in ../share/trajopt/models beside the binary)")
      ->envname("TRAJOPT_MODEL_DIR");
  app.add_option("--package-path", options.package_paths,
                 "a folder below which the --model-dir robots' package:// URIs find their "
                 "packages by package.xml name, as ROS_PACKAGE_PATH (repeatable)")
      ->envname("TRAJOPT_PACKAGE_PATH");
  app.add_option("--etcd", options.etcd.endpoints,
                 "keep cells in etcd, shared by the replicas naming it (comma-separated "
                 "http://host:port); default: in this process only")
      ->envname("TRAJOPT_ETCD");
  app.add_option("--etcd-prefix", options.etcd.prefix, "the etcd key prefix of the cells")
      ->envname("TRAJOPT_ETCD_PREFIX")
      ->capture_default_str();
  app.add_option("--data-dir", options.data_dir,
                 "keep registered robots, scenes and (without --etcd) cells in this folder, "
                 "each change on disk before it is acknowledged, and restore them at start; "
                 "default: in memory only")
      ->envname("TRAJOPT_DATA_DIR");
  app.add_option("--tls-cert", options.tls.cert,
                 "PEM certificate chain of the gRPC port (with --tls-key); default: plaintext")
      ->envname("TRAJOPT_TLS_CERT");
  app.add_option("--tls-key", options.tls.key, "PEM private key of --tls-cert, unencrypted")
      ->envname("TRAJOPT_TLS_KEY");
  app.add_option("--tls-client-ca", options.tls.client_ca,
                 "PEM CA certificates: every client must present a certificate they signed "
                 "(mutual TLS)")
      ->envname("TRAJOPT_TLS_CLIENT_CA");
  app.add_option("--tokens", options.tokens_file,
                 "tenants and bearer tokens: lines 'TENANT SHA256HEX' (printf %s TOKEN | "
                 "sha256sum); every call but health needs one. Default: one tenant, no token")
      ->envname("TRAJOPT_TOKENS");
  app.add_option("--tenant-max-plans", options.tenant_max_plans,
                 "plans one tenant may have queued or running; 0: no limit (needs --tokens)")
      ->envname("TRAJOPT_TENANT_MAX_PLANS")
      ->capture_default_str();
  app.add_option("--tenant-max-robot-bytes", options.robot_limits.max_tenant_bytes,
                 "URDF, SRDF and mesh bytes of one tenant's robots; 0: no limit (needs --tokens)")
      ->envname("TRAJOPT_TENANT_MAX_ROBOT_BYTES")
      ->capture_default_str();
  app.add_option("--tenant-max-scene-bytes", options.scene_limits.max_tenant_bytes,
                 "memory of one tenant's stored scenes, counted as for --max-scene-bytes; 0: no "
                 "limit (needs --tokens)")
      ->envname("TRAJOPT_TENANT_MAX_SCENE_BYTES")
      ->capture_default_str();
  app.add_flag("--reflection", reflection,
               "serve gRPC reflection; default: only when --listen is a loopback address")
      ->envname("TRAJOPT_REFLECTION");
  CLI11_PARSE(app, argc, argv);

  trajopt::Status logging = trajopt::server::ConfigureLogging(
      log_level,
      log_format == "json" ? trajopt::server::LogFormat::kJson : trajopt::server::LogFormat::kText);
  if (!logging.ok()) {
    std::cerr << "trajopt-server: " << logging.message() << "\n";
    return 2;
  }
  if (options.metrics_listen == "off") options.metrics_listen.clear();
  if (reflection) options.reflection = true;
  options.drain_grace = std::chrono::milliseconds(static_cast<long long>(drain_grace_s * 1e3));
  if (!(max_plan_time_s > 0 && max_plan_time_s <= 86'400)) {
    std::cerr << "trajopt-server: --max-plan-time-s = " << max_plan_time_s
              << "; must be in (0, 86400]\n";
    return 2;
  }
  if (memory_budget_mb < 0 || memory_budget_mb > (int64_t{1} << 30)) {
    std::cerr << "trajopt-server: --memory-budget-mb = " << memory_budget_mb
              << "; must be in [0, 2^30] (0: half the memory)\n";
    return 2;
  }
  options.memory_budget_bytes = memory_budget_mb << 20;
  options.plan_limits.max_time =
      std::chrono::milliseconds(static_cast<long long>(max_plan_time_s * 1e3));
  if (model_dirs.empty()) {
    const std::string fallback = DefaultModelDir();
    if (!fallback.empty() && std::filesystem::is_directory(fallback)) {
      options.model_dirs.push_back(fallback);
    } else {
      trajopt::server::LogWarn("no_default_models", {{"looked_in", fallback}});
    }
  } else {
    options.model_dirs = model_dirs;
  }

  // Block the signals before any thread starts, so that only sigwait below
  // receives them.
  sigset_t signals;
  sigemptyset(&signals);
  sigaddset(&signals, SIGTERM);
  sigaddset(&signals, SIGINT);
  pthread_sigmask(SIG_BLOCK, &signals, nullptr);

  auto server = trajopt::server::Server::Start(options);
  if (!server.ok()) {
    std::cerr << "trajopt-server: " << server.status().message() << " ["
              << trajopt::ReasonOf(server.status()) << "]\n";
    return 1;
  }
  int received = 0;
  sigwait(&signals, &received);
  trajopt::server::LogInfo("signal", {{"signal", received == SIGTERM ? "SIGTERM" : "SIGINT"}});
  (*server)->Shutdown();
  return 0;
}
