#include "engine/planning/time_parameterization.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <numbers>
#include <string>
#include <string_view>
#include <utility>

#include <fmt/format.h>

namespace trajopt::planning {

using totg_internal::Segment;
using totg_internal::Step;

namespace totg_internal {

void Evaluate(const Segment& segment, double sigma, Eigen::VectorXd* q, Eigen::VectorXd* dq_ds,
              Eigen::VectorXd* d2q_ds2) {
  if (segment.radius == 0) {
    if (q) *q = segment.p + sigma * segment.y;
    if (dq_ds) *dq_ds = segment.y;
    if (d2q_ds2) d2q_ds2->setZero(segment.y.size());
    return;
  }
  const double r = segment.radius;
  const double theta = sigma / r;
  const double c = std::cos(theta);
  const double s = std::sin(theta);
  if (q) {
    const double h = std::sin(0.5 * theta);
    *q = segment.p + r * (-2.0 * h * h * segment.x + s * segment.y);  // cos - 1 = -2 sin^2(theta/2)
  }
  if (dq_ds) *dq_ds = c * segment.y - s * segment.x;
  if (d2q_ds2) *d2q_ds2 = -(c * segment.x + s * segment.y) / r;
}

}  // namespace totg_internal

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
// Consecutive waypoints closer than this (rad or m) are one waypoint.
constexpr double kDuplicateTolerance = 1e-9;
// Corners that turn by less than this (rad) are not blended: the path kinks
// by at most this much, so the velocity direction jumps by < 1e-6 |qd|.
constexpr double kCollinearAngle = 1e-6;
// Corners within this (rad) of a full reversal are stops: the blend's plane
// is ill-defined there and its radius tends to 0 anyway.
constexpr double kReversalAngle = 1e-6;
// Blends of a radius below this fraction of the polyline's length are stops
// (the motion nearly stops on them anyway, and their grid would approach the
// resolution of s).
constexpr double kMinRadiusFraction = 1e-6;
// |f'_k| below this: joint k does not move along the path at that point.
constexpr double kZeroTangent = 1e-12;
// Relative slack on feasibility tests, for rounding only.
constexpr double kRelativeSlack = 1e-12;
// Profile knots closer than this fraction of their stretch's length merge
// (segment boundaries excepted): a step's sddot = dx / (2 ds) is only as
// precise as ds is relative to s.
constexpr double kMergeFraction = 1e-10;

Status Failed(const std::string& message) {
  return WithReason(absl::InternalError(message), "TIME_PARAMETERIZATION_FAILED");
}

Status Validate(const Eigen::MatrixXd& waypoints, const TimingLimits& limits,
                const TimingOptions& options) {
  if (waypoints.rows() == 0 || waypoints.cols() == 0) {
    return InvalidArgument("INVALID_WAYPOINTS",
                           fmt::format("waypoints is {} x {}; need at least one waypoint (row) "
                                       "of at least one joint (column)",
                                       waypoints.rows(), waypoints.cols()));
  }
  for (Eigen::Index t = 0; t < waypoints.rows(); ++t) {
    for (Eigen::Index k = 0; k < waypoints.cols(); ++k) {
      if (!std::isfinite(waypoints(t, k))) {
        return InvalidArgument(
            "NON_FINITE_VALUE",
            fmt::format("waypoints({}, {}) = {}; must be finite", t, k, waypoints(t, k)));
      }
    }
  }
  const auto check_limits = [&](const Eigen::VectorXd& v, std::string_view field,
                                std::string_view reason) -> Status {
    if (v.size() != waypoints.cols()) {
      return InvalidArgument(
          "LIMITS_SIZE_MISMATCH",
          fmt::format("TimingLimits.{} has {} entries; the waypoints have {} joints", field,
                      v.size(), waypoints.cols()));
    }
    for (Eigen::Index k = 0; k < v.size(); ++k) {
      if (!(v(k) > 0 && std::isfinite(v(k)))) {
        return InvalidArgument(
            reason,
            fmt::format("TimingLimits.{}[{}] = {}; must be positive and finite", field, k, v(k)));
      }
    }
    return absl::OkStatus();
  };
  TRAJOPT_RETURN_IF_ERROR(
      check_limits(limits.max_velocity, "max_velocity", "INVALID_VELOCITY_LIMIT"));
  TRAJOPT_RETURN_IF_ERROR(
      check_limits(limits.max_acceleration, "max_acceleration", "INVALID_ACCELERATION_LIMIT"));
  const auto check_scaling = [](double f, std::string_view field) -> Status {
    if (!(f > 0 && f <= 1)) {
      return InvalidArgument("INVALID_SCALING_FACTOR",
                             fmt::format("TimingLimits.{} = {}; must be in (0, 1]", field, f));
    }
    return absl::OkStatus();
  };
  TRAJOPT_RETURN_IF_ERROR(check_scaling(limits.velocity_scaling, "velocity_scaling"));
  TRAJOPT_RETURN_IF_ERROR(check_scaling(limits.acceleration_scaling, "acceleration_scaling"));
  if (!(options.max_deviation >= 0 && std::isfinite(options.max_deviation))) {
    return InvalidArgument("INVALID_TIMING_OPTIONS",
                           fmt::format("TimingOptions.max_deviation = {}; must be >= 0 and finite",
                                       options.max_deviation));
  }
  if (!(options.blend_step_rad >= 1e-4 && options.blend_step_rad <= 0.1)) {
    return InvalidArgument("INVALID_TIMING_OPTIONS",
                           fmt::format("TimingOptions.blend_step_rad = {}; must be in [1e-4, 0.1]",
                                       options.blend_step_rad));
  }
  return absl::OkStatus();
}

// ---------------------------------------------------------------------------
// Path (Sec. III): lines between the waypoints, circular blends at corners.

struct BlendedPath {
  std::vector<Segment> segments;
  // Each stretch between stops, as [first, last) segment indices: it starts
  // and ends at rest.
  std::vector<std::pair<int, int>> pieces;
  // s of each point, or of the middle of its blend.
  std::vector<double> point_s;
};

BlendedPath BuildPath(const std::vector<Eigen::VectorXd>& points, double max_deviation) {
  const int n = static_cast<int>(points.size());
  std::vector<double> lengths(n - 1);
  std::vector<Eigen::VectorXd> directions(n - 1);
  double total = 0;
  for (int i = 0; i + 1 < n; ++i) {
    const Eigen::VectorXd d = points[i + 1] - points[i];
    lengths[i] = d.norm();
    directions[i] = d / lengths[i];
    total += lengths[i];
  }
  struct Corner {
    bool blend = false;
    bool stop = false;
    double ell = 0;     // distance from the corner to either tangent point
    double radius = 0;  // blend radius
    double angle = 0;   // the angle the tangent turns through
    Eigen::VectorXd x;  // unit vector from the blend's centre to its start
  };
  std::vector<Corner> corners(n);
  for (int i = 1; i + 1 < n; ++i) {
    const Eigen::VectorXd& y_in = directions[i - 1];
    const Eigen::VectorXd& y_out = directions[i];
    const double sum = (y_in + y_out).norm();   // 2 cos(angle / 2)
    const double diff = (y_out - y_in).norm();  // 2 sin(angle / 2)
    const double angle = 2.0 * std::atan2(diff, sum);
    Corner& c = corners[i];
    if (angle < kCollinearAngle) continue;
    if (std::numbers::pi - angle < kReversalAngle || max_deviation == 0) {
      c.stop = true;
      continue;
    }
    const double sin_half = 0.5 * diff;
    const double cos_half = 0.5 * sum;
    const double sin_quarter = std::sin(0.25 * angle);
    const double one_minus_cos_half = 2.0 * sin_quarter * sin_quarter;
    // The corner's distance to the arc is ell (1 - cos(a/2)) / sin(a/2) <= max_deviation.
    const double ell = std::min(
        {0.5 * lengths[i - 1], 0.5 * lengths[i], max_deviation * sin_half / one_minus_cos_half});
    const double radius = ell * cos_half / sin_half;          // ell / tan(angle / 2)
    Eigen::VectorXd normal = y_out - y_in.dot(y_out) * y_in;  // towards the centre
    const double normal_norm = normal.norm();
    if (!(radius >= kMinRadiusFraction * total) || !(normal_norm > 0)) {
      c.stop = true;
      continue;
    }
    c.blend = true;
    c.ell = ell;
    c.radius = radius;
    c.angle = angle;
    c.x = -normal / normal_norm;
  }

  BlendedPath path;
  double s = 0;
  int piece_start = 0;
  path.point_s.assign(n, 0.0);
  for (int i = 0; i + 1 < n; ++i) {
    const double ell0 = corners[i].blend ? corners[i].ell : 0.0;
    const double ell1 = corners[i + 1].blend ? corners[i + 1].ell : 0.0;
    const double line_length = lengths[i] - ell0 - ell1;
    if (line_length > 1e-9 * lengths[i]) {
      Segment line;
      line.s0 = s;
      line.length = line_length;
      line.p = ell0 == 0 ? points[i] : Eigen::VectorXd(points[i] + ell0 * directions[i]);
      line.y = directions[i];
      path.segments.push_back(std::move(line));
      s += line_length;
    }
    path.point_s[i + 1] = s;
    if (i + 2 >= n) break;
    const Corner& c = corners[i + 1];
    if (c.blend) {
      Segment arc;
      arc.s0 = s;
      arc.radius = c.radius;
      arc.length = c.angle * c.radius;
      arc.p = points[i + 1] - c.ell * directions[i];
      arc.x = c.x;
      arc.y = directions[i];
      path.segments.push_back(std::move(arc));
      path.point_s[i + 1] = s + 0.5 * path.segments.back().length;
      s += path.segments.back().length;
    } else if (c.stop) {
      const int end = static_cast<int>(path.segments.size());
      path.pieces.emplace_back(piece_start, end);
      piece_start = end;
    }
  }
  path.pieces.emplace_back(piece_start, static_cast<int>(path.segments.size()));
  return path;
}

// ---------------------------------------------------------------------------
// Phase plane (Sec. IV-VI) of one stretch between stops, in x = sdot^2 over
// its own s (from 0). Between consecutive profile knots x is linear in s, i.e.
// sddot = dx/ds / 2 is constant.

struct Knot {
  double s;
  double x;
};

class PhasePlane {
 public:
  PhasePlane(const std::vector<Segment>& segments, int first, int last, const Eigen::VectorXd& v,
             const Eigen::VectorXd& a, double step_rad);

