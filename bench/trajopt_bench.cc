// trajopt-bench: plans every problem of one or more MotionBenchMaker folders
// with each planner asked for and writes one JSON file (per-problem results
// and per-scene summaries, paper Table I style). Problems run one after
// another; --threads is how many threads one plan may use.
//
//   trajopt-bench --robot panda.urdf --srdf panda.srdf --group panda_arm
//     --problems .../box_panda --planner trajopt-multi --planner ompl-rrtconnect
//     --out results.json
//
// With --cells it plans every multi-robot cell (cell.yaml) below the folders
// instead, or as well: tasks in order, each committed, summarized per layout.
//
//   trajopt-bench --cells .../cells_panda --out cells.json
//
// Progress goes to stderr; only the JSON goes to --out.

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <memory>
#include <optional>
#include <regex>
#include <string>
#include <thread>
#include <vector>

#include <fmt/format.h>
#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "bench/ompl_rrtconnect.h"
#include "engine/io/cell_loader.h"
#include "engine/io/moveit_yaml.h"
#include "engine/planning/planner.h"
#include "engine/planning/trajectory.h"

namespace trajopt::bench {
namespace {

using nlohmann::json;
namespace fs = std::filesystem;

constexpr char kTrajOpt[] = "trajopt";
constexpr char kTrajOptMulti[] = "trajopt-multi";
constexpr char kRrtConnect[] = "ompl-rrtconnect";

struct Problem {
  std::string scene;  // the folder's name
  std::string id;     // "0001"
  fs::path scene_file, request_file;
};

// TrajOpt's results are sampled this often, so that TimingFaults sees the
// motion between waypoints too.
constexpr double kCheckedControlPeriod = 0.005;

// One planner's answer to one problem.
struct Outcome {
  std::string scene, problem, planner;
  bool success = false, collision_free = false;
  double time_s = 0, validate_time_s = 0;
  // Every planner's path measured alike: over the rotational DOFs (rad) and
  // the translations (m: a base's x, y, z, prismatic joints) apart.
  double path_length_rad = 0, path_length_m = 0;
  // The motion's duration, every planner's path timed by the same
  // time-optimal parameterization (planning::TimeGroupPath).
  double duration_s = 0, timing_time_s = 0;
  std::vector<std::string> timing_faults;  // TrajOpt's timed points, checked
  // Process CPU time of the plan call: unlike time_s, immune to the
  // preemption of a shared machine (with --threads 1 it is the plan's).
  double cpu_time_s = 0;
  int iterations = 0, qp_solves = 0, qp_iterations = 0;
  std::string termination;
  std::string message;  // how the plan ended, in words (trajopt only)
  std::optional<std::string> error;
  double goal_error = 0;
  int inits_tried = 0;
  json first_contact;  // the validator's, when it found one
  json ompl;           // ompl-rrtconnect only: where its time went
};

// The sceneNNNN.yaml / requestNNNN.yaml pairs of `dir`, by id. A scene
// without its request is still listed: it is reported as an error.
std::vector<Problem> ListProblems(const fs::path& dir) {
  std::vector<Problem> problems;
  const std::regex scene_name(R"(scene(\d+)\.yaml)");
  for (const auto& entry : fs::directory_iterator(dir)) {
    std::smatch match;
    const std::string name = entry.path().filename().string();
    if (!std::regex_match(name, match, scene_name)) continue;
    problems.push_back(
        {.scene = dir.filename().string(),
         .id = match[1],
         .scene_file = entry.path(),
         .request_file = dir / fmt::format("request{}.yaml", std::string(match[1]))});
  }
  std::sort(problems.begin(), problems.end(),
            [](const Problem& a, const Problem& b) { return a.id < b.id; });
  return problems;
}

std::string CpuModel() {
  std::ifstream cpuinfo("/proc/cpuinfo");
  std::string line;
  while (std::getline(cpuinfo, line)) {
    if (line.rfind("model name", 0) == 0) {
      const size_t colon = line.find(':');
      if (colon != std::string::npos) return line.substr(line.find_first_not_of(' ', colon + 1));
    }
  }
  return "unknown";
}

// `git rev-parse HEAD` of the source tree the binary was built from, with
// "-dirty" when tracked files differ; "" when git or the tree is absent.
std::string GitCommit() {
  const auto run = [](const std::string& command) {
    std::string out;
    if (FILE* pipe = popen(command.c_str(), "r")) {
      char buffer[256];
      while (fgets(buffer, sizeof buffer, pipe) != nullptr) out += buffer;
      if (pclose(pipe) != 0) return std::string();
    }
    while (!out.empty() && std::isspace(static_cast<unsigned char>(out.back()))) out.pop_back();
    return out;
  };
  const std::string git = fmt::format("git -C '{}' ", TRAJOPT_SOURCE_DIR);
  std::string sha = run(git + "rev-parse HEAD 2>/dev/null");
  if (!sha.empty() && !run(git + "status --porcelain --untracked-files=no 2>/dev/null").empty()) {
    sha += "-dirty";
  }
  return sha;
}

// Nearest-rank percentile of a non-empty sample.
double Percentile(std::vector<double> values, double p) {
  std::sort(values.begin(), values.end());
  const size_t rank = static_cast<size_t>(std::ceil(p * values.size()));
  return values[std::clamp<size_t>(rank, 1, values.size()) - 1];
}

double Mean(const std::vector<double>& values) {
  double sum = 0;
  for (double v : values) sum += v;
  return values.empty() ? 0 : sum / values.size();
}

json ToJson(const Outcome& o) {
  json j = {{"scene", o.scene},
            {"problem", o.problem},
            {"planner", o.planner},
            {"success", o.success},
            {"collision_free", o.collision_free},
            {"time_s", o.time_s},
            {"cpu_time_s", o.cpu_time_s},
            {"validate_time_s", o.validate_time_s},
            {"path_length_rad", o.path_length_rad},
            {"path_length_m", o.path_length_m},
            {"duration_s", o.duration_s},
            {"timing_time_s", o.timing_time_s},
            {"timing_faults", o.timing_faults},
            {"iterations", o.iterations},
            {"qp_solves", o.qp_solves},
            {"qp_iterations", o.qp_iterations},
            {"termination", o.termination},
            {"message", o.message},
            {"goal_error", o.goal_error},
            {"inits_tried", o.inits_tried}};
  if (o.error) j["error"] = *o.error;
  if (!o.ompl.is_null()) j["ompl"] = o.ompl;
  if (!o.first_contact.is_null()) j["first_contact"] = o.first_contact;
  return j;
}

// Summaries per (scene, planner) and per planner over all scenes ("all").
// Times are over every problem planned without error (failures cost time
// too); path lengths over the successful ones. The normalized length of a
// success is its length over the shortest successful length any planner of
// this run found for that problem (paper Table I).
json Summaries(const std::vector<Outcome>& outcomes, const std::vector<std::string>& scenes,
               const std::vector<std::string>& planners) {
  std::map<std::pair<std::string, std::string>, double> shortest;
  for (const Outcome& o : outcomes) {
    if (!o.success) continue;
    auto [it, inserted] = shortest.emplace(std::pair{o.scene, o.problem}, o.path_length_rad);
    if (!inserted) it->second = std::min(it->second, o.path_length_rad);
  }
  json rows = json::array();
  std::vector<std::string> all_scenes = scenes;
  all_scenes.push_back("all");
  for (const std::string& scene : all_scenes) {
    for (const std::string& planner : planners) {
      int count = 0, successes = 0;
      std::vector<double> times, cpu_times, lengths, lengths_m, normalized, durations,
          timing_shares;
      for (const Outcome& o : outcomes) {
        if (o.planner != planner || (scene != "all" && o.scene != scene)) continue;
        ++count;
        if (!o.error) {
          times.push_back(o.time_s);
          cpu_times.push_back(o.cpu_time_s);
          if (o.time_s > 0) timing_shares.push_back(o.timing_time_s / o.time_s);
        }
        if (!o.success) continue;
        ++successes;
        lengths.push_back(o.path_length_rad);
        lengths_m.push_back(o.path_length_m);
        durations.push_back(o.duration_s);
        const double best = shortest.at({o.scene, o.problem});
        normalized.push_back(best > 0 ? o.path_length_rad / best : 1.0);
      }
      json row = {{"scene", scene},
                  {"planner", planner},
                  {"count", count},
                  {"success_rate", count > 0 ? static_cast<double>(successes) / count : 0.0},
                  {"mean_path_length_rad", Mean(lengths)},
                  {"mean_path_length_m", Mean(lengths_m)},
                  {"mean_duration_s", Mean(durations)},
                  {"mean_timing_share", Mean(timing_shares)},
                  {"mean_normalized_length", Mean(normalized)}};
      row["median_time_s"] = times.empty() ? 0.0 : Percentile(times, 0.5);
      row["mean_time_s"] = Mean(times);
      row["p95_time_s"] = times.empty() ? 0.0 : Percentile(times, 0.95);
      row["median_cpu_time_s"] = cpu_times.empty() ? 0.0 : Percentile(cpu_times, 0.5);
      row["mean_cpu_time_s"] = Mean(cpu_times);
      row["p95_cpu_time_s"] = cpu_times.empty() ? 0.0 : Percentile(cpu_times, 0.95);
      rows.push_back(std::move(row));
    }
  }
  return rows;
}

// Warms the allocator and the caches before timing starts, with a trivial
// plan from the default configuration to itself in an empty scene.
Status WarmUp(const planning::Planner& planner, const kinematics::RobotModel& model,
              const std::string& group_name) {
  const kinematics::Group* group = model.FindGroup(group_name);
  if (group == nullptr) {
    return InvalidArgument("UNKNOWN_GROUP", fmt::format("--group: robot '{}' has no group '{}'",
                                                        model.name(), group_name));
  }
  planning::PlanRequest request;
  request.group = group_name;
  request.start.resize(group->dofs.size());
  for (size_t k = 0; k < group->dofs.size(); ++k) {
    request.start[k] = model.default_configuration()[group->dofs[k]];
  }
  request.goal = planning::JointGoal{request.start};
  request.init = planning::InitKind::kStraightLine;
  return planner.Plan(collision::Scene{}, request).status();
}

class Runner {
 public:
  // Both planners share the robot's one geometry.
  Runner(const std::shared_ptr<const collision::RobotGeometry>& robot, std::string group,
         int threads, std::optional<double> length_scale_m, const RrtConnectOptions& rrt_options)
      : model_(robot->model),
        group_(std::move(group)),
        threads_(threads),
        length_scale_m_(length_scale_m),
        rrt_options_(rrt_options),
        trajopt_(robot),
        rrt_connect_(robot) {}

