#include "engine/planning/planner.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <mutex>
#include <thread>

#include <fmt/format.h>

#include "engine/planning/initialization.h"
#include "engine/planning/resolved_request.h"
#include "engine/planning/result_timing.h"
#include "engine/planning/trajectory.h"
#include "engine/planning/trajectory_problem.h"

namespace trajopt::planning {
namespace {

using Clock = std::chrono::steady_clock;

// A plan counts as reaching its goal within this (rad, or m for pose goals).
constexpr double kGoalTolerance = 1e-3;
// Waypoint inits the multi-init portfolio tries after the straight line.
constexpr int kMaxWaypointInits = 16;
// When the optimizer's swept hulls say a trajectory is clear but the
// validator finds a contact between waypoints, the trajectory is re-optimized
// from there with swept sub-segments no longer than these (rad), in turn.
constexpr double kRefinementSubsteps[] = {0.1, 0.03};
// The same when the optimizer stalls with a violation up to this (m): the
// hull of a whole segment can penetrate a small obstacle with its deepest
// point at a fixed end (the goal), where no waypoint can move it; sub-segments
// give the inner states a say.
constexpr double kRefinableViolation = 0.05;

// SCO iterations, QP solves and Newton steps, summed over optimizations.
struct Effort {
  int iterations = 0;
  int qp_solves = 0;
  int qp_iterations = 0;
  Effort& operator+=(const Effort& other) {
    iterations += other.iterations;
    qp_solves += other.qp_solves;
    qp_iterations += other.qp_iterations;
    return *this;
  }
};

// One optimization from one initial trajectory, validated.
struct Attempt {
  sco::ScoResult sco;
  PlanResult result;  // trajectory and checks; timing filled by the caller
  Effort effort;      // over the optimization and its refinements
};

}  // namespace

sco::ScoOptions PlanningScoOptions() {
  sco::ScoOptions options;
  options.ftol = 3e-2;
  options.initial_trust_region = 0.4;
  options.penalty_dominance_stop = 100;
  options.qp.eps_abs = 1e-6;
  options.qp.eps_rel = 1e-6;
  return options;
}

Planner::Planner(std::shared_ptr<const collision::RobotGeometry> robot)
    : robot_(std::move(robot)) {}

StatusOr<std::shared_ptr<const PreparedScene>> PreparedScene::Build(const collision::Scene& scene) {
  auto prepared = std::make_shared<PreparedScene>();
  TRAJOPT_ASSIGN_OR_RETURN(prepared->world, collision::CollisionWorld::FromScene(scene));
  TRAJOPT_ASSIGN_OR_RETURN(prepared->validator, collision::ValidatorScene::Build(scene));
  return std::shared_ptr<const PreparedScene>(std::move(prepared));
}

StatusOr<PlanResult> Planner::Plan(const collision::Scene& scene, const PlanRequest& request,
                                   const ProgressCallback& progress) const {
  const Clock::time_point start_time = Clock::now();
  TRAJOPT_ASSIGN_OR_RETURN(std::shared_ptr<const PreparedScene> prepared,
                           PreparedScene::Build(scene));
  const Clock::duration prepare_time = Clock::now() - start_time;
  TRAJOPT_ASSIGN_OR_RETURN(PlanResult result, Plan(*prepared, request, progress));
  result.total_time += prepare_time;
  return result;
}

StatusOr<PlanResult> Planner::Plan(const PreparedScene& scene, const PlanRequest& request,
                                   const ProgressCallback& progress) const {
  const Clock::time_point start_time = Clock::now();
  const kinematics::RobotModel& model = *robot_->model;
  TRAJOPT_ASSIGN_OR_RETURN(Resolved r, Resolve(model, request));
  const collision::CollisionWorld& world = scene.world;

  const int T = request.num_steps;
  const TrajectoryLayout layout(T, r.group->dofs, r.fixed_q);
  const std::vector<int> active_links = collision::LinksMovedBy(model, r.group->dofs);

  // The portfolio of initial trajectories, in the order they are tried.
  std::vector<Eigen::MatrixXd> inits;
  switch (request.init) {
    case InitKind::kStationary:
      inits.push_back(StationaryTrajectory(request.start, T));
      break;
    case InitKind::kGiven:
      inits.push_back(request.initial_trajectory);
      break;
    case InitKind::kStraightLine:
    case InitKind::kMultiInit:
      inits.push_back(r.goal ? StraightLineTrajectory(request.start, *r.goal, T)
                             : StationaryTrajectory(request.start, T));
      break;
  }
  // Waypoints are sampled only when the first init fails (most problems stop there).
  bool waypoints_added = request.init != InitKind::kMultiInit;
  auto add_waypoint_inits = [&] {
    waypoints_added = true;
    collision::RobotCollisionChecker checker(robot_->collision, &world);
    checker.SetActiveLinks(active_links);
    kinematics::KinematicsState state(model);
    Eigen::VectorXd q;
    const Eigen::VectorXd goal = r.goal ? *r.goal : request.start;
    Eigen::VectorXd x_one(layout.num_group_dofs());
    const TrajectoryLayout single(1, r.group->dofs, r.fixed_q);
    auto collision_free = [&](const Eigen::VectorXd& w) {
      single.FullConfiguration(w, 0, &q);
      kinematics::ForwardKinematics(model, q, &state);
      collision::ContactQuery query;
      query.check_distance_m = request.collision.safety_margin_m + 1e-3;
      query.self = request.collision.self_collision;
      return !checker.InCollision(state, query);
    };
    for (Eigen::VectorXd& w : SampleWaypoints(request.start, goal, r.lower, r.upper,
                                              kMaxWaypointInits, collision_free)) {
      inits.push_back(WaypointTrajectory(request.start, w, goal, T));
    }
  };

  const Clock::time_point deadline = start_time + request.sco.time_limit;
  std::mutex progress_mutex;
  bool cancelled = false;
  long long narrowphase_calls = 0;
  // Summed over every optimization and validation of the portfolio.
  Clock::duration optimize_time{0}, validate_time{0};

  auto optimize = [&](const Eigen::MatrixXd& init, double max_substep) -> StatusOr<Attempt> {
    collision::RobotCollisionChecker checker(robot_->collision, &world);
    checker.SetActiveLinks(active_links);
    sco::Problem problem = BuildProblem(model, request, r, layout, &checker, max_substep);
    sco::ScoOptions options = request.sco;
    options.time_limit =
        std::max(std::chrono::milliseconds(0),
                 std::chrono::duration_cast<std::chrono::milliseconds>(deadline - Clock::now()));
    sco::IterationCallback callback;
    if (progress) {
      callback = [&](const sco::IterationSummary& s) {
        std::lock_guard lock(progress_mutex);
        if (!cancelled && !progress(s)) cancelled = true;
        return !cancelled;
      };
    }
    const Clock::time_point optimize_start = Clock::now();
    TRAJOPT_ASSIGN_OR_RETURN(sco::ScoResult sco_result,
                             sco::Optimize(problem, layout.FromMatrix(init), options, callback));
    const Clock::time_point validate_start = Clock::now();
    Attempt a;
    a.sco = std::move(sco_result);
    a.effort = {static_cast<int>(a.sco.iterations.size()), a.sco.qp_solves, a.sco.qp_iterations};
    PlanResult& out = a.result;
    out.trajectory = layout.ToMatrix(a.sco.x);
    std::vector<Eigen::VectorXd> full(T);
    for (int t = 0; t < T; ++t) layout.FullConfiguration(a.sco.x, t, &full[t]);
    TRAJOPT_ASSIGN_OR_RETURN(
        collision::ValidationResult v,
        request.moving ? ValidateAmongMoving(*robot_, scene, *request.moving, full)
                       : collision::ValidateTrajectory(*robot_->validator, *scene.validator, full));
    const Clock::time_point validate_end = Clock::now();
    out.collision_free = v.collision_free;
    out.within_limits = v.within_limits;
    if (v.first_contact) {
      double time = v.first_contact->time;
      if (request.moving) time = (time - request.moving->start_time_s) / request.moving->step_s;
      out.first_contact =
          Contact{time, v.first_contact->link, v.first_contact->other, v.first_contact->depth_m};
    }
    out.goal_error = GoalError(model, request, r, layout, a.sco.x);
    const bool start_exact = out.trajectory.row(0).transpose() == request.start;
    out.success =
        out.collision_free && out.within_limits && start_exact && out.goal_error <= kGoalTolerance;
    {
      std::lock_guard lock(progress_mutex);
      narrowphase_calls += checker.stats().narrowphase_calls;
      optimize_time += validate_start - optimize_start;
      validate_time += validate_end - validate_start;
    }
    return a;
  };
  auto run = [&](const Eigen::MatrixXd& init) -> StatusOr<Attempt> {
    TRAJOPT_ASSIGN_OR_RETURN(Attempt a, optimize(init, std::numeric_limits<double>::infinity()));
    for (double substep : kRefinementSubsteps) {
      const bool nearly_clear = a.sco.max_violation <= kRefinableViolation;
      const bool stopped = a.sco.termination == sco::Termination::kCancelled ||
                           a.sco.termination == sco::Termination::kTimeLimit;
      if (a.result.success || stopped || !request.collision.continuous || !a.result.first_contact ||
          !nearly_clear) {
        break;
      }
      TRAJOPT_ASSIGN_OR_RETURN(Attempt refined, optimize(a.result.trajectory, substep));
      refined.effort += a.effort;
      a = std::move(refined);
    }
    return a;
  };

  std::optional<Attempt> best;
  int tried = 0;
  Effort effort;
  auto better = [](const Attempt& a, const Attempt& b) {
    if (a.result.success != b.result.success) return a.result.success;
    if (a.result.collision_free != b.result.collision_free) return a.result.collision_free;
    return a.sco.max_violation < b.sco.max_violation;
  };
  size_t next = 0;
  // Set when the time limit ended an attempt or the portfolio with inits
  // left to try.
  bool out_of_time = false;
  while (true) {
    if (next >= inits.size()) {
      if (waypoints_added) break;
      add_waypoint_inits();
      if (next >= inits.size()) break;
    }
    // A batch of up to `threads` inits at once; the earliest success wins, so
    // the answer does not depend on thread timing.
    const size_t batch = std::min<size_t>(request.threads, inits.size() - next);
    std::vector<std::optional<StatusOr<Attempt>>> attempts(batch);
    if (batch == 1) {
      attempts[0] = run(inits[next]);
    } else {
      std::vector<std::thread> threads;
      for (size_t i = 0; i < batch; ++i) {
        threads.emplace_back([&, i] { attempts[i] = run(inits[next + i]); });
      }
      for (auto& th : threads) th.join();
    }
    next += batch;
    bool done = false;
    for (auto& attempt : attempts) {
      if (!attempt->ok()) return attempt->status();
      Attempt& a = **attempt;
      ++tried;
      effort += a.effort;
      out_of_time = out_of_time || a.sco.termination == sco::Termination::kTimeLimit;
      const bool stop = a.result.success || a.sco.termination == sco::Termination::kCancelled ||
                        a.sco.termination == sco::Termination::kTimeLimit;
      if (!best || better(a, *best)) best = std::move(a);
      if (stop) {
        done = true;
        break;
      }
    }
    if (done) break;
    if (Clock::now() >= deadline) {
      out_of_time = next < inits.size() || !waypoints_added;
      break;
    }
  }

  PlanResult result = std::move(best->result);
  const Clock::time_point timing_start = Clock::now();
  TRAJOPT_ASSIGN_OR_RETURN(const Clock::duration blend_validation,
                           TimeResult(*robot_, scene, request, r, &result));
  validate_time += blend_validation;
  const sco::ScoResult& sco_result = best->sco;
  for (int k = 0; k < layout.num_group_dofs(); ++k) {
    result.joint_names.push_back(model.dof_name(r.group->dofs[k]));
  }
  const PathLengths lengths = SplitPathLength(result.trajectory, r.translation);
  result.path_length_rad = lengths.rad;
  result.path_length_m = lengths.m;
  result.termination = sco_result.termination;
  result.message = sco_result.message;
  // A portfolio that was stopped says so, whichever attempt was best: the
  // caller's cancel (through the progress callback) first, then the time
  // limit. The best attempt's own ending follows in the message. (Every
  // thread of the portfolio has been joined.)
  if (cancelled || out_of_time) {
    const sco::Termination stopped =
        cancelled ? sco::Termination::kCancelled : sco::Termination::kTimeLimit;
    if (stopped != result.termination) {
      result.message =
          fmt::format("{} after {} initialization(s); the best one ended: {}",
                      cancelled ? "cancelled" : "out of time", tried, sco_result.message);
      result.termination = stopped;
    }
  }
  result.iterations = effort.iterations;
  result.qp_solves = effort.qp_solves;
  result.qp_iterations = effort.qp_iterations;
  result.inits_tried = tried;
  result.narrowphase_calls = narrowphase_calls;
  result.optimize_time = optimize_time;
  result.validate_time = validate_time;
  result.timing_time = Clock::now() - timing_start - blend_validation;
  for (const auto& v : sco_result.violations) result.violations[v.name] = v.max_violation;
  result.total_time = Clock::now() - start_time;
  return result;
}

}  // namespace trajopt::planning