  Status Solve();
  const std::vector<Knot>& profile() const { return profile_; }

 private:
  enum class Meet { kNone, kFound, kAbove };

  int num_grid() const { return static_cast<int>(s_.size()); }
  // The grid points at the start and end of interval m (a knot between two
  // intervals of one blend is one point; a segment boundary is one per side).
  int Start(int m) const { return start_point_[m]; }
  int End(int m) const { return start_point_[m] + 1; }
  const double* fp(int e) const { return &fp_[e * K_]; }
  const double* fpp(int e) const { return &fpp_[e * K_]; }

  void AddPoint(const Eigen::VectorXd& fp, const Eigen::VectorXd& fpp, bool curved);
  double AccelerationLimit(int e) const;
  bool SddotRange(int e, double x, double* lo, double* hi) const;
  bool Arc(int m, double x, bool forward, double* other) const;
  bool StepOk(int m, double x, bool forward) const;
  bool Forward(int g, int* fail_g);
  double LimitAt(int e);
  bool LeavesForward(int j);
  bool SwitchingPoint(int j, int fail_g, double* x);
  bool Backward(int j, double x);
  Meet Cross(const Knot& hi, const Knot& lo, Knot* meet) const;
  double ProfileAt(double s) const;
  void Push(double s, double x);
  void Splice(const Knot& meet);