  Status Init() { return WarmUp(trajopt_, *model_, group_); }

  // Plans one problem with one planner; a problem that cannot be read or
  // planned is an outcome with `error`, never a success.
  Outcome Run(const Problem& p, const std::string& planner) {
    Outcome o;
    o.scene = p.scene;
    o.problem = p.id;
    o.planner = planner;
    Status status = RunInto(p, planner, &o);
    if (!status.ok()) {
      o.success = false;
      o.error = std::string(status.message());
      o.termination = "error";
    }
    return o;
  }

 private:
  Status RunInto(const Problem& p, const std::string& planner, Outcome* o) {
    TRAJOPT_ASSIGN_OR_RETURN(collision::Scene scene,
                             io::LoadPlanningSceneYaml(p.scene_file.string()));
    TRAJOPT_ASSIGN_OR_RETURN(io::MotionPlanRequest mpr,
                             io::LoadMotionPlanRequestYaml(p.request_file.string()));
    if (mpr.group_name != group_) {
      return InvalidArgument(
          "GROUP_MISMATCH",
          fmt::format("{}: group_name '{}' is not --group '{}'", p.request_file.filename().string(),
                      mpr.group_name, group_));
    }
    TRAJOPT_ASSIGN_OR_RETURN(planning::PlanRequest request,
                             io::ToPlanRequest(mpr, *model_, p.request_file.filename().string()));
    request.threads = threads_;
    request.length_scale_m = length_scale_m_;
    const std::clock_t cpu_start = std::clock();
    auto cpu_seconds = [&] {
      return static_cast<double>(std::clock() - cpu_start) / CLOCKS_PER_SEC;
    };
    if (planner == kRrtConnect) {
      TRAJOPT_ASSIGN_OR_RETURN(RrtConnectResult r, rrt_connect_.Plan(scene, request, rrt_options_));
      o->cpu_time_s = cpu_seconds();
      Fill(r.plan, o);
      o->termination = r.status;
      o->ompl = json{{"solve_time_s", r.solve_time.count()},
                     {"simplify_time_s", r.simplify_time.count()},
                     {"states_checked", r.states_checked}};
      return Status();
    }
    request.init =
        planner == kTrajOpt ? planning::InitKind::kStraightLine : planning::InitKind::kMultiInit;
    request.timing.control_period_s = kCheckedControlPeriod;
    TRAJOPT_ASSIGN_OR_RETURN(planning::PlanResult r, trajopt_.Plan(scene, request));
    o->cpu_time_s = cpu_seconds();
    Fill(r, o);
    o->timing_faults = TimingFaults(r, *model_, group_);
    o->termination = sco::ToString(r.termination);
    o->message = r.message;
    return Status();
  }

