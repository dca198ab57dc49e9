#include "engine/planning/initialization.h"

#include <algorithm>
#include <cmath>
#include <random>

namespace trajopt::planning {

Eigen::MatrixXd StationaryTrajectory(const Eigen::VectorXd& start, int num_steps) {
  return start.transpose().replicate(num_steps, 1);
}

Eigen::MatrixXd StraightLineTrajectory(const Eigen::VectorXd& start, const Eigen::VectorXd& goal,
                                       int num_steps) {
  Eigen::MatrixXd m(num_steps, start.size());
  for (int t = 0; t < num_steps; ++t) {
    const double s = num_steps > 1 ? static_cast<double>(t) / (num_steps - 1) : 0.0;
    m.row(t) = ((1 - s) * start + s * goal).transpose();
  }
  return m;
}

Eigen::MatrixXd WaypointTrajectory(const Eigen::VectorXd& start, const Eigen::VectorXd& waypoint,
                                   const Eigen::VectorXd& goal, int num_steps) {
  const int mid = num_steps / 2;
  Eigen::MatrixXd m(num_steps, start.size());
  m.topRows(mid + 1) = StraightLineTrajectory(start, waypoint, mid + 1);
  m.bottomRows(num_steps - mid) = StraightLineTrajectory(waypoint, goal, num_steps - mid);
  return m;
}

std::vector<Eigen::VectorXd> SampleWaypoints(
    const Eigen::VectorXd& start, const Eigen::VectorXd& goal, const Eigen::VectorXd& lower,
    const Eigen::VectorXd& upper, int count,
    const std::function<bool(const Eigen::VectorXd&)>& collision_free) {
  const int K = static_cast<int>(start.size());
  const Eigen::VectorXd mid = 0.5 * (start + goal);
  Eigen::VectorXd lo(K), hi(K);
  for (int k = 0; k < K; ++k) {
    lo(k) = std::isfinite(lower(k)) ? lower(k) : mid(k) - M_PI;
    hi(k) = std::isfinite(upper(k)) ? upper(k) : mid(k) + M_PI;
  }
  // A fixed seed: the same problem always gets the same portfolio.
  std::mt19937_64 rng(0x7261'6a6f'7074ULL);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  std::vector<Eigen::VectorXd> waypoints;
  constexpr int kTriesPerRadius = 12;
  for (double radius : {0.25, 0.5, 0.75, 1.0}) {
    for (int i = 0; i < kTriesPerRadius && static_cast<int>(waypoints.size()) < count; ++i) {
      Eigen::VectorXd w(K);
      for (int k = 0; k < K; ++k) {
        const double sample = lo(k) + (hi(k) - lo(k)) * unit(rng);
        w(k) = std::clamp(mid(k) + radius * (sample - mid(k)), lo(k), hi(k));
      }
      if (collision_free(w)) waypoints.push_back(std::move(w));
    }
  }
  return waypoints;
}

}  // namespace trajopt::planning