  int K_;
  const Eigen::VectorXd& v_;
  const Eigen::VectorXd& a_;
  // Grid: knots s_[g]; interval m = [s_[m], s_[m + 1]] lies on one segment.
  std::vector<double> s_;
  std::vector<char> is_line_;       // per interval
  std::vector<double> line_sddot_;  // line: max |sddot| = min_k a_k / |f'_k|
  std::vector<int> start_point_;    // per interval: its first grid point
  // Per grid point, K values each for the vectors:
  std::vector<double> fp_, fpp_;  // f'_k, f''_k
  // a_k / |f'_k|: the half-width of joint k's sddot interval (inf if f'_k = 0).
  std::vector<double> half_;
  std::vector<double> slope_;  // -f''_k / f'_k: its centre is slope_k x (0 if f'_k = 0)
  std::vector<double> xv_;     // velocity limit curve min_k v_k^2 / f'_k^2
  std::vector<double> xz_;     // min a_k / |f''_k| over the joints with f'_k = 0
  std::vector<char> curved_;   // on a blend
  std::vector<double> limit_;  // cache of LimitAt(e) (NaN: unset)
  std::vector<Knot> profile_;  // increasing s
  std::vector<Knot> back_;     // the backward curve being integrated, decreasing s
  long steps_ = 0;
  long max_steps_ = 0;
};

PhasePlane::PhasePlane(const std::vector<Segment>& segments, int first, int last,
                       const Eigen::VectorXd& v, const Eigen::VectorXd& a, double step_rad)
    : K_(static_cast<int>(v.size())), v_(v), a_(a) {
  // Reserve for the grid: a line is one interval, a blend of angle alpha
  // ceil(alpha / step) plus at most 2 K corner points.
  size_t intervals = 0;
  for (int i = first; i < last; ++i) {
    const Segment& seg = segments[i];
    intervals +=
        seg.radius == 0
            ? 1
            : static_cast<size_t>(std::ceil(seg.length / seg.radius / step_rad)) + 2 * K_ + 1;
  }
  s_.reserve(intervals + 1);
  is_line_.reserve(intervals);
  line_sddot_.reserve(intervals);
  start_point_.reserve(intervals);
  const size_t points = intervals + 2 * (last - first);
  for (auto* vec : {&fp_, &fpp_, &half_, &slope_}) vec->reserve(points * K_);
  xv_.reserve(points);
  xz_.reserve(points);
  curved_.reserve(points);

  // Blend steps are subdivided where following the velocity limit curve
  // would overshoot it between grid points by more than this (relative, in
  // x): v_k^2 / f'_k^2 is convex in s, and x, linear between grid points, is
  // its chord, which exceeds it by up to (dtheta^2 / 4)(1 + 3 tan^2 psi_k)
  // with f'_k = amp_k cos psi_k. Only joints whose velocity limit could bind
  // count (within 2x of the least, and below r |a|, which bounds the
  // acceleration limit curve since |q''|^2 = sddot^2 + x^2 / r^2 on a circle).
  constexpr double kChordTolerance = 2.5e-4;
  constexpr int kMaxSubdivision = 64;
  const double a_norm = a.norm();

  s_.push_back(0);
  double s = 0;
  const Eigen::VectorXd zero = Eigen::VectorXd::Zero(K_);
  Eigen::VectorXd fp_b(K_), fpp_b(K_);
  std::vector<double> uniform, special, thetas, cosines, sines, chord;
  for (int i = first; i < last; ++i) {
    const Segment& seg = segments[i];
    if (seg.radius == 0) {
      start_point_.push_back(static_cast<int>(xv_.size()));
      AddPoint(seg.y, zero, false);
      AddPoint(seg.y, zero, false);
      s_.push_back(s + seg.length);
      is_line_.push_back(true);
      line_sddot_.push_back(*std::min_element(half_.end() - K_, half_.end()));
      s += seg.length;
      continue;
    }
    // Uniform steps plus the points where some f'_k = 0, where the
    // acceleration limit curve has a corner (a typical switching point).
    const double r = seg.radius;
    const double alpha = seg.length / r;
    const int n = std::max(1, static_cast<int>(std::ceil(alpha / step_rad)));
    uniform.clear();
    special.clear();
    for (int j = 0; j <= n; ++j) uniform.push_back(alpha * j / n);
    for (int k = 0; k < K_; ++k) {
      if (std::hypot(seg.x(k), seg.y(k)) < kZeroTangent) continue;
      double theta = std::atan2(seg.y(k), seg.x(k));  // -x_k sin + y_k cos = 0
      if (theta < 0) theta += std::numbers::pi;
      for (double t : {theta, theta + std::numbers::pi}) {
        if (t > 0 && t < alpha) special.push_back(t);
      }
    }
    std::sort(special.begin(), special.end());
    thetas.resize(uniform.size() + special.size());
    std::merge(uniform.begin(), uniform.end(), special.begin(), special.end(), thetas.begin());
    const double min_gap = 1e-3 * alpha / n;
    size_t kept = 1;  // thetas[0] = 0
    for (size_t j = 1; j + 1 < thetas.size(); ++j) {
      if (thetas[j] - thetas[kept - 1] > min_gap && alpha - thetas[j] > min_gap) {
        thetas[kept++] = thetas[j];
      }
    }
    thetas[kept++] = alpha;
    thetas.resize(kept);
    // (1 + 3 tan^2 psi) / 4 of the binding joints at each grid point; none
    // bind on a blend where r |a| (above the acceleration limit curve) is
    // below every v_k^2 / amp_k^2 (below the velocity limit curve).
    cosines.resize(kept);
    sines.resize(kept);
    chord.assign(kept, 0.0);
    bool velocity_may_bind = false;
    for (int k = 0; k < K_; ++k) {
      const double amp2 = seg.x(k) * seg.x(k) + seg.y(k) * seg.y(k);
      velocity_may_bind |= v_(k) * v_(k) < r * a_norm * amp2;
    }
    for (size_t j = 0; j < kept; ++j) {
      cosines[j] = std::cos(thetas[j]);
      sines[j] = std::sin(thetas[j]);
      if (!velocity_may_bind) continue;
      double least = r * a_norm;
      for (int k = 0; k < K_; ++k) {
        const double f = seg.y(k) * cosines[j] - seg.x(k) * sines[j];
        if (std::abs(f) >= kZeroTangent) least = std::min(least, v_(k) * v_(k) / (f * f));
      }
      for (int k = 0; k < K_; ++k) {
        const double f = seg.y(k) * cosines[j] - seg.x(k) * sines[j];
        const double nk = seg.x(k) * cosines[j] + seg.y(k) * sines[j];
        if (std::abs(f) < kZeroTangent || v_(k) * v_(k) > 2 * least * f * f) continue;
        chord[j] = std::max(chord[j], (1 + 3 * nk * nk / (f * f)) / 4);
      }
    }
    const auto add = [&](double theta, double c, double sn, bool last_knot) {
      fp_b = c * seg.y - sn * seg.x;
      fpp_b = -(c * seg.x + sn * seg.y) / r;
      if (theta > 0) {  // an interval from the previous point
        start_point_.push_back(static_cast<int>(xv_.size()) - 1);
        s_.push_back(last_knot ? s + seg.length : s + theta * r);
        is_line_.push_back(false);
        line_sddot_.push_back(0.0);
      }
      AddPoint(fp_b, fpp_b, true);
    };
    for (size_t j = 0; j < kept; ++j) {
      if (j > 0) {
        const double dtheta = thetas[j] - thetas[j - 1];
        const double excess = dtheta * dtheta * std::max(chord[j - 1], chord[j]);
        const int pieces = std::clamp(
            static_cast<int>(std::ceil(std::sqrt(excess / kChordTolerance))), 1, kMaxSubdivision);
        for (int p = 1; p < pieces; ++p) {
          const double t = thetas[j - 1] + dtheta * p / pieces;
          add(t, std::cos(t), std::sin(t), false);
        }
      }
      add(thetas[j], cosines[j], sines[j], j + 1 == kept);
    }
    s += seg.length;
  }
  const long g = num_grid();
  max_steps_ = 1000 * g + 100000;
  limit_.assign(xv_.size(), std::numeric_limits<double>::quiet_NaN());
}

void PhasePlane::AddPoint(const Eigen::VectorXd& fp, const Eigen::VectorXd& fpp, bool curved) {
  double xv = kInf, xz = kInf;
  for (int k = 0; k < K_; ++k) {
    fp_.push_back(fp(k));
    fpp_.push_back(fpp(k));
    if (std::abs(fp(k)) < kZeroTangent) {
      half_.push_back(kInf);
      slope_.push_back(0);
      if (fpp(k) != 0) xz = std::min(xz, a_(k) / std::abs(fpp(k)));
      continue;
    }
    const double inv = 1 / fp(k);
    half_.push_back(a_(k) * std::abs(inv));
    slope_.push_back(-fpp(k) * inv);
    xv = std::min(xv, v_(k) * v_(k) * inv * inv);
  }
  xv_.push_back(xv);
  xz_.push_back(xz);
  curved_.push_back(curved);
}

// The acceleration limit curve (the paper's sdot_max^acc, squared): the
// largest x at which the sddot intervals of all joints, slope_k x +- half_k,
// still intersect, i.e. the least (half_k + half_j) / |slope_k - slope_j| over
// pairs, and xz for joints with f'_k = 0. (Compared by cross-multiplication:
// one division instead of one per pair.)
double PhasePlane::AccelerationLimit(int e) const {
  const double* half = &half_[e * K_];
  const double* slope = &slope_[e * K_];
  double num = xz_[e], den = 1;
  for (int k = 0; k < K_; ++k) {
    if (half[k] == kInf) continue;
    for (int j = k + 1; j < K_; ++j) {
      if (half[j] == kInf) continue;
      const double d = std::abs(slope[k] - slope[j]);
      const double n = half[k] + half[j];
      if (d > 0 && n * den < num * d) {
        num = n;
        den = d;
      }
    }
  }
  return num / den;
}

// [lo, hi] of sddot with |f'_k sddot + f''_k x| <= a_k for all k at end e.
bool PhasePlane::SddotRange(int e, double x, double* lo, double* hi) const {
  if (x > xz_[e] * (1 + kRelativeSlack)) return false;
  const double* half = &half_[e * K_];
  const double* slope = &slope_[e * K_];
  double l = -kInf, h = kInf;
  for (int k = 0; k < K_; ++k) {
    const double mid = slope[k] * x;
    l = std::max(l, mid - half[k]);
    h = std::min(h, mid + half[k]);
  }
  *lo = l;
  *hi = h;
  return l <= h + kRelativeSlack * (std::abs(l) + std::abs(h));
}

// One step on blend interval m, from x at its start (forward) or at its end
// (backward): the largest x' at the other end (up to the velocity limit
// curve) such that the constant sddot = +-(x' - x) / (2 ds) meets the
// acceleration limits at both ends. False when none does: the profile has run
// into a limit curve.
bool PhasePlane::Arc(int m, double x, bool forward, double* other) const {
  const double ds = s_[m + 1] - s_[m];
  const int known = forward ? Start(m) : End(m);
  const int unknown = forward ? End(m) : Start(m);
  double u_lo, u_hi;
  if (!SddotRange(known, x, &u_lo, &u_hi)) return false;
  // x' = x + sign 2 ds sddot.
  const double sign = forward ? 1 : -1;
  double lo = std::max(0.0, x + 2 * ds * std::min(sign * u_lo, sign * u_hi));
  double hi = std::min(xv_[unknown], x + 2 * ds * std::max(sign * u_lo, sign * u_hi));
  const double* f = fp(unknown);
  const double* ff = fpp(unknown);
  for (int k = 0; k < K_; ++k) {
    // At the unknown end, f'_k sddot + f''_k x' in [-a_k, a_k], times 2 ds:
    // (f'_k + sign 2 ds f''_k) x' - f'_k x in [-2 ds a_k, 2 ds a_k].
    const double c = f[k] + sign * 2 * ds * ff[k];
    const double b = f[k] * x;
    const double w = 2 * ds * a_(k);
    if (std::abs(c) < 1e-14) {
      if (std::abs(b) > w * (1 + kRelativeSlack)) return false;
      continue;
    }
    const double inv = 1 / c;
    double l = (b - w) * inv, h = (b + w) * inv;
    if (c < 0) std::swap(l, h);
    lo = std::max(lo, l);
    hi = std::min(hi, h);
  }
  if (!std::isfinite(hi) || !(lo <= hi + kRelativeSlack * (std::abs(lo) + std::abs(hi))))
    return false;
  *other = std::max(hi, 0.0);
  return true;
}

bool PhasePlane::StepOk(int m, double x, bool forward) const {
  if (is_line_[m]) return x <= xv_[Start(m)] * (1 + kRelativeSlack);
  double other;
  return Arc(m, x, forward, &other);
}

void PhasePlane::Push(double s, double x) {
  if (s > profile_.back().s) profile_.push_back({s, x});
}

// Integrates forward with the largest sddot from profile_.back() (at grid
// knot g), following the velocity limit curve where it binds. Returns true at
// the end; false with *fail_g = the knot where no step is feasible.
bool PhasePlane::Forward(int g, int* fail_g) {
  for (int m = g; m + 1 < num_grid(); ++m) {
    *fail_g = m;
    if (++steps_ > max_steps_) return false;
    double x0 = profile_.back().x;
    if (is_line_[m]) {
      // Exact: sddot = A up to the velocity limit V2, then coast.
      const double v2 = xv_[Start(m)];
      const double accel = line_sddot_[m];
      if (x0 > v2 * (1 + kRelativeSlack)) return false;
      x0 = std::min(x0, v2);
      const double sa = s_[m], sb = s_[m + 1];
      if (x0 < v2) {
        const double sc = sa + (v2 - x0) / (2 * accel);
        if (sc < sb) {
          Push(sc, v2);
          Push(sb, v2);
          continue;
        }
      }
      Push(sb, std::min(v2, x0 + 2 * accel * (sb - sa)));
    } else {
      double x1;
      if (!Arc(m, x0, /*forward=*/true, &x1)) return false;
      Push(s_[m + 1], x1);
    }
  }
  return true;
}

// The limit curve min(acceleration limit, velocity limit) at grid point e.
double PhasePlane::LimitAt(int e) {
  double& cached = limit_[e];
  if (std::isnan(cached)) cached = curved_[e] ? std::min(xv_[e], AccelerationLimit(e)) : xv_[e];
  return cached;
}

// The paper's switching-point condition on the side after grid knot j: from
// the limit curve at s_[j] the forward profile leaves it downwards (or the
// curve is slack there). On the acceleration limit curve only one sddot* is
// feasible, and the profile leaves if its slope 2 sddot* in (s, x) is below
// the curve's; on the velocity limit curve it can follow the curve if the
// curve's sddot = slope / 2 is at least the smallest feasible one. Where the
// forward integration has failed, these conditions hold first at the
// switching point (tangent points, the corners where some f'_k = 0 and the
// velocity-limit-curve switching points), or at a segment boundary where the
// limit curve jumps up (discontinuities); a boundary where it drops is a
// switching point if the condition holds just after it.
bool PhasePlane::LeavesForward(int j) {
  const int m = j;
  if (is_line_[m]) return true;
  const double right = LimitAt(Start(m));
  const double left = LimitAt(End(j - 1));
  if (right > left * (1 + 1e-9)) return true;
  const double slope = (LimitAt(End(m)) - right) / (s_[m + 1] - s_[m]);
  double u_lo, u_hi;
  SddotRange(Start(m), right, &u_lo, &u_hi);
  if (right < xv_[Start(m)]) return u_lo + u_hi <= slope;  // 2 sddot* <= slope
  return 0.5 * slope >= u_lo;
}

// For a switching point at grid knot j: the largest x = sdot^2 (up to the
// limit curve, and below the forward profile where that stopped at j) from
// which the grid steps to both neighbours are feasible. The grid's
// constant-sddot steps put this a little below the continuous limit curve
// (by O(blend_step_rad)); feasibility shrinks towards x = 0 (the step
// constraints are convex and hold at rest), so bisection finds it.
bool PhasePlane::SwitchingPoint(int j, int fail_g, double* x) {
  double hi = std::min(LimitAt(End(j - 1)), LimitAt(Start(j)));
  if (j == fail_g) hi = std::min(hi, profile_.back().x * (1 - 1e-12));
  if (!(hi > 0 && std::isfinite(hi))) return false;
  const auto ok = [&](double xc) {
    return StepOk(j - 1, xc, /*forward=*/false) && StepOk(j, xc, /*forward=*/true);
  };
  if (ok(hi * (1 - 1e-9))) {
    *x = hi * (1 - 1e-9);
    return true;
  }
  double lo = 0;
  for (int i = 0; i < 30; ++i) {
    const double mid = 0.5 * (lo + hi);
    (ok(mid) ? lo : hi) = mid;
  }
  *x = lo;
  return lo > 0;
}

double PhasePlane::ProfileAt(double s) const {
  if (s >= profile_.back().s) return profile_.back().x;
  if (s <= profile_.front().s) return profile_.front().x;
  auto it = std::upper_bound(profile_.begin(), profile_.end(), s,
                             [](double v, const Knot& k) { return v < k.s; });
  const Knot& b = *it;
  const Knot& a = *(it - 1);
  return a.x + (b.x - a.x) * (s - a.s) / (b.s - a.s);
}

// Where the backward piece from `hi` down to `lo` (x linear in s) first meets
// the profile, scanning from its high end.
PhasePlane::Meet PhasePlane::Cross(const Knot& hi, const Knot& lo, Knot* meet) const {
  const double end = profile_.back().s;
  if (lo.s > end) return Meet::kNone;
  const auto curve = [&](double s) {
    return hi.s > lo.s ? lo.x + (hi.x - lo.x) * (s - lo.s) / (hi.s - lo.s) : hi.x;
  };
  const double r = std::min(hi.s, end);
  const double d_r = curve(r) - ProfileAt(r);
  if (d_r >= 0) {
    // Only at the profile's end, and then by rounding only: the backward
    // curve cannot start above a feasible forward profile.
    if (r < hi.s && d_r > 1e-9 * std::max(ProfileAt(r), 1e-300)) return Meet::kAbove;
    *meet = {r, ProfileAt(r)};
    return Meet::kFound;
  }
  auto it = std::lower_bound(profile_.begin(), profile_.end(), r,
                             [](const Knot& k, double v) { return k.s < v; });
  int i = static_cast<int>(it - profile_.begin()) - 1;
  double s_prev = r, d_prev = d_r;
  const auto found = [&](double s_left, double d_left) {
    const double s = s_left + (s_prev - s_left) * d_left / (d_left - d_prev);
    *meet = {s, ProfileAt(s)};
    return Meet::kFound;
  };
  for (; i >= 0 && profile_[i].s > lo.s; --i) {
    const double d = curve(profile_[i].s) - profile_[i].x;
    if (d >= 0) return found(profile_[i].s, d);
    s_prev = profile_[i].s;
    d_prev = d;
  }
  const double d_lo = lo.x - ProfileAt(lo.s);
  if (d_lo >= 0) return found(lo.s, d_lo);
  return Meet::kNone;
}

void PhasePlane::Splice(const Knot& meet) {
  auto it = std::lower_bound(profile_.begin(), profile_.end(), meet.s,
                             [](const Knot& k, double v) { return k.s < v; });
  profile_.erase(it, profile_.end());
  if (profile_.empty() || meet.s > profile_.back().s) profile_.push_back(meet);
  for (auto k = back_.rbegin(); k != back_.rend(); ++k) {
    if (k->s > profile_.back().s) profile_.push_back(*k);
  }
}

// Integrates backward with the smallest sddot from (s_[j], x) until the curve
// meets the profile, and splices it in (the profile then ends at (s_[j], x)).
// False if the curve runs into a limit curve first.
bool PhasePlane::Backward(int j, double x) {
  back_.clear();
  back_.push_back({s_[j], x});
  for (int m = j - 1; m >= 0; --m) {
    if (++steps_ > max_steps_) return false;
    const double sa = s_[m], sb = s_[m + 1];
    const double xb = back_.back().x;
    Knot pieces[2];
    int num_pieces = 0;
    if (is_line_[m]) {
      const double v2 = xv_[Start(m)];
      const double accel = line_sddot_[m];
      if (xb > v2 * (1 + kRelativeSlack)) return false;
      const double xa = xb + 2 * accel * (sb - sa);
      if (xa <= v2) {
        pieces[num_pieces++] = {sa, xa};
      } else {
        const double sv = sb - (v2 - std::min(xb, v2)) / (2 * accel);
        if (sv > sa && sv < sb) pieces[num_pieces++] = {sv, v2};
        pieces[num_pieces++] = {sa, v2};
      }
    } else {
      double x0;
      if (!Arc(m, xb, /*forward=*/false, &x0)) return false;
      pieces[num_pieces++] = {sa, x0};
    }
    for (int p = 0; p < num_pieces; ++p) {
      Knot meet;
      switch (Cross(back_.back(), pieces[p], &meet)) {
        case Meet::kAbove:
          return false;
        case Meet::kFound:
          Splice(meet);
          return true;
        case Meet::kNone:
          back_.push_back(pieces[p]);
          break;
      }
    }
  }
  return false;  // cannot happen: the profile starts at x = 0
}

Status PhasePlane::Solve() {
  profile_ = {{0.0, 0.0}};
  const int last = num_grid() - 1;
  int g = 0;
  int next_candidate = 1;
  // Each round resumes at a switching point beyond the previous one.
  for (int round = 0; round <= last; ++round) {
    int fail_g = 0;
    if (Forward(g, &fail_g)) break;
    // The next switching point after the failure: backward from it until the
    // profile is met, then forward again. Should the paper's condition find
    // none whose backward curve gets back (near a corner of the limit curve a
    // coarse grid can put the discrete limit well below the continuous one),
    // fall back to every grid point in turn, at its discrete limit: the
    // profile then creeps along the limit curve a point at a time.
    bool resumed = false;
    for (bool fallback : {false, true}) {
      int failures = 0;
      for (int j = std::max({1, next_candidate, fail_g}); j < last && steps_ <= max_steps_; ++j) {
        double x;
        if ((!fallback && !LeavesForward(j)) || !SwitchingPoint(j, fail_g, &x)) continue;
        if (!Backward(j, x)) {
          if (!fallback && ++failures == 2) break;
          continue;
        }
        g = j;
        next_candidate = j + 1;
        resumed = true;
        break;
      }
      if (resumed) break;
    }
    if (steps_ > max_steps_) {
      return Failed(fmt::format("phase-plane integration took more than {} steps", max_steps_));
    }
    if (!resumed) break;  // no switching point before the end: the end is the next one
  }
  if (!Backward(last, 0.0)) {
    return Failed(fmt::format(
        "the backward integration from the end (s = {}) did not meet the forward profile",
        s_[last]));
  }
  return absl::OkStatus();
}

// ---------------------------------------------------------------------------
// Output: the profile as steps of constant sddot, and the final check.

// The smallest uniform time scale lambda >= 1 that keeps a step within the
// limits everywhere (velocities scale by 1/lambda, accelerations by
// 1/lambda^2). On a line the limits are exact at the ends (f' constant, x
// linear in s). On a blend, h_k = f'_k^2 x (= qd_k^2) and g_k = f'_k sddot +
// f''_k x (= qdd_k) are bounded over the step by their largest value at n + 1
// evenly spaced points plus (ds / n)^2 / 8 times a bound on their second
// derivative in s (the most a C2 function exceeds its piecewise-linear
// interpolant): with f''' = -f' / r^2 and f'''' = -f'' / r^2 on a circle,
// |h''| <= 4 amp^2 x / r^2 + 8 amp^2 |sddot| / r and |g''| <= (5 |sddot| amp +
// amp x / r) / r^2, amp_k = |(x_k, y_k)| >= |f'_k|, r |f''_k|. n = 1 first; 8
// and 64 only when the bound exceeds a limit by more than 1e-3.
//
// amp, inv_v2 = 1 / v^2 and inv_a = 1 / a are per joint; *trig caches cos and
// sin of the last angle (steps are contiguous).
struct Trig {
  double theta = std::numeric_limits<double>::quiet_NaN();
  double c = 1, s = 0;
  void At(double t) {
    if (t != theta) {
      theta = t;
      c = std::cos(t);
      s = std::sin(t);
    }
  }
};
double StepScale(const Segment& seg, const std::vector<double>& amp, double sigma0, double ds,
                 double x0, double x1, const std::vector<double>& inv_v2,
                 const std::vector<double>& inv_a, Trig* trig) {
  const double u = (x1 - x0) / (2 * ds);
  const double x_max = std::max(x0, x1);
  const int K = static_cast<int>(inv_a.size());
  double ratio_v = 0, ratio_a = 0;  // bounds of (|qd| / v)^2 and |qdd| / a
  if (seg.radius == 0) {
    for (int k = 0; k < K; ++k) {
      const double y = seg.y(k);
      ratio_v = std::max(ratio_v, y * y * x_max * inv_v2[k]);
      ratio_a = std::max(ratio_a, std::abs(y * u) * inv_a[k]);
    }
    return std::max({1.0, std::sqrt(ratio_v), std::sqrt(ratio_a)});
  }
  const double r = seg.radius, inv_r = 1 / r;
  const double th0 = sigma0 * inv_r, th1 = (sigma0 + ds) * inv_r;
  const double abs_u = std::abs(u);
  constexpr int kMaxSamples = 64;
  std::array<double, kMaxSamples + 1> cs, sn, xs;
  trig->At(th0);
  cs[0] = trig->c;
  sn[0] = trig->s;
  trig->At(th1);  // left cached for the next step's th0
  for (int n : {1, 8, kMaxSamples}) {
    for (int i = 1; i < n; ++i) {
      const double t = th0 + (th1 - th0) * i / n;
      cs[i] = std::cos(t);
      sn[i] = std::sin(t);
    }
    cs[n] = trig->c;
    sn[n] = trig->s;
    for (int i = 0; i <= n; ++i) xs[i] = x0 + (x1 - x0) * i / n;
    ratio_v = 0;
    ratio_a = 0;
    const double h = ds / n;
    for (int k = 0; k < K; ++k) {
      const double xk = seg.x(k), yk = seg.y(k);
      const double a2 = amp[k] * amp[k];
      const double h_bend = h * h / 8 * (4 * a2 * x_max * inv_r * inv_r + 8 * a2 * abs_u * inv_r);
      const double g_bend =
          h * h / 8 * (5 * abs_u * amp[k] + amp[k] * x_max * inv_r) * inv_r * inv_r;
      double h_max = 0, g_max = 0;
      for (int i = 0; i <= n; ++i) {
        const double fp = yk * cs[i] - xk * sn[i];              // f'_k
        const double fpp = -(xk * cs[i] + yk * sn[i]) * inv_r;  // f''_k
        h_max = std::max(h_max, fp * fp * xs[i]);
        g_max = std::max(g_max, std::abs(fp * u + fpp * xs[i]));
      }
      ratio_v = std::max(ratio_v, (h_max + h_bend) * inv_v2[k]);
      ratio_a = std::max(ratio_a, (g_max + g_bend) * inv_a[k]);
    }
    // Refine only where the bound would cost more than ~0.05% of the
    // duration: on the limit curve the end values are at the limits and the
    // bound exceeds them by O(ds^2) however many samples are taken.
    if (ratio_v <= 1 + 1e-3 && ratio_a <= 1 + 1e-3) break;
  }
  return std::max({1.0, std::sqrt(ratio_v), std::sqrt(ratio_a)});
}

// Turns one stretch's profile into steps appended to `steps`, starting at
// time *t_s; advances *t_s.
Status AppendSteps(const std::vector<Segment>& segments, int first, int last,
                   const std::vector<Knot>& profile, const Eigen::VectorXd& v,
                   const Eigen::VectorXd& a, std::vector<Step>* steps, double* t_s) {
  // Segment starts in the stretch's own s.
  std::vector<double> starts;
  double s = 0;
  for (int i = first; i < last; ++i) {
    starts.push_back(s);
    s += segments[i].length;
  }
  const double length = s;
  const auto segment_at = [&](double s_mid) {
    auto it = std::upper_bound(starts.begin(), starts.end(), s_mid);
    return static_cast<int>(it - starts.begin()) - 1;
  };
  const auto is_boundary = [&](double s_k) {
    return s_k == length || std::binary_search(starts.begin(), starts.end(), s_k);
  };
  // Merge knots closer than kMergeFraction of the stretch, keeping segment
  // boundaries (every step must lie on one segment).
  const double tol = kMergeFraction * length;
  std::vector<Knot> knots;
  for (const Knot& k : profile) {
    if (!std::isfinite(k.x) || !std::isfinite(k.s)) {
      return Failed("non-finite phase-plane state (are the limits extreme?)");
    }
    const Knot clamped{k.s, std::max(k.x, 0.0)};
    if (knots.empty()) {
      knots.push_back(clamped);
      continue;
    }
    if (k.s - knots.back().s > tol) {
      knots.push_back(clamped);
    } else if (is_boundary(k.s) && !is_boundary(knots.back().s)) {
      knots.back() = clamped;
    }
  }
  if (knots.size() < 2 || knots.front().s != 0 || knots.back().s != length) {
    return Failed("the phase-plane profile does not span the path");
  }
  knots.front().x = 0;  // at rest
  knots.back().x = 0;
  // The final check (see StepScale): one uniform time scale for the stretch.
  const int K = static_cast<int>(v.size());
  std::vector<double> inv_v2(K), inv_a(K), amp(K);
  for (int k = 0; k < K; ++k) {
    inv_v2[k] = 1 / (v(k) * v(k));
    inv_a[k] = 1 / a(k);
  }
  std::vector<int> step_segment(knots.size() - 1);
  for (size_t j = 0; j + 1 < knots.size(); ++j) {
    step_segment[j] = segment_at(0.5 * (knots[j].s + knots[j + 1].s));
  }
  double lambda = 1;
  int amp_segment = -1;
  Trig trig;
  for (size_t j = 0; j + 1 < knots.size(); ++j) {
    const int seg = step_segment[j];
    const Segment& segment = segments[first + seg];
    if (segment.radius > 0 && amp_segment != seg) {
      for (int k = 0; k < K; ++k) amp[k] = std::hypot(segment.x(k), segment.y(k));
      amp_segment = seg;
    }
    lambda = std::max(lambda,
                      StepScale(segment, amp, knots[j].s - starts[seg], knots[j + 1].s - knots[j].s,
                                knots[j].x, knots[j + 1].x, inv_v2, inv_a, &trig));
  }
  if (!std::isfinite(lambda)) return Failed("non-finite limit check (are the limits extreme?)");
  const double x_scale = 1 / (lambda * lambda);
  steps->reserve(steps->size() + knots.size());
  for (size_t j = 0; j + 1 < knots.size(); ++j) {
    const int seg = step_segment[j];
    const double ds = knots[j + 1].s - knots[j].s;
    const double x0 = knots[j].x * x_scale, x1 = knots[j + 1].x * x_scale;
    const double sdot0 = std::sqrt(x0), sdot1 = std::sqrt(x1);
    const double dt = 2 * ds / (sdot0 + sdot1);
    if (!(dt > 0 && std::isfinite(dt))) {
      return Failed(fmt::format("the profile stops inside the path (s = {})", knots[j].s));
    }
    Step step;
    step.t0_s = *t_s;
    step.segment = first + seg;
    step.sigma0 = knots[j].s - starts[seg];
    step.length = ds;
    step.sdot0 = sdot0;
    step.sddot = (x1 - x0) / (2 * ds);
    steps->push_back(step);
    *t_s += dt;
  }
  return absl::OkStatus();
}

}  // namespace

