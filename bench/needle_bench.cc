// trajopt-needle-bench: the needle benchmark of Sec. VIII-A (Tables III-V)
// on the scenes of engine/needle/scenes.h, TrajOpt beside OMPL's control
// RRT (ompl_needle_rrt.h) in the same run, one plan at a time:
//
//   trajopt-needle-bench --single 100 --five 20 --layouts 20 --seed 1
//
// single  one needle to each of N targets in the prostate;
// five    N trials of five needles planned one after another;
// layouts N layouts of five channels in the implant, planned jointly.
// Problems depend only on --seed, the family and their index
// (needle_problems.h). Per planner and family it prints the success rate,
// median and mean wall and CPU (thread) time per problem, and over the
// successes path length, twist cost and clearance (mean +- sd; totals over
// a problem's curves, the clearance its smallest).

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include <fmt/format.h>
#include <CLI/CLI.hpp>

#include "bench/needle_problems.h"
#include "bench/ompl_needle_rrt.h"
#include "engine/needle/planner.h"
#include "engine/needle/scenes.h"

namespace trajopt::bench {
namespace {

struct Outcome {
  bool success = false;
  double length_m = 0, twist = 0, clearance_m = 0;
};

struct Sample {
  Outcome outcome;
  double wall_s = 0, cpu_s = 0;
};

double ThreadCpuSeconds() {
  timespec t{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
  return static_cast<double>(t.tv_sec) + 1e-9 * static_cast<double>(t.tv_nsec);
}

Sample Timed(const std::function<Outcome()>& run) {
  const auto wall = std::chrono::steady_clock::now();
  const double cpu = ThreadCpuSeconds();
  Sample s;
  s.outcome = run();
  s.cpu_s = ThreadCpuSeconds() - cpu;
  s.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall).count();
  return s;
}

double Median(std::vector<double> v) {
  if (v.empty()) return NAN;
  std::sort(v.begin(), v.end());
  const size_t n = v.size();
  return n % 2 ? v[n / 2] : (v[n / 2 - 1] + v[n / 2]) / 2;
}

std::string MeanSd(const std::vector<double>& v, double scale) {
  if (v.empty()) return "-";
  double mean = 0, sq = 0;
  for (const double x : v) mean += x * scale;
  mean /= static_cast<double>(v.size());
  for (const double x : v) sq += (x * scale - mean) * (x * scale - mean);
  return fmt::format("{:.2f} +- {:.2f}", mean, std::sqrt(sq / static_cast<double>(v.size())));
}

void Report(const std::string& family, const std::string& planner,
            const std::vector<Sample>& samples) {
  std::vector<double> wall, cpu, length, twist, clearance;
  int ok = 0;
  for (const Sample& s : samples) {
    wall.push_back(s.wall_s);
    cpu.push_back(s.cpu_s);
    if (!s.outcome.success) continue;
    ++ok;
    length.push_back(s.outcome.length_m);
    twist.push_back(s.outcome.twist);
    clearance.push_back(s.outcome.clearance_m);
  }
  double mean_wall = 0, mean_cpu = 0;
  for (size_t i = 0; i < samples.size(); ++i) {
    mean_wall += wall[i] / static_cast<double>(samples.size());
    mean_cpu += cpu[i] / static_cast<double>(samples.size());
  }
  std::printf(
      "%-7s %-8s success %3d/%-3zu = %.3f | wall median %8.1f ms mean %8.1f ms | cpu median "
      "%8.1f ms mean %8.1f ms | length %s cm | twist %s | clearance %s cm\n",
      family.c_str(), planner.c_str(), ok, samples.size(),
      static_cast<double>(ok) / static_cast<double>(samples.size()), 1e3 * Median(wall),
      1e3 * mean_wall, 1e3 * Median(cpu), 1e3 * mean_cpu, MeanSd(length, 100).c_str(),
      MeanSd(twist, 1).c_str(), MeanSd(clearance, 100).c_str());
  std::fflush(stdout);
}

// A plan's curves as one outcome: totals, the smallest clearance.
Outcome Combine(const std::vector<needle::CurveResult>& curves, bool success) {
  Outcome o;
  o.success = success;
  o.clearance_m = curves.empty() ? 0 : 1e9;
  for (const auto& c : curves) {
    o.length_m += c.path_length_m;
    o.twist += c.twist_cost;
    o.clearance_m = std::min(o.clearance_m, c.clearance_m);
  }
  return o;
}

Outcome TrajOpt(const StatusOr<needle::NeedlePlan>& plan) {
  if (!plan.ok()) {
    std::fprintf(stderr, "error: %s\n", std::string(plan.status().message()).c_str());
    std::exit(1);
  }
  return Combine(plan->curves, plan->success);
}

// RRT for the curves one after another, each from its target (`roots`) to
// its entry region, avoiding those before it.
Outcome Rrt(const needle::NeedleScene& scene, const std::vector<Eigen::Vector3d>& roots,
            const std::vector<std::optional<Eigen::Vector3d>>& directions,
            const std::vector<needle::Zone>& goals, const needle::NeedleOptions& model,
            NeedleRrtOptions options) {
  std::vector<needle::CurveSegment> avoid;
  std::vector<needle::CurveResult> curves;
  bool success = true;
  for (size_t i = 0; i < roots.size() && success; ++i) {
    options.seed += 1;
    const auto r = PlanNeedleRrt(scene, roots[i], directions[i], goals[i], model, avoid, options);
    if (!r.ok()) {
      std::fprintf(stderr, "error: %s\n", std::string(r.status().message()).c_str());
      std::exit(1);
    }
    success = r->success;
    curves.push_back(r->curve);
    avoid.insert(avoid.end(), r->segments.begin(), r->segments.end());
  }
  return Combine(curves, success);
}

}  // namespace
}  // namespace trajopt::bench

