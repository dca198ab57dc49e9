#include "engine/needle/planner.h"

#include <algorithm>
#include <cmath>
#include <random>
#include <utility>

#include <fmt/format.h>

#include "engine/common/se3.h"
#include "engine/needle/curve_check.h"
#include "engine/needle/formulation.h"

namespace trajopt::needle {
namespace {

Status OptionError(std::string_view field, std::string_view message) {
  return InvalidField(fmt::format("options.{}", field), "INVALID_NEEDLE_OPTION",
                      fmt::format("options.{} {}", field, message));
}

Status CheckPositive(std::string_view field, double value) {
  if (std::isfinite(value) && value > 0) return absl::OkStatus();
  return OptionError(field, fmt::format("= {}; must be positive and finite", value));
}

Status CheckNonNegative(std::string_view field, double value) {
  if (std::isfinite(value) && value >= 0) return absl::OkStatus();
  return OptionError(field, fmt::format("= {}; must be >= 0 and finite", value));
}

Status CheckZone(const Zone& zone, const std::string& field) {
  auto error = [&](std::string_view what) {
    return InvalidField(field, "INVALID_ZONE", fmt::format("{}: {}", field, what));
  };
  if (const auto* box = std::get_if<BoxZone>(&zone)) {
    if (!box->center_m.allFinite() || !box->size_m.allFinite()) return error("non-finite value");
    if ((box->size_m.array() < 0).any()) return error("box size must be >= 0");
    return absl::OkStatus();
  }
  const auto& sphere = std::get<SphereZone>(zone);
  if (!sphere.center_m.allFinite() || !std::isfinite(sphere.radius_m)) {
    return error("non-finite value");
  }
  if (sphere.radius_m < 0) return error("sphere radius must be >= 0");
  return absl::OkStatus();
}

Eigen::Vector3d CenterOf(const Zone& zone) {
  if (const auto* box = std::get_if<BoxZone>(&zone)) return box->center_m;
  return std::get<SphereZone>(zone).center_m;
}

// A point of `zone` drawn uniformly (the sphere's within 0.8 of its radius).
Eigen::Vector3d SampleZone(const Zone& zone, std::mt19937_64& rng) {
  std::uniform_real_distribution<double> u(-0.5, 0.5);
  if (const auto* box = std::get_if<BoxZone>(&zone)) {
    return box->center_m + box->size_m.cwiseProduct(Eigen::Vector3d(u(rng), u(rng), u(rng)));
  }
  const auto& sphere = std::get<SphereZone>(zone);
  while (true) {
    const Eigen::Vector3d v(2 * u(rng), 2 * u(rng), 2 * u(rng));
    if (v.squaredNorm() <= 1) return sphere.center_m + 0.8 * sphere.radius_m * v;
  }
}

// Any unit vector orthogonal to unit v.
Eigen::Vector3d Orthogonal(const Eigen::Vector3d& v) {
  const Eigen::Vector3d other =
      std::abs(v.x()) < 0.9 ? Eigen::Vector3d::UnitX() : Eigen::Vector3d::UnitY();
  return v.cross(other).normalized();
}

// The pose at `start` leaving along z0 whose steps bend towards n (unit,
// orthogonal to z0): the model bends towards -y, so y = -n.
Eigen::Isometry3d StartFrame(const Eigen::Vector3d& start, const Eigen::Vector3d& z0,
                             const Eigen::Vector3d& n) {
  Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
  X.linear().col(2) = z0;
  X.linear().col(1) = -n;
  X.linear().col(0) = (-n).cross(z0);
  X.translation() = start;
  return X;
}

struct Initial {
  Eigen::Isometry3d X0 = Eigen::Isometry3d::Identity();
  Controls u;
};

// The single constant-curvature arc from `start` leaving along z0 that
// bends towards the plane containing `goal`, split into T equal steps, its
// curvature and total turn clipped to the options (so the linear
// constraints hold; the arc then ends short of `goal`).
Initial ArcThrough(const Eigen::Vector3d& start, const Eigen::Vector3d& z0,
                   const Eigen::Vector3d& goal, const NeedleOptions& options) {
  const Eigen::Vector3d chord = goal - start;
  const double L = std::max(chord.norm(), 1e-9);
  const Eigen::Vector3d c = chord / L;
  const double alpha = std::acos(std::clamp(z0.dot(c), -1.0, 1.0));
  Eigen::Vector3d n = c - c.dot(z0) * z0;  // towards the centre of curvature
  n = n.norm() > 1e-9 ? n.normalized() : Orthogonal(z0);
  const int T = options.num_steps;
  double kappa = alpha > 1e-9 ? 2 * std::sin(alpha) / L : 0;
  double length = alpha > 1e-9 ? 2 * alpha / std::max(kappa, 1e-12) : L;
  if (options.constant_curvature) kappa = options.max_curvature_per_m;
  kappa = std::min(kappa, options.max_curvature_per_m);
  Initial init;
  init.u.step = std::clamp(length / T, options.min_step_m, options.max_step_m);
  double turn = kappa * init.u.step;
  if (!options.constant_curvature) {
    turn = std::min(turn, options.max_total_curvature_rad / T);
  }
  init.u.twist.assign(T, 0.0);
  init.u.turn.assign(T, turn);
  init.X0 = StartFrame(start, z0, n);
  return init;
}

// The curve from `start` leaving along z0 that turns at kappa_max towards
// `goal` (in the plane of z0 and the chord) until it heads straight at it,
// then goes straight: the Dubins-like path of a bounded-curvature channel,
// on T equal steps (the step where the turn ends turns by its remainder).
Initial TurnThenStraight(const Eigen::Vector3d& start, const Eigen::Vector3d& z0,
                         const Eigen::Vector3d& goal, const NeedleOptions& options) {
  const Eigen::Vector3d chord = goal - start;
  Eigen::Vector3d n = chord - chord.dot(z0) * z0;
  n = n.norm() > 1e-12 ? n.normalized() : Orthogonal(z0);
  Initial init;
  init.X0 = StartFrame(start, z0, n);
  // Turn in sub-steps of 0.1 mm (the turn ends within one of them).
  const double kappa = options.max_curvature_per_m, h = 1e-4;
  Eigen::Vector3d p = start, z = z0;
  double turned = 0, arc = 0;
  while (turned < options.max_total_curvature_rad && arc < 1.0) {
    const Eigen::Vector3d to_goal = goal - p;
    if (z.dot(to_goal) >= to_goal.norm() * std::cos(kappa * h)) break;
    p += h * z;
    z = (z + kappa * h * n).normalized();
    n = (n - n.dot(z) * z).normalized();
    turned += kappa * h;
    arc += h;
  }
  const int T = options.num_steps;
  const double length = arc + (goal - p).norm();
  init.u.step = std::clamp(length / T, options.min_step_m, options.max_step_m);
  init.u.twist.assign(T, 0.0);
  double remaining = turned;
  for (int t = 0; t < T; ++t) {
    init.u.turn.push_back(std::min(remaining, kappa * init.u.step));
    remaining -= init.u.turn.back();
  }
  return init;
}

// Candidates for one curve at an attempt, best first when none comes close
// to anything: the needle's arcs from a few entry points through the goal
// under several rolls about the chord (the one free choice once the ends
// are fixed), or a bounded-curvature channel's turn from its required
// direction towards several points of the goal zone.
std::vector<Initial> Candidates(const CurveSpec& spec, const NeedleOptions& options, int attempt,
                                std::mt19937_64& rng) {
  const Eigen::Vector3d start = attempt == 0 ? CenterOf(spec.start) : SampleZone(spec.start, rng);
  std::vector<Initial> out;
  constexpr int kRolls = 8;
  if (spec.start_direction && !options.constant_curvature) {
    const Eigen::Vector3d z0 = spec.start_direction->normalized();
    out.push_back(TurnThenStraight(start, z0, CenterOf(spec.goal), options));
    for (int k = 0; k < kRolls; ++k) {
      out.push_back(TurnThenStraight(start, z0, SampleZone(spec.goal, rng), options));
    }
    return out;
  }
  const Eigen::Vector3d goal = attempt == 0 ? CenterOf(spec.goal) : SampleZone(spec.goal, rng);
  // Several entry points: earlier needles may start at the first.
  constexpr int kStarts = 4;
  for (int e = 0; e < kStarts; ++e) {
    const Eigen::Vector3d from = e == 0 ? start : SampleZone(spec.start, rng);
    const Eigen::Vector3d chord = goal - from;
    const double L = std::max(chord.norm(), 1e-9);
    const Eigen::Vector3d c = chord / L;
    // The arc of curvature kappa through both ends leaves at alpha to the chord.
    const double kappa = options.constant_curvature ? options.max_curvature_per_m : 0.0;
    const double alpha = std::asin(std::min(1.0, L * kappa / 2));
    const Eigen::Vector3d u = Orthogonal(c), v = c.cross(u);
    const double offset =
        attempt == 0 && e == 0 ? 0.0 : std::uniform_real_distribution<double>(0, 1)(rng);
    for (int k = 0; k < kRolls; ++k) {
      const double roll = 2 * M_PI * (k + offset) / kRolls;
      const Eigen::Vector3d b = std::cos(roll) * u + std::sin(roll) * v;  // bending side
      out.push_back(ArcThrough(from, std::cos(alpha) * c - std::sin(alpha) * b, goal, options));
      if (alpha == 0) break;
    }
  }
  return out;
}

// How close a candidate comes to the obstacles (0: nowhere within the
// margin): the sum over points 1/4 step apart of how far each is inside
// 2 d_safe of the nearest obstacle or curve planned before.
double Closeness(const NeedleScene& scene, const Initial& init, const NeedleOptions& options,
                 const std::vector<CurveSegment>& fixed) {
  const std::vector<Eigen::Isometry3d> X = Rollout(init.X0, init.u);
  double closeness = 0;
  for (int t = 0; t < options.num_steps; ++t) {
    for (int k = 0; k < 4; ++k) {
      const Eigen::Vector3d p =
          AlongStep(X[t], init.u.twist[t], init.u.turn[t], init.u.step, k / 4.0).translation();
      double d = collision::BallDistance(*scene.validator, p, options.radius_m);
      for (const CurveSegment& s : fixed) d = std::min(d, CapsuleDistance(p, s) - options.radius_m);
      closeness += std::max(0.0, 2 * options.safety_margin_m - d);
    }
  }
  return closeness;
}

Controls ControlsAt(const CurveLayout& l, const Eigen::VectorXd& x) {
  Controls u;
  u.step = x(l.step) * kUnitM;
  u.twist.assign(x.data() + l.twist, x.data() + l.twist + l.num_steps);
  u.turn.assign(x.data() + l.turn, x.data() + l.turn + l.num_steps);
  return u;
}

// A curve's result: its rollout and the independent checks.
StatusOr<CurveResult> Judge(const NeedleScene& scene, const CurveSpec& spec,
                            const NeedleOptions& options, const Eigen::Isometry3d& X0_m,
                            const Controls& u, const std::vector<CurveSegment>& others) {
  // To the SCO constraint tolerance, which holds the zone constraints per
  // axis in cm (2x covers the Euclidean distance over three axes) and the
  // controls in rad or cm.
  const double ctol = options.sco.constraint_tolerance;
  const double zone_tolerance_m = 2 * ctol * kUnitM;
  CurveResult r;
  r.poses = Rollout(X0_m, u);
  r.step_m = u.step;
  r.twist_rad = u.twist;
  r.path_length_m = options.num_steps * u.step;
  r.within_limits =
      u.step >= options.min_step_m - ctol * kUnitM && u.step <= options.max_step_m + ctol * kUnitM;
  for (int t = 0; t < options.num_steps; ++t) {
    r.curvature_per_m.push_back(u.turn[t] / u.step);
    r.twist_cost += u.twist[t] * u.twist[t];
    r.total_curvature_rad += u.turn[t];
    // theta_t against kappa_max Delta, as the linear constraints (33f) state it.
    const double excess = u.turn[t] - options.max_curvature_per_m * u.step;
    r.within_limits = r.within_limits && std::abs(u.twist[t]) <= M_PI + ctol &&
                      u.turn[t] >= -ctol && excess <= ctol &&
                      (!options.constant_curvature || excess >= -ctol);
  }
  r.within_limits =
      r.within_limits && r.total_curvature_rad <= options.max_total_curvature_rad + ctol;
  r.start_reached = ZoneDistance(spec.start, r.poses.front().translation()) <= zone_tolerance_m;
  if (spec.start_direction) {
    r.start_reached = r.start_reached &&
                      r.poses.front().linear().col(2).dot(spec.start_direction->normalized()) >=
                          std::cos(spec.start_direction_tolerance_rad) - ctol;
  }
  r.goal_reached = ZoneDistance(spec.goal, r.poses.back().translation()) <= zone_tolerance_m;
  TRAJOPT_ASSIGN_OR_RETURN(const CurveCheck check,
                           CheckCurve(*scene.validator, X0_m, u, options.radius_m, others));
  r.collision_free = check.collision_free;
  r.clearance_m = check.clearance_m;
  r.nearest = check.nearest;
  r.success = r.collision_free && r.start_reached && r.goal_reached && r.within_limits;
  return r;
}

}  // namespace

NeedleOptions::NeedleOptions() : sco(DefaultScoOptions()) {}

sco::ScoOptions DefaultScoOptions() {
  sco::ScoOptions o;
  o.initial_trust_region = 0.5;  // cm and rad
  o.max_iterations = 40;
  o.penalty_dominance_stop = 100;
  o.time_limit = std::chrono::milliseconds(2000);
  return o;
}

double ZoneDistance(const Zone& zone, const Eigen::Vector3d& p_W) {
  if (const auto* box = std::get_if<BoxZone>(&zone)) {
    return ((p_W - box->center_m).cwiseAbs() - box->size_m / 2).cwiseMax(0.0).norm();
  }
  const auto& sphere = std::get<SphereZone>(zone);
  return std::max(0.0, (p_W - sphere.center_m).norm() - sphere.radius_m);
}

Status ValidateNeedleRequest(const std::vector<CurveSpec>& curves, const NeedleOptions& options) {
  if (curves.empty()) return InvalidField("curves", "NO_CURVES", "curves: none given");
  if (options.num_steps < 1 || options.num_steps > 1000) {
    return OptionError("num_steps", fmt::format("= {}; must be in [1, 1000]", options.num_steps));
  }
  TRAJOPT_RETURN_IF_ERROR(CheckPositive("max_curvature_per_m", options.max_curvature_per_m));
  if (!(options.max_total_curvature_rad > 0)) {
    return OptionError("max_total_curvature_rad",
                       fmt::format("= {}; must be positive", options.max_total_curvature_rad));
  }
  TRAJOPT_RETURN_IF_ERROR(CheckPositive("min_step_m", options.min_step_m));
  TRAJOPT_RETURN_IF_ERROR(CheckPositive("max_step_m", options.max_step_m));
  if (options.max_step_m < options.min_step_m) {
    return OptionError("max_step_m", fmt::format("= {} is below min_step_m = {}",
                                                 options.max_step_m, options.min_step_m));
  }
  TRAJOPT_RETURN_IF_ERROR(CheckPositive("radius_m", options.radius_m));
  TRAJOPT_RETURN_IF_ERROR(CheckNonNegative("safety_margin_m", options.safety_margin_m));
  TRAJOPT_RETURN_IF_ERROR(CheckPositive("check_distance_m", options.check_distance_m));
  TRAJOPT_RETURN_IF_ERROR(CheckNonNegative("length_weight", options.length_weight));
  TRAJOPT_RETURN_IF_ERROR(CheckNonNegative("twist_weight", options.twist_weight));
  TRAJOPT_RETURN_IF_ERROR(CheckNonNegative("clearance_weight", options.clearance_weight));
  if (options.max_attempts < 1) {
    return OptionError("max_attempts", fmt::format("= {}; must be >= 1", options.max_attempts));
  }
  if (Status s = sco::Validate(options.sco); !s.ok()) return WithField(s, "options.sco");
  for (size_t c = 0; c < curves.size(); ++c) {
    const CurveSpec& spec = curves[c];
    TRAJOPT_RETURN_IF_ERROR(CheckZone(spec.start, fmt::format("curves[{}].start", c)));
    TRAJOPT_RETURN_IF_ERROR(CheckZone(spec.goal, fmt::format("curves[{}].goal", c)));
    if (spec.start_direction) {
      const std::string field = fmt::format("curves[{}].start_direction", c);
      if (!spec.start_direction->allFinite() || spec.start_direction->norm() < 1e-9) {
        return InvalidField(field, "INVALID_DIRECTION",
                            fmt::format("{}: must be a finite non-zero vector", field));
      }
      if (!(spec.start_direction_tolerance_rad >= 0 &&
            spec.start_direction_tolerance_rad <= M_PI)) {
        return InvalidField(field, "INVALID_DIRECTION",
                            fmt::format("{}: tolerance {} rad; must be in [0, pi]", field,
                                        spec.start_direction_tolerance_rad));
      }
    }
  }
  return absl::OkStatus();
}

StatusOr<NeedleScene> PrepareScene(collision::Scene scene) {
  NeedleScene prepared;
  TRAJOPT_ASSIGN_OR_RETURN(collision::CollisionWorld world,
                           collision::CollisionWorld::FromScene(scene));
  prepared.world = std::make_shared<const collision::CollisionWorld>(std::move(world));
  TRAJOPT_ASSIGN_OR_RETURN(prepared.validator, collision::ValidatorScene::Build(scene));
  prepared.scene = std::move(scene);
  return prepared;
}

StatusOr<NeedlePlan> PlanJointly(const NeedleScene& scene, const std::vector<CurveSpec>& curves,
                                 const NeedleOptions& options,
                                 const std::vector<CurveResult>& avoid) {
  TRAJOPT_RETURN_IF_ERROR(ValidateNeedleRequest(curves, options));
  std::vector<CurveSegment> fixed;
  for (size_t i = 0; i < avoid.size(); ++i) {
    const CurveResult& r = avoid[i];
    Controls u{r.step_m, r.twist_rad, {}};
    for (const double kappa : r.curvature_per_m) u.turn.push_back(kappa * r.step_m);
    for (CurveSegment& s :
         SegmentsOf(r.poses.front(), u, options.radius_m, fmt::format("avoided curve[{}]", i))) {
      fixed.push_back(std::move(s));
    }
  }
  std::vector<CurveLayout> layouts;
  sco::Problem problem = BuildProblem(*scene.world, curves, options, fixed, &layouts);
  TRAJOPT_RETURN_IF_ERROR(problem.Validate());
  std::mt19937_64 rng(options.seed);
  NeedlePlan plan;
  for (int attempt = 0; attempt < options.max_attempts; ++attempt) {
    std::vector<Eigen::Isometry3d> X0;
    std::vector<Controls> u;
    for (const CurveSpec& spec : curves) {
      std::vector<Initial> candidates = Candidates(spec, options, attempt, rng);
      size_t best = 0;
      double best_closeness = std::numeric_limits<double>::infinity();
      for (size_t k = 0; k < candidates.size() && best_closeness > 0; ++k) {
        const double closeness = Closeness(scene, candidates[k], options, fixed);
        if (closeness < best_closeness) {
          best_closeness = closeness;
          best = k;
        }
      }
      X0.push_back(candidates[best].X0);
      u.push_back(candidates[best].u);
    }
    Eigen::VectorXd x0 = InitialValues(problem, layouts, X0, u);
    InitializeClearance(problem, &x0);
    TRAJOPT_ASSIGN_OR_RETURN(const sco::ScoResult sco, sco::Optimize(problem, x0, options.sco));
    ++plan.attempts;
    plan.termination = sco.termination;
    plan.message = sco.message;
    plan.sco_iterations += static_cast<int>(sco.iterations.size());
    // Every curve's rollout, then each judged against the others and `avoid`.
    std::vector<Eigen::Isometry3d> starts;
    std::vector<Controls> controls;
    for (const CurveLayout& l : layouts) {
      Eigen::Isometry3d X = PoseToIsometry(sco.x.segment<6>(l.pose));
      X.translation() *= kUnitM;
      starts.push_back(X);
      controls.push_back(ControlsAt(l, sco.x));
    }
    plan.curves.clear();
    plan.success = true;
    for (size_t c = 0; c < curves.size(); ++c) {
      std::vector<CurveSegment> others = fixed;
      for (size_t o = 0; o < curves.size(); ++o) {
        if (o == c) continue;
        for (CurveSegment& s :
             SegmentsOf(starts[o], controls[o], options.radius_m, fmt::format("curve[{}]", o))) {
          others.push_back(std::move(s));
        }
      }
      TRAJOPT_ASSIGN_OR_RETURN(CurveResult r,
                               Judge(scene, curves[c], options, starts[c], controls[c], others));
      plan.success = plan.success && r.success;
      plan.curves.push_back(std::move(r));
    }
    if (plan.success) break;
  }
  return plan;
}

StatusOr<NeedlePlan> PlanSequentially(const NeedleScene& scene,
                                      const std::vector<CurveSpec>& curves,
                                      const NeedleOptions& options) {
  TRAJOPT_RETURN_IF_ERROR(ValidateNeedleRequest(curves, options));
  NeedlePlan plan;
  plan.success = true;
  for (const CurveSpec& spec : curves) {
    TRAJOPT_ASSIGN_OR_RETURN(NeedlePlan one, PlanJointly(scene, {spec}, options, plan.curves));
    plan.attempts += one.attempts;
    plan.sco_iterations += one.sco_iterations;
    plan.termination = one.termination;
    plan.message = one.message;
    plan.curves.push_back(std::move(one.curves.front()));
    if (!one.success) {
      plan.success = false;
      break;
    }
  }
  return plan;
}

}  // namespace trajopt::needle