StatusOr<TimedPath> TimeParameterize(const Eigen::MatrixXd& waypoints, const TimingLimits& limits,
                                     const TimingOptions& options) {
  TRAJOPT_RETURN_IF_ERROR(Validate(waypoints, limits, options));
  const Eigen::VectorXd v = limits.max_velocity * limits.velocity_scaling;
  const Eigen::VectorXd a = limits.max_acceleration * limits.acceleration_scaling;

  // Drop consecutive duplicates; the last waypoint is kept exactly.
  std::vector<Eigen::VectorXd> points;
  std::vector<int> point_of(waypoints.rows());  // input row -> its point
  for (Eigen::Index t = 0; t < waypoints.rows(); ++t) {
    Eigen::VectorXd q = waypoints.row(t).transpose();
    if (!points.empty() && (q - points.back()).norm() <= kDuplicateTolerance) {
      if (t + 1 == waypoints.rows() && points.size() > 1) points.back() = std::move(q);
      point_of[t] = static_cast<int>(points.size()) - 1;
      continue;
    }
    points.push_back(std::move(q));
    point_of[t] = static_cast<int>(points.size()) - 1;
  }

  TimedPath path;
  path.num_joints_ = static_cast<int>(waypoints.cols());
  path.start_ = points.front();
  path.waypoint_s_.assign(waypoints.rows(), 0.0);
  if (points.size() == 1) return path;

  BlendedPath blended = BuildPath(points, options.max_deviation);
  for (Eigen::Index t = 0; t < waypoints.rows(); ++t) {
    path.waypoint_s_[t] = blended.point_s[point_of[t]];
  }
  double t_s = 0;
  for (const auto& [first, last] : blended.pieces) {
    PhasePlane plane(blended.segments, first, last, v, a, options.blend_step_rad);
    TRAJOPT_RETURN_IF_ERROR(plane.Solve());
    TRAJOPT_RETURN_IF_ERROR(
        AppendSteps(blended.segments, first, last, plane.profile(), v, a, &path.steps_, &t_s));
  }
  path.duration_s_ = t_s;
  path.path_length_ = blended.segments.back().s0 + blended.segments.back().length;
  path.segments_ = std::move(blended.segments);
  return path;
}

