#include "engine/planning/humanoid_planner.h"

#include <time.h>

#include <algorithm>
#include <cmath>
#include <iterator>
#include <limits>

#include <fmt/format.h>

#include "engine/common/se3.h"
#include "engine/kinematics/center_of_mass.h"
#include "engine/planning/humanoid_terms.h"
#include "engine/planning/initialization.h"
#include "engine/planning/kinematic_terms.h"
#include "engine/planning/resolved_request.h"
#include "engine/planning/result_timing.h"
#include "engine/planning/trajectory_problem.h"

namespace trajopt::planning {
namespace {

using Clock = std::chrono::steady_clock;

// What a phase's success holds its planted links and targets to.
constexpr double kHoldToleranceM = 1e-3;
constexpr double kHoldToleranceRad = 1e-2;
constexpr double kTargetTolerance = 1e-3;
// States checked for stability between consecutive waypoints (linear in
// joint space, as the validator sweeps them).
constexpr int kInterpolatedStates = 4;

std::chrono::duration<double> ThreadCpuTime() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return std::chrono::duration<double>(static_cast<double>(ts.tv_sec) + ts.tv_nsec * 1e-9);
}

Status BadField(const std::string& field, std::string_view reason, const std::string& message) {
  return InvalidField(field, reason, fmt::format("HumanoidRequest.{}: {}", field, message));
}

struct ResolvedPhase {
  std::vector<int> support, final_support;
  std::vector<int> target_links, target_steps;
};

struct ResolvedHumanoid {
  Resolved shared;
  std::vector<ResolvedPhase> phases;
};

StatusOr<std::vector<int>> FindLinks(const kinematics::RobotModel& model,
                                     const std::vector<std::string>& names,
                                     const std::string& field) {
  std::vector<int> links;
  for (const std::string& name : names) {
    const auto link = model.FindLink(name);
    if (!link) return BadField(field, "UNKNOWN_LINK", fmt::format("no link named '{}'", name));
    if (model.links()[*link].contact_points_L.empty()) {
      return BadField(field, "NO_CONTACT_POINTS",
                      fmt::format("link '{}' has no contact points (zero-radius collision "
                                  "spheres) to stand on",
                                  name));
    }
    links.push_back(*link);
  }
  return links;
}

// The support polygon of `links` at `state`, its errors marked with `field`.
StatusOr<SupportPolygon> PolygonOf(const kinematics::RobotModel& model,
                                   const kinematics::KinematicsState& state,
                                   const std::vector<int>& links, const std::string& field) {
  auto polygon = MakeSupportPolygon(SupportPoints(model, state, links));
  if (!polygon.ok()) {
    return BadField(field, ReasonOf(polygon.status()), std::string(polygon.status().message()));
  }
  return polygon;
}

StatusOr<ResolvedHumanoid> ResolveHumanoid(const kinematics::RobotModel& model,
                                           const HumanoidRequest& request) {
  ResolvedHumanoid out;
  // The shared settings are a PlanRequest's; the phases' targets are terms
  // of their own, so a stationary goal stands in for Resolve's goal.
  PlanRequest plan = request.plan;
  plan.goal = JointGoal{plan.start};
  plan.init = InitKind::kStationary;
  auto shared = Resolve(model, plan);
  if (!shared.ok()) {
    return WithField(shared.status(), "plan." + FieldOf(shared.status()));
  }
  out.shared = *std::move(shared);
  out.shared.goal.reset();
  if (kinematics::TotalMass(model) <= 0) {
    return BadField("plan.group", "NO_INERTIALS",
                    fmt::format("robot '{}' has no link with a mass: no centre of mass to "
                                "keep over the support",
                                model.name()));
  }
  if (!(request.stability_margin_m >= 0 && request.stability_margin_m < 0.5)) {
    return BadField("stability_margin_m", "INVALID_MARGIN",
                    fmt::format("= {}; must be in [0, 0.5) m", request.stability_margin_m));
  }
  if (request.nominal_posture.size() != 0 &&
      request.nominal_posture.size() != static_cast<int>(out.shared.group->dofs.size())) {
    return BadField("nominal_posture", "JOINT_COUNT_MISMATCH",
                    fmt::format("has {} values; the group has {} joints",
                                request.nominal_posture.size(), out.shared.group->dofs.size()));
  }
  if (std::any_of(request.nominal_posture.begin(), request.nominal_posture.end(),
                  [](double v) { return std::isinf(v); })) {
    return BadField("nominal_posture", "NON_FINITE_VALUE", "has an infinite value");
  }
  if (!(request.posture_coeff >= 0 && request.posture_coeff <= kMaxWeight)) {
    return BadField("posture_coeff", "INVALID_WEIGHT",
                    fmt::format("is {}; must be in [0, {:g}]", request.posture_coeff, kMaxWeight));
  }
  if (request.phases.empty()) return BadField("phases", "NO_PHASES", "has no phase");
  if (request.phases.size() > static_cast<size_t>(kMaxHumanoidPhases)) {
    return BadField(
        "phases", "TOO_MANY_PHASES",
        fmt::format("has {} phases; at most {}", request.phases.size(), kMaxHumanoidPhases));
  }
  const int T = request.plan.num_steps;
  for (size_t i = 0; i < request.phases.size(); ++i) {
    const HumanoidPhase& phase = request.phases[i];
    const std::string prefix = fmt::format("phases[{}].", i);
    ResolvedPhase rp;
    if (phase.support_links.empty()) {
      return BadField(prefix + "support_links", "NO_SUPPORT_LINKS",
                      "a phase needs a link to stand on");
    }
    TRAJOPT_ASSIGN_OR_RETURN(rp.support,
                             FindLinks(model, phase.support_links, prefix + "support_links"));
    TRAJOPT_ASSIGN_OR_RETURN(rp.final_support, FindLinks(model, phase.final_support_links,
                                                         prefix + "final_support_links"));
    for (size_t k = 0; k < rp.final_support.size(); ++k) {
      if (std::find(rp.support.begin(), rp.support.end(), rp.final_support[k]) ==
          rp.support.end()) {
        return BadField(prefix + "final_support_links", "FINAL_SUPPORT_NOT_PLANTED",
                        fmt::format("'{}' is not one of the phase's support links",
                                    phase.final_support_links[k]));
      }
    }
    for (const PoseTarget& target : phase.targets) {
      const auto link = model.FindLink(target.pose.link);
      if (!link) {
        return BadField(prefix + "targets.link", "UNKNOWN_LINK",
                        fmt::format("no link named '{}'", target.pose.link));
      }
      const int step = target.step == -1 ? T - 1 : target.step;
      if (step < 1 || step > T - 1) {
        return BadField(prefix + "targets.step", "INVALID_STEP",
                        fmt::format("= {}; must be in [1, num_steps - 1 = {}] or -1 (the last)",
                                    target.step, T - 1));
      }
      TRAJOPT_RETURN_IF_ERROR(
          WithField(ValidatePose(target.pose.X_WT, "HumanoidRequest." + prefix + "targets.X_WT"),
                    prefix + "targets.X_WT"));
      for (const Eigen::Vector3d& weights :
           {target.pose.position_weights, target.pose.rotation_weights}) {
        if (!(weights.minCoeff() >= 0 && weights.maxCoeff() <= kMaxWeight)) {
          return BadField(prefix + "targets.weights", "INVALID_WEIGHT",
                          fmt::format("must be in [0, {:g}]", kMaxWeight));
        }
      }
      rp.target_links.push_back(*link);
      rp.target_steps.push_back(step);
    }
    out.phases.push_back(std::move(rp));
  }
  // The start must stand: the first phase's COM starts over its support.
  const TrajectoryLayout single(1, out.shared.group->dofs, out.shared.fixed_q);
  Eigen::VectorXd q;
  single.FullConfiguration(request.plan.start, 0, &q);
  kinematics::KinematicsState state(model);
  kinematics::ForwardKinematics(model, q, &state);
  TRAJOPT_ASSIGN_OR_RETURN(
      const SupportPolygon polygon,
      PolygonOf(model, state, out.phases[0].support, "phases[0].support_links"));
  const double depth = polygon.Depth(kinematics::CenterOfMass(model, state).head<2>());
  if (depth < 0) {
    return BadField("plan.start", "START_NOT_STABLE",
                    fmt::format("the centre of mass is {:.4f} m outside the support polygon of "
                                "phases[0].support_links",
                                -depth));
  }
  return out;
}

// The checks of a phase's success on its optimized trajectory.
struct PhaseChecks {
  double hold_m = 0, hold_rad = 0;
  double min_depth_m = std::numeric_limits<double>::infinity();
  double target_error = 0;
};

PhaseChecks CheckPhase(const kinematics::RobotModel& model, const HumanoidPhase& phase,
                       const ResolvedPhase& rp, const std::vector<Eigen::Isometry3d>& X_WH,
                       const SupportPolygon& polygon,
                       const std::optional<SupportPolygon>& final_polygon,
                       const std::vector<Eigen::VectorXd>& full) {
  PhaseChecks c;
  const int T = static_cast<int>(full.size());
  kinematics::KinematicsState state(model);
  Eigen::VectorXd q;
  for (int t = 0; t < T; ++t) {
    kinematics::ForwardKinematics(model, full[t], &state);
    for (size_t k = 0; k < rp.support.size(); ++k) {
      const Eigen::Isometry3d& X = state.X_WL(rp.support[k]);
      c.hold_m = std::max(c.hold_m, (X.translation() - X_WH[k].translation()).norm());
      c.hold_rad = std::max(c.hold_rad, So3Log(X_WH[k].linear().transpose() * X.linear()).norm());
    }
    for (size_t k = 0; k < rp.target_links.size(); ++k) {
      if (rp.target_steps[k] != t) continue;
      const PoseGoal& goal = phase.targets[k].pose;
      const Eigen::Isometry3d& X = state.X_WL(rp.target_links[k]);
      const Eigen::Matrix3d R_TW = goal.X_WT.linear().transpose();
      const Eigen::Vector3d e_p = R_TW * (X.translation() - goal.X_WT.translation());
      const Eigen::Vector3d e_r = So3Log(R_TW * X.linear());
      for (int i = 0; i < 3; ++i) {
        if (goal.position_weights(i) > 0)
          c.target_error = std::max(c.target_error, std::abs(e_p(i)));
        if (goal.rotation_weights(i) > 0)
          c.target_error = std::max(c.target_error, std::abs(e_r(i)));
      }
    }
    if (t == T - 1 && final_polygon) {
      c.min_depth_m = std::min(
          c.min_depth_m, final_polygon->Depth(kinematics::CenterOfMass(model, state).head<2>()));
    }
    const int samples = t + 1 < T ? kInterpolatedStates + 1 : 1;
    for (int s = 0; s < samples; ++s) {
      const double a = static_cast<double>(s) / (kInterpolatedStates + 1);
      q = (1 - a) * full[t] + a * full[std::min(t + 1, T - 1)];
      kinematics::ForwardKinematics(model, q, &state);
      c.min_depth_m =
          std::min(c.min_depth_m, polygon.Depth(kinematics::CenterOfMass(model, state).head<2>()));
    }
  }
  return c;
}

// Appends a phase's motion, which starts at rest where `timed` ends, to
// `timed` from `start_time_s`: its first point is `timed`'s last, and a point
// no later than the one before is left out.
void AppendPhase(const TimedPoints& phase, double start_time_s, TimedPoints* timed) {
  const int K = static_cast<int>(phase.positions.cols());
  const int kept = static_cast<int>(timed->time_from_start_s.size());
  const int n = static_cast<int>(phase.time_from_start_s.size());
  TimedPoints out;
  out.time_from_start_s = timed->time_from_start_s;
  out.positions.resize(kept + n, K);
  out.velocities.resize(kept + n, K);
  out.accelerations.resize(kept + n, K);
  if (kept > 0) {
    out.positions.topRows(kept) = timed->positions;
    out.velocities.topRows(kept) = timed->velocities;
    out.accelerations.topRows(kept) = timed->accelerations;
  }
  int rows = kept;
  for (int i = 0; i < n; ++i) {
    const double t = start_time_s + phase.time_from_start_s[i];
    if (rows > 0 && !(t > out.time_from_start_s.back())) continue;
    out.time_from_start_s.push_back(t);
    out.positions.row(rows) = phase.positions.row(i);
    out.velocities.row(rows) = phase.velocities.row(i);
    out.accelerations.row(rows) = phase.accelerations.row(i);
    ++rows;
  }
  out.positions.conservativeResize(rows, K);
  out.velocities.conservativeResize(rows, K);
  out.accelerations.conservativeResize(rows, K);
  *timed = std::move(out);
}

}  // namespace

