#pragma once
// A QP shaped like one SCO subproblem of a joint-space trajectory (shared by
// tests/qp and bench/qp_bench.cc): `steps` waypoints of `joints` joints, the
// squared-velocity cost 0.5 sum_t |x_{t+1} - x_t|^2 on x + delta (delta are
// the QP variables), the trust region box |delta| <= trust_region inside the
// joint limits, fixed first and last waypoints, and `contacts` hinge pieces
// per interior step (Eq. 3: a'delta_t - s <= -b, s >= 0, cost mu * s) like
// linearized collision terms.

#include <cstdint>
#include <random>
#include <vector>

#include <Eigen/Core>
#include <Eigen/SparseCore>

#include "engine/qp/qp_problem.h"

namespace trajopt::qp::testing {

struct TrajectoryQpShape {
  int steps = 11;
  int joints = 7;
  int contacts = 10;  // hinge rows per interior step
  double trust_region = 0.1;
  double penalty = 200.0;  // mu * coefficient of each hinge
  std::uint32_t seed = 1;
};

inline QpProblem MakeTrajectoryQp(const TrajectoryQpShape& shape) {
  std::mt19937 rng(shape.seed);
  std::uniform_real_distribution<double> uniform(-1.0, 1.0);
  const int nx = shape.steps * shape.joints;
  const int interior = shape.steps - 2;
  const int ns = interior * shape.contacts;
  const int n = nx + ns;
  // Current iterate: a straight line with noise.
  Eigen::VectorXd x(nx);
  for (int t = 0; t < shape.steps; ++t) {
    for (int j = 0; j < shape.joints; ++j) {
      x[t * shape.joints + j] = 2.0 * t / (shape.steps - 1) - 1.0 + 0.05 * uniform(rng);
    }
  }
  std::vector<Eigen::Triplet<double>> p;
  for (int t = 0; t + 1 < shape.steps; ++t) {
    for (int j = 0; j < shape.joints; ++j) {
      const int a = t * shape.joints + j;
      const int b = a + shape.joints;
      p.emplace_back(a, a, 1.0);
      p.emplace_back(b, b, 1.0);
      p.emplace_back(a, b, -1.0);
      p.emplace_back(b, a, -1.0);
    }
  }
  QpProblem qp;
  qp.P.resize(n, n);
  qp.P.setFromTriplets(p.begin(), p.end());
  qp.q = Eigen::VectorXd::Zero(n);
  qp.q.head(nx) = qp.P.topLeftCorner(nx, nx) * x;
  qp.q.tail(ns).setConstant(shape.penalty);

  const int m = n + ns;
  std::vector<Eigen::Triplet<double>> a;
  qp.l.resize(m);
  qp.u.resize(m);
  for (int i = 0; i < n; ++i) a.emplace_back(i, i, 1.0);
  const double limit = 2.9;  // joint limits |x + delta| <= limit
  for (int i = 0; i < nx; ++i) {
    const int t = i / shape.joints;
    const bool fixed = t == 0 || t == shape.steps - 1;
    qp.l[i] = fixed ? 0.0 : std::max(-shape.trust_region, -limit - x[i]);
    qp.u[i] = fixed ? 0.0 : std::min(shape.trust_region, limit - x[i]);
  }
  qp.l.segment(nx, ns).setZero();
  qp.u.segment(nx, ns).setConstant(INFINITY);
  for (int t = 1; t + 1 < shape.steps; ++t) {
    for (int c = 0; c < shape.contacts; ++c) {
      const int row = n + (t - 1) * shape.contacts + c;
      const int slack = nx + (t - 1) * shape.contacts + c;
      // A linearized signed distance: gradient over the step's joints.
      for (int j = 0; j < shape.joints; ++j) {
        a.emplace_back(row, t * shape.joints + j, 0.5 * uniform(rng));
      }
      a.emplace_back(row, slack, -1.0);
      qp.l[row] = -INFINITY;
      qp.u[row] = -0.05 * uniform(rng);  // -b: half the pairs penetrate the margin
    }
  }
  qp.A.resize(m, n);
  qp.A.setFromTriplets(a.begin(), a.end());
  return qp;
}

// The same QP with the trust region scaled by `factor` (interior waypoints).
inline void ScaleTrustRegion(const TrajectoryQpShape& shape, double factor, Eigen::VectorXd* l,
                             Eigen::VectorXd* u) {
  const int begin = shape.joints;
  const int end = (shape.steps - 1) * shape.joints;
  for (int i = begin; i < end; ++i) {
    (*l)[i] *= factor;
    (*u)[i] *= factor;
  }
}

}  // namespace trajopt::qp::testing