std::vector<std::pair<double, double>> TimedPath::BlendIntervals() const {
  std::vector<std::pair<double, double>> blends;
  for (const Segment& seg : segments_) {
    if (seg.radius > 0) blends.emplace_back(seg.s0, seg.s0 + seg.length);
  }
  return blends;
}

std::vector<double> TimedPath::WaypointTimes() const {
  std::vector<double> times;
  times.reserve(waypoint_s_.size());
  // Steps are contiguous in s as in time: walk them once, in order.
  size_t i = 0;
  for (const double s : waypoint_s_) {
    if (steps_.empty() || s <= 0) {
      times.push_back(0.0);
      continue;
    }
    if (s >= path_length_) {  // the end, exactly
      times.push_back(duration_s_);
      continue;
    }
    auto step_s0 = [&](size_t k) { return segments_[steps_[k].segment].s0 + steps_[k].sigma0; };
    while (i + 1 < steps_.size() && step_s0(i + 1) <= s) ++i;
    const Step& step = steps_[i];
    // sigma = sdot0 tau + sddot tau^2 / 2 on the step, solved for tau >= 0.
    const double ds = std::clamp(s - step_s0(i), 0.0, step.length);
    // tau = 2 ds / (sdot0 + sqrt(sdot0^2 + 2 sddot ds)): no cancellation for
    // either sign of sddot.
    const double root = std::sqrt(std::max(0.0, step.sdot0 * step.sdot0 + 2 * step.sddot * ds));
    const double tau = step.sdot0 + root > 0 ? 2 * ds / (step.sdot0 + root) : 0.0;
    times.push_back(std::clamp(step.t0_s + tau, 0.0, duration_s_));
  }
  return times;
}

