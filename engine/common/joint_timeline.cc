#include "engine/common/joint_timeline.h"

#include <algorithm>
#include <cmath>

#include <fmt/format.h>

namespace trajopt {

JointTimeline JointTimeline::Resting(Eigen::VectorXd q) {
  return JointTimeline({0.0}, {std::move(q)});
}

StatusOr<JointTimeline> JointTimeline::Create(std::vector<double> times_s,
                                              std::vector<Eigen::VectorXd> positions) {
  if (times_s.empty() || positions.empty()) {
    return InvalidArgument("EMPTY_TRAJECTORY", "timeline: no points");
  }
  if (times_s.size() != positions.size()) {
    return InvalidArgument(
        "TRAJECTORY_SIZE_MISMATCH",
        fmt::format("timeline: {} times for {} positions", times_s.size(), positions.size()));
  }
  for (size_t i = 0; i < times_s.size(); ++i) {
    if (positions[i].size() != positions[0].size()) {
      return InvalidArgument("TRAJECTORY_SIZE_MISMATCH",
                             fmt::format("timeline point {}: {} values, point 0 has {}", i,
                                         positions[i].size(), positions[0].size()));
    }
    if (!std::isfinite(times_s[i]) || !positions[i].allFinite()) {
      return InvalidArgument("NON_FINITE_VALUE", fmt::format("timeline point {}: non-finite", i));
    }
    if (i > 0 && !(times_s[i] > times_s[i - 1])) {
      return InvalidArgument("TIMES_NOT_INCREASING",
                             fmt::format("timeline point {}: time {} s is not after {} s", i,
                                         times_s[i], times_s[i - 1]));
    }
  }
  return JointTimeline(std::move(times_s), std::move(positions));
}

Eigen::VectorXd JointTimeline::At(double t) const {
  if (t <= times_s_.front()) return positions_.front();
  if (t >= times_s_.back()) return positions_.back();
  const size_t i = std::upper_bound(times_s_.begin(), times_s_.end(), t) - times_s_.begin();
  const double f = (t - times_s_[i - 1]) / (times_s_[i] - times_s_[i - 1]);
  return positions_[i - 1] + f * (positions_[i] - positions_[i - 1]);
}

std::vector<double> JointTimeline::BreakpointsIn(double begin, double end) const {
  std::vector<double> inside;
  for (auto it = std::upper_bound(times_s_.begin(), times_s_.end(), begin);
       it != times_s_.end() && *it < end; ++it) {
    inside.push_back(*it);
  }
  return inside;
}

JointTimeline JointTimeline::Then(double t, const JointTimeline& tail) const {
  std::vector<double> times;
  std::vector<Eigen::VectorXd> positions;
  for (size_t i = 0; i < times_s_.size() && times_s_[i] < t; ++i) {
    times.push_back(times_s_[i]);
    positions.push_back(positions_[i]);
  }
  // Here at t, resting until the tail begins (where this motion is at t).
  times.push_back(t);
  positions.push_back(At(t));
  for (size_t i = 0; i < tail.times_s_.size(); ++i) {
    if (tail.times_s_[i] <= t) continue;
    times.push_back(tail.times_s_[i]);
    positions.push_back(tail.positions_[i]);
  }
  return JointTimeline(std::move(times), std::move(positions));
}

}  // namespace trajopt
