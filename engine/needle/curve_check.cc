#include "engine/needle/curve_check.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include <fmt/format.h>

namespace trajopt::needle {
namespace {

Status CheckInput(const Eigen::Isometry3d& X0_m, const Controls& u, double radius_m,
                  const CurveCheckOptions& options) {
  if (!(radius_m > 0 && std::isfinite(radius_m))) {
    return InvalidArgument("INVALID_CURVE",
                           fmt::format("curve radius {} m; must be positive", radius_m));
  }
  if (!(u.step > 0 && std::isfinite(u.step))) {
    return InvalidArgument("INVALID_CURVE",
                           fmt::format("curve step {} m; must be positive", u.step));
  }
  if (u.twist.size() != u.turn.size()) {
    return InvalidArgument("INVALID_CURVE", fmt::format("curve has {} twists and {} turns",
                                                        u.twist.size(), u.turn.size()));
  }
  for (size_t t = 0; t < u.twist.size(); ++t) {
    if (!std::isfinite(u.twist[t]) || !std::isfinite(u.turn[t])) {
      return InvalidArgument("INVALID_CURVE", fmt::format("curve step {}: non-finite control", t));
    }
  }
  if (!X0_m.matrix().allFinite()) {
    return InvalidArgument("INVALID_CURVE", "curve start pose: non-finite value");
  }
  if (!(options.contact_distance_m > 0 && options.max_step_m > options.contact_distance_m)) {
    return InvalidArgument("INVALID_CURVE",
                           fmt::format("CurveCheckOptions contact_distance_m = {}, max_step_m = "
                                       "{}; need 0 < contact < max_step",
                                       options.contact_distance_m, options.max_step_m));
  }
  return absl::OkStatus();
}

}  // namespace

double CapsuleDistance(const Eigen::Vector3d& p_m, const CurveSegment& segment) {
  const Eigen::Vector3d ab = segment.b_m - segment.a_m;
  const double len2 = ab.squaredNorm();
  const double t = len2 > 0 ? std::clamp((p_m - segment.a_m).dot(ab) / len2, 0.0, 1.0) : 0.0;
  return (p_m - (segment.a_m + t * ab)).norm() - segment.radius_m;
}

std::vector<CurveSegment> SegmentsOf(const Eigen::Isometry3d& X0_m, const Controls& u_m,
                                     double radius_m, const std::string& name) {
  const std::vector<Eigen::Isometry3d> X = Rollout(X0_m, u_m);
  std::vector<CurveSegment> segments;
  for (size_t t = 0; t + 1 < X.size(); ++t) {
    segments.push_back({X[t].translation(), X[t + 1].translation(),
                        radius_m + ArcSagitta(u_m.turn[t], u_m.step), name});
  }
  return segments;
}

StatusOr<CurveCheck> CheckCurve(const collision::ValidatorScene& scene,
                                const Eigen::Isometry3d& X0_m, const Controls& u_m, double radius_m,
                                const std::vector<CurveSegment>& others,
                                const CurveCheckOptions& options) {
  TRAJOPT_RETURN_IF_ERROR(CheckInput(X0_m, u_m, radius_m, options));
  CurveCheck check;
  check.clearance_m = std::numeric_limits<double>::infinity();
  // The distance of the ball at p to everything, and what it is to.
  auto distance = [&](const Eigen::Vector3d& p, std::string* nearest) {
    double d = collision::BallDistance(scene, p, radius_m, nearest);
    for (const CurveSegment& s : others) {
      const double ds = CapsuleDistance(p, s) - radius_m;
      if (ds < d) {
        d = ds;
        *nearest = s.name;
      }
    }
    ++check.points_checked;
    return d;
  };
  const double contact = options.contact_distance_m;
  const std::vector<Eigen::Isometry3d> X = Rollout(X0_m, u_m);
  const int T = static_cast<int>(u_m.twist.size());
  const double total = T * u_m.step;
  double sigma = 0;  // arc length from X_0
  double previous = std::numeric_limits<double>::quiet_NaN(), advance = 0;
  while (true) {
    const int t = std::min(static_cast<int>(sigma / u_m.step), std::max(T - 1, 0));
    const Eigen::Vector3d p =
        T == 0 ? Eigen::Vector3d(X[0].translation())
               : Eigen::Vector3d(AlongStep(X[t], u_m.twist[t], u_m.turn[t], u_m.step,
                                           (sigma - t * u_m.step) / u_m.step)
                                     .translation());
    std::string nearest;
    const double d = distance(p, &nearest);
    const double lower = std::isnan(previous) ? d : (previous + d - advance) / 2;
    if (lower < check.clearance_m) {
      check.clearance_m = lower;
      check.nearest = nearest;
    }
    if (d <= contact) {
      check.collision_free = false;
      check.contact_arc_m = sigma;
      return check;
    }
    if (sigma >= total) break;
    advance = std::min({options.max_step_m, d - contact / 2, total - sigma});
    sigma += advance;
    previous = d;
  }
  return check;
}

}  // namespace trajopt::needle