void TimedPath::PathPosition(double s, Eigen::VectorXd* q, Eigen::VectorXd* dq_ds,
                             Eigen::VectorXd* d2q_ds2) const {
  if (segments_.empty()) {
    if (q) *q = start_;
    if (dq_ds) dq_ds->setZero(num_joints_);
    if (d2q_ds2) d2q_ds2->setZero(num_joints_);
    return;
  }
  s = std::clamp(s, 0.0, path_length_);
  auto it =
      std::upper_bound(segments_.begin(), segments_.end(), s,
                       [](double v, const totg_internal::Segment& seg) { return v < seg.s0; });
  const int i = std::max(0, static_cast<int>(it - segments_.begin()) - 1);
  const Segment& seg = segments_[i];
  totg_internal::Evaluate(seg, std::clamp(s - seg.s0, 0.0, seg.length), q, dq_ds, d2q_ds2);
}

void TimedPath::Sample(double t_s, Eigen::VectorXd* q, Eigen::VectorXd* qd,
                       Eigen::VectorXd* qdd) const {
  if (steps_.empty()) {
    if (q) *q = start_;
    if (qd) qd->setZero(num_joints_);
    if (qdd) qdd->setZero(num_joints_);
    return;
  }
  t_s = std::clamp(t_s, 0.0, duration_s_);
  auto it = std::upper_bound(steps_.begin(), steps_.end(), t_s,
                             [](double v, const Step& step) { return v < step.t0_s; });
  const Step& step = steps_[std::max(0, static_cast<int>(it - steps_.begin()) - 1)];
  const double tau = t_s - step.t0_s;
  const double sigma = std::clamp(step.sigma0 + (step.sdot0 + 0.5 * step.sddot * tau) * tau,
                                  step.sigma0, step.sigma0 + step.length);
  const double sdot = std::max(0.0, step.sdot0 + step.sddot * tau);
  Eigen::VectorXd fp, fpp;
  totg_internal::Evaluate(segments_[step.segment], sigma, q, &fp, &fpp);
  if (qd) *qd = fp * sdot;
  if (qdd) *qdd = fp * step.sddot + fpp * (sdot * sdot);
}

