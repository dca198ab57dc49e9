#pragma once
// Prometheus text exposition (format 0.0.4) written by hand: prometheus-cpp
// is not packaged in Debian 12. Counters end in _total, every family has HELP
// and TYPE lines, histogram buckets are cumulative with a +Inf bucket, and
// label values are escaped. The HTTP side (cpp-httplib) is in server.cc.

#include <atomic>
#include <chrono>
#include <functional>
#include <map>
#include <mutex>
#include <string>
#include <vector>

namespace trajopt::server {

class Histogram {
 public:
  explicit Histogram(std::vector<double> upper_bounds);
  void Observe(double value);
  // Appends the _bucket, _sum and _count samples of family `name`, with
  // `labels` (`key="value",...`, escaped) before le.
  void Write(const std::string& name, const std::string& labels, std::string* out) const;
  double Mean() const;  // 0 before the first observation

 private:
  std::vector<double> upper_bounds_;  // ascending, +Inf implied
  mutable std::mutex mu_;
  std::vector<uint64_t> counts_;  // per bucket, not cumulative
  double sum_ = 0;
  uint64_t count_ = 0;
};

class Metrics {
 public:
  // Gauges read at scrape time (queue depth, busy workers, models loaded
  // and the bytes they hold).
  struct Gauges {
    std::function<double()> queue_depth;
    std::function<double()> busy_workers;
    std::function<double()> workers;
    std::function<double()> robots_loaded;
    std::function<double()> scenes_loaded;
    std::function<double()> cells_loaded;
    std::function<double()> robot_bytes;  // held against --max-robot-bytes
    std::function<double()> scene_bytes;  // held against --max-scene-bytes
  };

  Metrics();
  void SetGauges(Gauges gauges);

  // One finished RPC: method is the short name ("Plan"), code the gRPC code
  // name ("OK", "INVALID_ARGUMENT").
  void CountRequest(const std::string& method, const std::string& code);
  // One finished plan (any outcome the engine returned); narrowphase_calls
  // is planning::PlanResult::narrowphase_calls, summed over its inits.
  // `termination` is a v1::Termination name: with `success`, a label set of
  // at most 2 x 7 values.
  void ObservePlan(double duration_s, int iterations, long long narrowphase_calls,
                   const std::string& termination, bool success);
  // How long a plan waited for a worker (each plan a worker took up).
  void ObserveQueueWait(double seconds);
  // Building a scene's collision worlds: a stored one when it is created or
  // updated (its checks included), an inline one on the worker of its plan.
  enum class SceneKind { kStored, kInline };
  void ObserveScenePreparation(SceneKind kind, double seconds);

  // The retry hint for RESOURCE_EXHAUSTED: the mean plan duration so far
  // (a slot frees about that often per worker), within [50 ms, 10 s].
  std::chrono::milliseconds RetryDelay() const;

  std::string Exposition() const;

 private:
  mutable std::mutex mu_;
  std::map<std::pair<std::string, std::string>, uint64_t> requests_;  // (method, code)
  std::map<std::pair<std::string, bool>, uint64_t> plans_;            // (termination, success)
  uint64_t collision_queries_ = 0;
  Gauges gauges_;
  Histogram plan_duration_s_;
  Histogram sco_iterations_;
  Histogram queue_wait_s_;
  Histogram stored_scene_preparation_s_;
  Histogram inline_scene_preparation_s_;
};

}  // namespace trajopt::server