  // The timed motion checked point by point: velocities and accelerations
  // within the limits (1e-6 relative), times strictly increasing, rest at
  // both ends, and positions consistent with the velocities (trapezoid rule
  // between points). Returns the faults found, in words.
  static std::vector<std::string> TimingFaults(const planning::PlanResult& r,
                                               const kinematics::RobotModel& model,
                                               const std::string& group_name) {
    std::vector<std::string> faults;
    const planning::TimedPoints& p = r.timed;
    const auto& dofs = model.FindGroup(group_name)->dofs;
    const int n = static_cast<int>(p.time_from_start_s.size());
    if (n == 0) return {"no timed points"};
    if (p.velocities.row(0).norm() > 1e-9 || p.velocities.row(n - 1).norm() > 1e-9) {
      faults.push_back("not at rest at both ends");
    }
    for (int i = 0; i < n; ++i) {
      if (i > 0 && !(p.time_from_start_s[i] > p.time_from_start_s[i - 1])) {
        faults.push_back(fmt::format("time {} does not increase", i));
      }
      for (size_t k = 0; k < dofs.size(); ++k) {
        const int c = static_cast<int>(k);
        const double v = model.velocity_limits()(dofs[k]);
        const double v_max = std::isfinite(v) ? v : planning::kDefaultMaxVelocity;
        if (std::abs(p.velocities(i, c)) > v_max * (1 + 1e-6)) {
          faults.push_back(fmt::format("point {} joint {}: velocity {}", i, k, p.velocities(i, c)));
        }
        if (std::abs(p.accelerations(i, c)) > planning::kDefaultMaxAcceleration * (1 + 1e-6)) {
          faults.push_back(
              fmt::format("point {} joint {}: acceleration {}", i, k, p.accelerations(i, c)));
        }
      }
      if (i == 0) continue;
      const double dt = p.time_from_start_s[i] - p.time_from_start_s[i - 1];
      const Eigen::VectorXd dq = p.positions.row(i) - p.positions.row(i - 1);
      const Eigen::VectorXd dq_v =
          0.5 * dt * (p.velocities.row(i) + p.velocities.row(i - 1)).transpose();
      // The trapezoid rule is exact under constant acceleration; a jump of
      // at most 2 a_max inside the interval costs it a_max dt^2 / 4.
      const double tolerance = 1e-9 + 0.5 * planning::kDefaultMaxAcceleration * dt * dt;
      if ((dq - dq_v).lpNorm<Eigen::Infinity>() > tolerance) {
        faults.push_back(fmt::format("point {}: positions and velocities disagree", i));
      }
    }
    return faults;
  }

