#include "server/metrics.h"

#include <unistd.h>

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <iterator>
#include <sstream>

namespace trajopt::server {
namespace {

std::string Number(double v) {
  if (std::isnan(v)) return "NaN";
  if (std::isinf(v)) return v > 0 ? "+Inf" : "-Inf";
  return fmt::format("{}", v);
}

std::string EscapeLabel(const std::string& value) {
  std::string out;
  for (char c : value) {
    if (c == '\\') {
      out += "\\\\";
    } else if (c == '"') {
      out += "\\\"";
    } else if (c == '\n') {
      out += "\\n";
    } else {
      out += c;
    }
  }
  return out;
}

void Header(const std::string& name, const char* type, const char* help, std::string* out) {
  *out += fmt::format("# HELP {} {}\n# TYPE {} {}\n", name, help, name, type);
}

// A family of one unlabelled sample.
void Single(const std::string& name, const char* type, const char* help, double value,
            std::string* out) {
  Header(name, type, help, out);
  *out += fmt::format("{} {}\n", name, Number(value));
}

void Gauge(const std::string& name, const char* help, const std::function<double()>& read,
           std::string* out) {
  if (read) Single(name, "gauge", help, read(), out);
}

// Process metrics as the official clients define them, from /proc.
struct ProcessStats {
  double cpu_seconds = 0;
  double resident_bytes = 0;
  double start_time_s = 0;
};

ProcessStats ReadProcessStats() {
  ProcessStats stats;
  const double ticks = static_cast<double>(sysconf(_SC_CLK_TCK));
  std::ifstream stat_file("/proc/self/stat");
  std::string stat((std::istreambuf_iterator<char>(stat_file)), std::istreambuf_iterator<char>());
  // Fields after the parenthesized command name (which may hold spaces).
  const size_t close = stat.rfind(')');
  if (close != std::string::npos) {
    std::istringstream rest(stat.substr(close + 2));
    std::vector<std::string> f((std::istream_iterator<std::string>(rest)),
                               std::istream_iterator<std::string>());
    // rest starts at field 3 (state): utime = 14, stime = 15, starttime = 22, rss = 24.
    auto field = [&](int n) {
      return static_cast<size_t>(n - 3) < f.size() ? std::stod(f[n - 3]) : 0.0;
    };
    stats.cpu_seconds = (field(14) + field(15)) / ticks;
    stats.resident_bytes = field(24) * static_cast<double>(sysconf(_SC_PAGESIZE));
    std::ifstream proc_stat("/proc/stat");
    std::string key;
    double boot_time = 0;
    while (proc_stat >> key) {
      if (key == "btime") {
        proc_stat >> boot_time;
        break;
      }
    }
    stats.start_time_s = boot_time + field(22) / ticks;
  }
  return stats;
}

}  // namespace

Histogram::Histogram(std::vector<double> upper_bounds)
    : upper_bounds_(std::move(upper_bounds)), counts_(upper_bounds_.size() + 1, 0) {}

void Histogram::Observe(double value) {
  size_t i = 0;
  while (i < upper_bounds_.size() && value > upper_bounds_[i]) ++i;
  std::lock_guard lock(mu_);
  ++counts_[i];
  sum_ += value;
  ++count_;
}

void Histogram::Write(const std::string& name, const std::string& labels, std::string* out) const {
  std::lock_guard lock(mu_);
  const std::string before_le = labels.empty() ? "" : labels + ",";
  const std::string own = labels.empty() ? "" : "{" + labels + "}";
  uint64_t cumulative = 0;
  for (size_t i = 0; i < upper_bounds_.size(); ++i) {
    cumulative += counts_[i];
    *out += fmt::format("{}_bucket{{{}le=\"{}\"}} {}\n", name, before_le, Number(upper_bounds_[i]),
                        cumulative);
  }
  *out += fmt::format("{}_bucket{{{}le=\"+Inf\"}} {}\n", name, before_le, count_);
  *out += fmt::format("{}_sum{} {}\n{}_count{} {}\n", name, own, Number(sum_), name, own, count_);
}

double Histogram::Mean() const {
  std::lock_guard lock(mu_);
  return count_ == 0 ? 0.0 : sum_ / static_cast<double>(count_);
}

namespace {
// Seconds, from a millisecond to half a minute (plan and scene times).
std::vector<double> SecondsBuckets() {
  return {0.001, 0.005, 0.01, 0.025, 0.05, 0.1, 0.25, 0.5, 1, 2.5, 5, 10, 30};
}
}  // namespace

Metrics::Metrics()
    : plan_duration_s_({0.005, 0.01, 0.025, 0.05, 0.1, 0.25, 0.5, 1, 2.5, 5, 10, 30}),
      sco_iterations_({1, 2, 5, 10, 20, 40, 80, 160}),
      queue_wait_s_(SecondsBuckets()),
      stored_scene_preparation_s_(SecondsBuckets()),
      inline_scene_preparation_s_(SecondsBuckets()) {}

void Metrics::SetGauges(Gauges gauges) {
  std::lock_guard lock(mu_);
  gauges_ = std::move(gauges);
}

void Metrics::CountRequest(const std::string& method, const std::string& code) {
  std::lock_guard lock(mu_);
  ++requests_[{method, code}];
}

void Metrics::ObservePlan(double duration_s, int iterations, long long narrowphase_calls,
                          const std::string& termination, bool success) {
  plan_duration_s_.Observe(duration_s);
  sco_iterations_.Observe(iterations);
  std::lock_guard lock(mu_);
  ++plans_[{termination, success}];
  collision_queries_ += static_cast<uint64_t>(narrowphase_calls);
}

void Metrics::ObserveQueueWait(double seconds) { queue_wait_s_.Observe(seconds); }

void Metrics::ObserveScenePreparation(SceneKind kind, double seconds) {
  (kind == SceneKind::kStored ? stored_scene_preparation_s_ : inline_scene_preparation_s_)
      .Observe(seconds);
}

std::chrono::milliseconds Metrics::RetryDelay() const {
  const double ms = std::clamp(plan_duration_s_.Mean() * 1e3, 50.0, 10'000.0);
  return std::chrono::milliseconds(static_cast<long long>(ms));
}

std::string Metrics::Exposition() const {
  std::string out;
  {
    std::lock_guard lock(mu_);
    Header("trajopt_requests_total", "counter", "Finished RPCs by method and gRPC status code.",
           &out);
    for (const auto& [key, count] : requests_) {
      out += fmt::format("trajopt_requests_total{{method=\"{}\",code=\"{}\"}} {}\n",
                         EscapeLabel(key.first), EscapeLabel(key.second), count);
    }
    Header("trajopt_plans_total", "counter",
           "Plans the engine finished, by termination and by success.", &out);
    for (const auto& [key, count] : plans_) {
      out += fmt::format("trajopt_plans_total{{termination=\"{}\",success=\"{}\"}} {}\n",
                         EscapeLabel(key.first), key.second ? "true" : "false", count);
    }
    Single("trajopt_collision_queries_total", "counter",
           "Narrowphase collision pair computations made by plans (optimizer's Bullet checker).",
           static_cast<double>(collision_queries_), &out);
    Gauge("trajopt_queue_depth", "Plan requests waiting for a worker.", gauges_.queue_depth, &out);
    Gauge("trajopt_busy_workers", "Workers running a plan.", gauges_.busy_workers, &out);
    Gauge("trajopt_workers", "Worker threads.", gauges_.workers, &out);
    Gauge("trajopt_robots_loaded", "Robot models held in memory.", gauges_.robots_loaded, &out);
    Gauge("trajopt_scenes_loaded", "Scenes held in memory.", gauges_.scenes_loaded, &out);
    Gauge("trajopt_cells_loaded", "Multi-robot cells held in memory.", gauges_.cells_loaded, &out);
    Gauge("trajopt_robot_bytes", "URDF, SRDF and mesh bytes of the robots held.",
          gauges_.robot_bytes, &out);
    Gauge("trajopt_scene_bytes", "Memory of the stored scenes (serialized and estimated worlds).",
          gauges_.scene_bytes, &out);
  }
  Header("trajopt_plan_duration_seconds", "histogram",
         "Wall time of plan RPCs from arrival to result, queueing included.", &out);
  plan_duration_s_.Write("trajopt_plan_duration_seconds", "", &out);
  Header("trajopt_sco_iterations", "histogram", "SCO iterations per plan.", &out);
  sco_iterations_.Write("trajopt_sco_iterations", "", &out);
  Header("trajopt_queue_wait_seconds", "histogram", "Time plans waited in the queue for a worker.",
         &out);
  queue_wait_s_.Write("trajopt_queue_wait_seconds", "", &out);
  Header("trajopt_scene_preparation_seconds", "histogram",
         "Time to build a scene's collision worlds: stored scenes when created or updated, "
         "inline ones per plan.",
         &out);
  stored_scene_preparation_s_.Write("trajopt_scene_preparation_seconds", "kind=\"stored\"", &out);
  inline_scene_preparation_s_.Write("trajopt_scene_preparation_seconds", "kind=\"inline\"", &out);

  const ProcessStats process = ReadProcessStats();
  Single("process_cpu_seconds_total", "counter", "Total user and system CPU time spent in seconds.",
         process.cpu_seconds, &out);
  Single("process_resident_memory_bytes", "gauge", "Resident memory size in bytes.",
         process.resident_bytes, &out);
  Single("process_start_time_seconds", "gauge",
         "Start time of the process since unix epoch in seconds.", process.start_time_s, &out);
  return out;
}

}  // namespace trajopt::server