StatusOr<TimedPoints> SampleAtPeriod(const TimedPath& path, double period_s) {
  constexpr double kMaxPoints = 1e7;
  if (!(period_s > 0 && std::isfinite(period_s))) {
    return InvalidArgument("INVALID_SAMPLE_PERIOD",
                           fmt::format("period_s = {}; must be positive and finite", period_s));
  }
  const double duration = path.duration_s();
  const double count = std::floor(duration / period_s);
  if (!(count < kMaxPoints)) {
    return InvalidArgument("INVALID_SAMPLE_PERIOD",
                           fmt::format("period_s = {} gives more than {:g} points over {} s",
                                       period_s, kMaxPoints, duration));
  }
  std::vector<double> times;
  times.reserve(static_cast<size_t>(count) + 2);
  for (long i = 0; i <= static_cast<long>(count); ++i) times.push_back(i * period_s);
  if (duration - times.back() <= 1e-9 * period_s) {
    times.back() = duration;
  } else {
    times.push_back(duration);
  }
  TimedPoints points;
  const int n = static_cast<int>(times.size());
  const int k = path.num_joints();
  points.positions.resize(n, k);
  points.velocities.resize(n, k);
  points.accelerations.resize(n, k);
  Eigen::VectorXd q, qd, qdd;
  for (int i = 0; i < n; ++i) {
    path.Sample(times[i], &q, &qd, &qdd);
    points.positions.row(i) = q.transpose();
    points.velocities.row(i) = qd.transpose();
    points.accelerations.row(i) = qdd.transpose();
  }
  points.time_from_start_s = std::move(times);
  return points;
}

}  // namespace trajopt::planning