int main(int argc, char** argv) {
  using namespace trajopt;
  using namespace trajopt::bench;
  CLI::App app{"Needle and channel layout benchmark: TrajOpt and OMPL control RRT."};
  int single = 100, five = 20, layouts = 20;
  uint64_t seed = 1;
  double rrt_time_s = 5;
  bool no_rrt = false;
  std::string method = "shooting";
  double clearance_weight = 1;
  app.add_option("--single", single, "single-needle targets")->capture_default_str();
  app.add_option("--five", five, "five-needle trials")->capture_default_str();
  app.add_option("--layouts", layouts, "five-channel layouts")->capture_default_str();
  app.add_option("--seed", seed, "problem seed")->capture_default_str();
  app.add_option("--rrt-time", rrt_time_s, "RRT budget per curve (s)")->capture_default_str();
  app.add_flag("--no-rrt", no_rrt, "skip the RRT baseline");
  app.add_option("--method", method, "shooting or collocation")
      ->check(CLI::IsMember({"shooting", "collocation"}))
      ->capture_default_str();
  app.add_option("--clearance-weight", clearance_weight, "alpha_O for needles")
      ->capture_default_str();
  CLI11_PARSE(app, argc, argv);

  const needle::PelvisScene pelvis = needle::MakePelvisScene();
  const needle::ImplantScene implant = needle::MakeImplantScene();
  const needle::NeedleScene pelvis_scene = needle::PrepareScene(pelvis.scene).value();
  const needle::NeedleScene implant_scene = needle::PrepareScene(implant.scene).value();
  needle::NeedleOptions needle_options = needle::PelvisNeedleOptions();
  needle_options.method =
      method == "shooting" ? needle::Method::kShooting : needle::Method::kCollocation;
  needle_options.clearance_weight = clearance_weight;
  const needle::NeedleOptions channel_options = needle::ChannelOptions();
  NeedleRrtOptions rrt;
  rrt.time_limit_s = rrt_time_s;
  std::printf("needle benchmark: seed %llu, method %s, alpha_O %g, RRT budget %g s per curve\n",
              static_cast<unsigned long long>(seed), method.c_str(), clearance_weight, rrt_time_s);

  auto run_family = [&](const std::string& family, int count,
                        const std::function<Outcome(int)>& trajopt,
                        const std::function<Outcome(int)>& baseline) {
    if (count <= 0) return;
    std::vector<Sample> t, b;
    for (int i = 0; i < count; ++i) t.push_back(Timed([&] { return trajopt(i); }));
    Report(family, "trajopt", t);
    if (no_rrt) return;
    for (int i = 0; i < count; ++i) b.push_back(Timed([&] { return baseline(i); }));
    Report(family, "rrt", b);
  };

  auto pelvis_targets = [&](int family, int i, int n) {
    return PelvisTargets(pelvis, seed, family, i, n, 0.006);
  };
  auto needles = [&](const std::vector<Eigen::Vector3d>& targets) {
    std::vector<needle::CurveSpec> specs;
    for (const auto& p : targets) specs.push_back(needle::PelvisNeedle(pelvis, p));
    return specs;
  };
  auto needle_rrt = [&](const std::vector<Eigen::Vector3d>& targets) {
    return Rrt(pelvis_scene, targets, std::vector<std::optional<Eigen::Vector3d>>(targets.size()),
               std::vector<needle::Zone>(targets.size(), pelvis.entry), needle_options, rrt);
  };
  run_family(
      "single", single,
      [&](int i) {
        return TrajOpt(needle::PlanJointly(
            pelvis_scene, needles(pelvis_targets(kSingleNeedle, i, 1)), needle_options));
      },
      [&](int i) { return needle_rrt(pelvis_targets(kSingleNeedle, i, 1)); });
  run_family(
      "five", five,
      [&](int i) {
        return TrajOpt(needle::PlanSequentially(
            pelvis_scene, needles(pelvis_targets(kFiveNeedles, i, 5)), needle_options));
      },
      [&](int i) { return needle_rrt(pelvis_targets(kFiveNeedles, i, 5)); });
  run_family(
      "layout", layouts,
      [&](int i) {
        return TrajOpt(needle::PlanJointly(implant_scene, ChannelLayout(implant, seed, i, 5),
                                           channel_options));
      },
      [&](int i) {
        std::vector<Eigen::Vector3d> roots;
        std::vector<std::optional<Eigen::Vector3d>> directions;
        std::vector<needle::Zone> goals;
        for (const needle::CurveSpec& s : ChannelLayout(implant, seed, i, 5)) {
          roots.push_back(std::get<needle::SphereZone>(s.start).center_m);
          directions.push_back(s.start_direction);
          goals.push_back(s.goal);
        }
        return Rrt(implant_scene, roots, directions, goals, channel_options, rrt);
      });
  return 0;
}