Status ValidateHumanoidRequest(const kinematics::RobotModel& model,
                               const HumanoidRequest& request) {
  return ResolveHumanoid(model, request).status();
}

StatusOr<HumanoidResult> PlanHumanoid(const collision::RobotGeometry& robot,
                                      const PreparedScene& scene, const HumanoidRequest& request,
                                      const ProgressCallback& progress) {
  const Clock::time_point start_wall = Clock::now();
  const std::chrono::duration<double> start_cpu = ThreadCpuTime();
  const kinematics::RobotModel& model = *robot.model;
  TRAJOPT_ASSIGN_OR_RETURN(const ResolvedHumanoid rh, ResolveHumanoid(model, request));
  const Resolved& r = rh.shared;
  const int T = request.plan.num_steps;
  const int K = static_cast<int>(r.group->dofs.size());
  const TrajectoryLayout layout(T, r.group->dofs, r.fixed_q);
  const TrajectoryLayout single(1, r.group->dofs, r.fixed_q);
  const std::vector<int> active_links = collision::LinksMovedBy(model, r.group->dofs);

  HumanoidResult result;
  for (int dof : r.group->dofs) result.joint_names.push_back(model.dof_name(dof));
  std::vector<Eigen::RowVectorXd> rows = {request.plan.start.transpose()};
  PlanRequest plan = request.plan;
  kinematics::KinematicsState state(model);
  Eigen::VectorXd q;
  bool all_succeeded = true;
  for (size_t i = 0; i < request.phases.size() && all_succeeded; ++i) {
    const Clock::time_point phase_wall = Clock::now();
    const std::chrono::duration<double> phase_cpu = ThreadCpuTime();
    const HumanoidPhase& phase = request.phases[i];
    const ResolvedPhase& rp = rh.phases[i];
    plan.start = rows.back().transpose();
    single.FullConfiguration(plan.start, 0, &q);
    kinematics::ForwardKinematics(model, q, &state);
    const std::string prefix = fmt::format("phases[{}].", i);
    TRAJOPT_ASSIGN_OR_RETURN(const SupportPolygon polygon,
                             PolygonOf(model, state, rp.support, prefix + "support_links"));
    std::optional<SupportPolygon> final_polygon;
    if (!rp.final_support.empty()) {
      TRAJOPT_ASSIGN_OR_RETURN(
          final_polygon, PolygonOf(model, state, rp.final_support, prefix + "final_support_links"));
    }

    // A support link stays where it was planted, on the floor, so the
    // optimizer leaves its contacts to the validator: they cannot change,
    // and the swept hull of a held foot would still carry the arc bound of
    // every joint above it (collision_term.h), a phantom penetration of the
    // floor that no step removes.
    std::vector<int> moving_links;
    std::copy_if(active_links.begin(), active_links.end(), std::back_inserter(moving_links),
                 [&](int link) {
                   return std::find(rp.support.begin(), rp.support.end(), link) == rp.support.end();
                 });
    collision::RobotCollisionChecker checker(robot.collision, &scene.world);
    checker.SetActiveLinks(moving_links);
    sco::Problem problem =
        BuildProblem(model, plan, r, layout, &checker, std::numeric_limits<double>::infinity());
    for (int t = 1; t < T && request.posture_coeff > 0; ++t) {
      for (int k = 0; k < request.nominal_posture.size(); ++k) {
        if (std::isnan(request.nominal_posture(k))) continue;
        sco::AffExpr deviation(-request.nominal_posture(k));
        deviation.AddTerm(layout.var(t, k), 1.0);
        problem.AddSquaredCost(request.posture_coeff, deviation);
      }
    }
    std::vector<Eigen::Isometry3d> X_WH;
    for (int link : rp.support) {
      PoseGoal hold;
      hold.link = model.links()[link].name;
      hold.X_WT = state.X_WL(link);
      X_WH.push_back(hold.X_WT);
      problem.AddConstraint(MakePoseConstraint(model, layout, link, hold, 1, T - 1,
                                               fmt::format("hold[{}]", hold.link)));
    }
    problem.AddConstraint(
        MakeStabilityConstraint(model, layout, polygon, request.stability_margin_m, 1, T - 1));
    if (final_polygon) {
      problem.AddConstraint(MakeStabilityConstraint(model, layout, *final_polygon,
                                                    request.stability_margin_m, T - 1, T - 1));
    }
    for (size_t k = 0; k < rp.target_links.size(); ++k) {
      problem.AddConstraint(MakePoseConstraint(
          model, layout, rp.target_links[k], phase.targets[k].pose, rp.target_steps[k],
          rp.target_steps[k], fmt::format("target[{}]", phase.targets[k].pose.link)));
    }
    TRAJOPT_ASSIGN_OR_RETURN(
        const sco::ScoResult sco,
        sco::Optimize(problem, layout.FromMatrix(StationaryTrajectory(plan.start, T)), plan.sco,
                      progress));
    std::vector<Eigen::VectorXd> full(T);
    for (int t = 0; t < T; ++t) layout.FullConfiguration(sco.x, t, &full[t]);
    TRAJOPT_ASSIGN_OR_RETURN(
        const collision::ValidationResult v,
        collision::ValidateTrajectory(*robot.validator, *scene.validator, full));
    const PhaseChecks checks = CheckPhase(model, phase, rp, X_WH, polygon, final_polygon, full);

    HumanoidPhaseResult& out = result.phases.emplace_back();
    out.name = phase.name;
    out.first_waypoint = static_cast<int>(rows.size()) - 1;
    out.collision_free = v.collision_free;
    out.within_limits = v.within_limits;
    if (v.first_contact) {
      out.first_contact = Contact{v.first_contact->time, v.first_contact->link,
                                  v.first_contact->other, v.first_contact->depth_m};
    }
    out.hold_error_m = checks.hold_m;
    out.hold_error_rad = checks.hold_rad;
    out.min_stability_depth_m = checks.min_depth_m;
    out.target_error = checks.target_error;
    out.success = v.collision_free && v.within_limits && checks.hold_m <= kHoldToleranceM &&
                  checks.hold_rad <= kHoldToleranceRad && checks.min_depth_m >= 0 &&
                  checks.target_error <= kTargetTolerance;
    out.termination = sco.termination;
    out.message = sco.message;
    out.iterations = static_cast<int>(sco.iterations.size());
    for (const auto& tv : sco.violations) out.violations[tv.name] = tv.max_violation;
    const Eigen::MatrixXd trajectory = layout.ToMatrix(sco.x);
    for (int t = 1; t < T; ++t) rows.push_back(trajectory.row(t));

    // The phase in time, from rest to rest, as Plan times its result.
    const Clock::time_point timing_start = Clock::now();
    PlanResult motion;
    motion.trajectory = trajectory;
    motion.collision_free = v.collision_free;
    TRAJOPT_RETURN_IF_ERROR(TimeResult(robot, scene, plan, r, &motion).status());
    out.first_point = std::max(0, static_cast<int>(result.timed.time_from_start_s.size()) - 1);
    out.start_time_s = result.duration_s;
    out.duration_s = motion.duration_s;
    AppendPhase(motion.timed, result.duration_s, &result.timed);
    result.duration_s += motion.duration_s;
    result.timing_time += Clock::now() - timing_start;
    out.wall_time = Clock::now() - phase_wall;
    out.cpu_time = ThreadCpuTime() - phase_cpu;
    all_succeeded = out.success && sco.termination != sco::Termination::kCancelled;
  }
  result.success = all_succeeded && result.phases.size() == request.phases.size();
  result.trajectory.resize(static_cast<int>(rows.size()), K);
  for (size_t t = 0; t < rows.size(); ++t) result.trajectory.row(static_cast<int>(t)) = rows[t];
  result.wall_time = Clock::now() - start_wall;
  result.cpu_time = ThreadCpuTime() - start_cpu;
  return result;
}

}  // namespace trajopt::planning