  void Fill(const planning::PlanResult& r, Outcome* o) const {
    o->success = r.success;
    o->collision_free = r.collision_free;
    o->time_s = r.total_time.count();
    o->validate_time_s = r.validate_time.count();
    const planning::PathLengths lengths = planning::SplitPathLength(
        r.trajectory, planning::TranslationDofs(*model_, model_->FindGroup(group_)->dofs));
    o->path_length_rad = lengths.rad;
    o->path_length_m = lengths.m;
    o->duration_s = r.duration_s;
    o->timing_time_s = r.timing_time.count();
    o->iterations = r.iterations;
    o->qp_solves = r.qp_solves;
    o->qp_iterations = r.qp_iterations;
    o->goal_error = r.goal_error;
    o->inits_tried = r.inits_tried;
    if (r.first_contact) {
      o->first_contact = {{"time", r.first_contact->time},
                          {"link", r.first_contact->link},
                          {"other", r.first_contact->other},
                          {"depth_m", r.first_contact->depth_m}};
    }
  }

  std::shared_ptr<const kinematics::RobotModel> model_;
  std::string group_;
  int threads_;
  std::optional<double> length_scale_m_;  // unset: the planner's default
  RrtConnectOptions rrt_options_;
  planning::Planner trajopt_;
  RrtConnectPlanner rrt_connect_;
};

int WriteResults(const json& results, const std::string& path) {
  std::ofstream out(path);
  out << results.dump(2) << "\n";
  if (!out) {
    std::cerr << "trajopt-bench: cannot write " << path << "\n";
    return 1;
  }
  return 0;
}

// --cells: every cell.yaml below the folders, its tasks planned in order
// and committed (io::PlanCellTasks), timed per task (planning and the
// commit's check), summarized per layout (the folder above the cell's).
struct CellOutcome {
  std::string layout, cell;
  int tasks = 0, successes = 0;
  int goal_blocked =
      0;  // failures where another robot passes the goal later: prioritized planning's
  bool timeline_clear =
      true;  // every robot against every other over the whole timeline, afterwards
  std::vector<double> task_times_s, task_cpu_times_s;
  std::vector<std::string> failures;  // "task i: why"
  std::optional<std::string> error;
};

CellOutcome RunCell(const fs::path& file) {
  CellOutcome o;
  o.cell = file.parent_path().filename().string();
  o.layout = file.parent_path().parent_path().filename().string();
  auto spec = io::LoadCellYaml(file.string());
  if (!spec.ok()) {
    o.error = spec.status().ToString();
    return o;
  }
  auto loaded = io::BuildCell(*spec);
  if (!loaded.ok()) {
    o.error = loaded.status().ToString();
    return o;
  }
  o.tasks = static_cast<int>(loaded->tasks.size());
  auto last = std::chrono::steady_clock::now();
  std::clock_t last_cpu = std::clock();
  auto results = io::PlanCellTasks(&*loaded, [&](int i, const planning::CellTaskResult& r) {
    const auto now = std::chrono::steady_clock::now();
    const std::clock_t now_cpu = std::clock();
    o.task_times_s.push_back(std::chrono::duration<double>(now - last).count());
    o.task_cpu_times_s.push_back(static_cast<double>(now_cpu - last_cpu) / CLOCKS_PER_SEC);
    last = now;
    last_cpu = now_cpu;
    o.successes += r.plan.success;
    o.goal_blocked += !r.plan.success && r.plan.message.starts_with("the goal is blocked");
    if (!r.plan.success) {
      o.failures.push_back(fmt::format(
          "task {}: {} ({}){}", i, r.plan.message, sco::ToString(r.plan.termination),
          r.plan.first_contact ? fmt::format(", contact {} with {}", r.plan.first_contact->link,
                                             r.plan.first_contact->other)
                               : ""));
    }
  });
  if (!results.ok()) {
    o.error = results.status().ToString();
    return o;
  }
  const planning::Cell& cell = *loaded->cell;
  for (int r = 0; r < static_cast<int>(cell.robots().size()); ++r) {
    auto v = cell.ValidateTimeline(r, cell.timeline(r), 0.0);
    o.timeline_clear = o.timeline_clear && v.ok() && v->collision_free;
  }
  return o;
}

json CellSummary(const std::vector<const CellOutcome*>& cells, const std::string& layout) {
  int tasks = 0, successes = 0, all = 0, blocked = 0, clear = 0, errors = 0;
  std::vector<double> times, cpu_times;
  for (const CellOutcome* c : cells) {
    tasks += c->tasks;
    successes += c->successes;
    all += !c->error && c->successes == c->tasks;
    blocked += c->goal_blocked;
    clear += !c->error && c->timeline_clear;
    errors += c->error.has_value();
    times.insert(times.end(), c->task_times_s.begin(), c->task_times_s.end());
    cpu_times.insert(cpu_times.end(), c->task_cpu_times_s.begin(), c->task_cpu_times_s.end());
  }
  const double n = std::max<size_t>(1, cells.size());
  return {{"layout", layout},
          {"cells", cells.size()},
          {"tasks", tasks},
          {"task_success_rate", tasks ? static_cast<double>(successes) / tasks : 0.0},
          {"cell_success_rate", all / n},
          {"failures_goal_blocked", blocked},
          {"timeline_clear_rate", clear / n},
          {"errors", errors},
          {"median_task_time_s", times.empty() ? 0.0 : Percentile(times, 0.5)},
          {"mean_task_time_s", Mean(times)},
          {"p95_task_time_s", times.empty() ? 0.0 : Percentile(times, 0.95)},
          {"median_task_cpu_time_s", cpu_times.empty() ? 0.0 : Percentile(cpu_times, 0.5)}};
}

json RunCells(const std::vector<std::string>& dirs) {
  std::vector<fs::path> files;
  for (const std::string& dir : dirs) {
    for (const auto& entry : fs::recursive_directory_iterator(dir)) {
      if (entry.path().filename() == "cell.yaml") files.push_back(entry.path());
    }
  }
  std::sort(files.begin(), files.end());
  std::vector<CellOutcome> outcomes;
  for (size_t i = 0; i < files.size(); ++i) {
    outcomes.push_back(RunCell(files[i]));
    const CellOutcome& o = outcomes.back();
    std::cerr << fmt::format("[{}/{}] {}/{} {}/{} tasks{}{}\n", i + 1, files.size(), o.layout,
                             o.cell, o.successes, o.tasks, o.timeline_clear ? "" : " CONTACT",
                             o.error ? "  error: " + *o.error : "");
  }
  json out;
  out["cells"] = json::array();
  std::map<std::string, std::vector<const CellOutcome*>> by_layout;
  std::vector<const CellOutcome*> every;
  for (const CellOutcome& o : outcomes) {
    by_layout[o.layout].push_back(&o);
    every.push_back(&o);
    json row = {{"layout", o.layout},
                {"cell", o.cell},
                {"tasks", o.tasks},
                {"successes", o.successes},
                {"goal_blocked", o.goal_blocked},
                {"timeline_clear", o.timeline_clear},
                {"task_times_s", o.task_times_s},
                {"failures", o.failures}};
    if (o.error) row["error"] = *o.error;
    out["cells"].push_back(row);
  }
  out["summary"] = json::array();
  for (const auto& [layout, cells] : by_layout)
    out["summary"].push_back(CellSummary(cells, layout));
  out["summary"].push_back(CellSummary(every, "all"));
  for (const json& row : out["summary"]) {
    std::cerr << fmt::format(
        "cells {:<6} n={:<4} tasks {:<4} task success {:.3f}  cells all ok {:.3f}  goal-blocked "
        "failures {}  timeline clear {:.3f}  median {:.4f} s  mean {:.4f} s  p95 {:.4f} s\n",
        row["layout"].get<std::string>(), row["cells"].get<int>(), row["tasks"].get<int>(),
        row["task_success_rate"].get<double>(), row["cell_success_rate"].get<double>(),
        row["failures_goal_blocked"].get<int>(), row["timeline_clear_rate"].get<double>(),
        row["median_task_time_s"].get<double>(), row["mean_task_time_s"].get<double>(),
        row["p95_task_time_s"].get<double>());
  }
  return out;
}

int Main(int argc, char** argv) {
  CLI::App app{"Plans MotionBenchMaker problem folders and writes one results JSON."};
  std::string urdf, srdf, group = "panda_arm", out_path, filter;
  std::vector<std::string> dirs, planners;
  int threads = 1, limit = 0;
  double length_scale_m = 0;
  RrtConnectOptions rrt_options;
  std::vector<std::string> cell_dirs;
  auto* robot_option = app.add_option("--robot", urdf, "robot URDF")->check(CLI::ExistingFile);
  auto* srdf_option = app.add_option("--srdf", srdf, "robot SRDF")->check(CLI::ExistingFile);
  app.add_option("--group", group, "planning group")->capture_default_str();
  auto* problems_option = app.add_option("--problems", dirs, "an MBM problem folder (repeatable)")
                              ->check(CLI::ExistingDirectory);
  auto* planner_option = app.add_option("--planner", planners,
                                        "trajopt, trajopt-multi or ompl-rrtconnect (repeatable)")
                             ->check(CLI::IsMember({kTrajOpt, kTrajOptMulti, kRrtConnect}));
  app.add_option("--cells", cell_dirs,
                 "a folder of multi-robot cells (cell.yaml below it; repeatable)")
      ->check(CLI::ExistingDirectory);
  // MBM problems need a robot and planners; cells bring their own robots
  // (and run in the same process, for ratios between the two).
  problems_option->needs(robot_option, srdf_option, planner_option);
  app.add_option("--threads", threads, "threads one plan may use")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  app.add_option("--limit", limit, "plan only the first N problems of each folder (0: all)")
      ->check(CLI::NonNegativeNumber);
  app.add_option("--length-scale-m", length_scale_m,
                 "metres that count as one radian in TrajOpt's costs and trust region (0: the "
                 "group's reach, planning::DefaultLengthScale)")
      ->capture_default_str()
      ->check(CLI::NonNegativeNumber);
  app.add_option("--filter", filter, "plan only problems whose '<scene>/<id>' matches this regex");
  app.add_option("--out", out_path, "results JSON")->required();
  app.add_option("--ompl-time-limit", rrt_options.time_limit_s,
                 "ompl-rrtconnect: seconds for planning plus simplification")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  app.add_option("--ompl-resolution", rrt_options.motion_resolution_rad,
                 "ompl-rrtconnect: joint-space distance (rad) between states checked on an edge")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  CLI11_PARSE(app, argc, argv);

  std::optional<std::regex> filter_regex;
  try {
    if (!filter.empty()) filter_regex.emplace(filter);
  } catch (const std::regex_error& e) {
    std::cerr << "trajopt-bench: --filter: " << e.what() << "\n";
    return 2;
  }

  if (dirs.empty() && cell_dirs.empty()) {
    std::cerr << "trajopt-bench: give --problems or --cells\n";
    return 2;
  }
  json results;
  results["machine"] = {{"cpu_model", CpuModel()}, {"cores", std::thread::hardware_concurrency()}};
  results["commit"] = GitCommit();
  if (!cell_dirs.empty()) results["cells"] = RunCells(cell_dirs);
  if (dirs.empty()) return WriteResults(results, out_path);

  auto source = kinematics::RobotSourceFromFiles(urdf, srdf);
  if (!source.ok()) {
    std::cerr << "trajopt-bench: " << source.status().message() << "\n";
    return 1;
  }
  auto model = kinematics::RobotModel::Load(*source);
  if (!model.ok()) {
    std::cerr << "trajopt-bench: " << model.status().message() << "\n";
    return 1;
  }
  auto robot = collision::RobotGeometry::Build(*model);
  if (!robot.ok()) {
    std::cerr << "trajopt-bench: " << robot.status().message() << "\n";
    return 1;
  }

  std::vector<Problem> problems;
  std::vector<std::string> scenes;
  for (const std::string& dir : dirs) {
    fs::path folder = fs::path(dir).lexically_normal();
    if (folder.filename().empty()) folder = folder.parent_path();  // "dir/" names "dir"
    std::vector<Problem> listed = ListProblems(folder);
    int taken = 0;
    for (Problem& p : listed) {
      if (limit > 0 && taken >= limit) break;
      if (filter_regex && !std::regex_search(p.scene + "/" + p.id, *filter_regex)) continue;
      ++taken;
      problems.push_back(std::move(p));
    }
    if (taken > 0) scenes.push_back(problems.back().scene);
  }
  if (problems.empty()) {
    std::cerr << "trajopt-bench: no problems (sceneNNNN.yaml) found or selected\n";
    return 1;
  }

  std::optional<double> requested_scale;
  if (length_scale_m > 0) requested_scale = length_scale_m;
  Runner runner(*robot, group, threads, requested_scale, rrt_options);
  if (Status status = runner.Init(); !status.ok()) {
    std::cerr << "trajopt-bench: " << status.message() << "\n";
    return 1;
  }

  std::vector<Outcome> outcomes;
  std::map<std::string, int> successes;
  for (size_t i = 0; i < problems.size(); ++i) {
    for (const std::string& planner : planners) {
      Outcome o = runner.Run(problems[i], planner);
      successes[planner] += o.success;
      std::cerr << fmt::format(
          "[{}/{}] {}/{} {:<15} {} {:8.4f} s {:7.3f} rad {:6.3f} m  {} (success so far {:.3f})\n",
          i + 1, problems.size(), o.scene, o.problem, planner, o.success ? "ok  " : "FAIL",
          o.time_s, o.path_length_rad, o.path_length_m, o.error ? *o.error : o.termination,
          static_cast<double>(successes[planner]) / (i + 1));
      outcomes.push_back(std::move(o));
    }
  }

  results["robot"] = urdf;
  results["group"] = group;
  results["threads_per_plan"] = threads;
  results["length_scale_m"] =
      requested_scale ? *requested_scale
                      : planning::DefaultLengthScale(**model, (*model)->FindGroup(group)->dofs);
  results["ompl"] = {{"time_limit_s", rrt_options.time_limit_s},
                     {"motion_resolution_rad", rrt_options.motion_resolution_rad}};
  results["problems"] = json::array();
  for (const Outcome& o : outcomes) results["problems"].push_back(ToJson(o));
  results["summary"] = Summaries(outcomes, scenes, planners);

  if (int written = WriteResults(results, out_path); written != 0) return written;
  for (const json& row : results["summary"]) {
    std::cerr << fmt::format(
        "{:<24} {:<15} n={:<4} success {:.3f}  median {:.4f} s  mean {:.4f} s  p95 {:.4f} s  "
        "length {:.3f} rad {:.3f} m  normalized {:.3f}  duration {:.3f} s\n",
        row["scene"].get<std::string>(), row["planner"].get<std::string>(), row["count"].get<int>(),
        row["success_rate"].get<double>(), row["median_time_s"].get<double>(),
        row["mean_time_s"].get<double>(), row["p95_time_s"].get<double>(),
        row["mean_path_length_rad"].get<double>(), row["mean_path_length_m"].get<double>(),
        row["mean_normalized_length"].get<double>(), row["mean_duration_s"].get<double>());
  }
  return 0;
}

}  // namespace
}  // namespace trajopt::bench

int main(int argc, char** argv) { return trajopt::bench::Main(argc, argv); }
