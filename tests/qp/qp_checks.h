#pragma once
// Small QPs and the optimality check shared by the QP zoo
// (qp_solver_test.cc) and the interior point's own tests.

#include <algorithm>
#include <cmath>
#include <vector>

#include <gtest/gtest.h>
#include <Eigen/Core>
#include <Eigen/SparseCore>

#include "engine/qp/qp_problem.h"
#include "engine/qp/qp_solver.h"

namespace trajopt::qp::testing {

using Triplets = std::vector<Eigen::Triplet<double>>;

inline SparseMatrix FromTriplets(int rows, int cols, const Triplets& t) {
  SparseMatrix M(rows, cols);
  M.setFromTriplets(t.begin(), t.end());
  return M;
}

// minimize 0.5 |x|^2 + q'x over two variables s.t. l <= Ax <= u.
inline QpProblem TwoVariableQp(const Eigen::VectorXd& q, const Triplets& a,
                               const Eigen::VectorXd& l, const Eigen::VectorXd& u) {
  QpProblem qp;
  qp.P = FromTriplets(2, 2, {{0, 0, 1.0}, {1, 1, 1.0}});
  qp.q = q;
  qp.A = FromTriplets(static_cast<int>(l.size()), 2, a);
  qp.l = l;
  qp.u = u;
  return qp;
}

// The KKT conditions of the returned solution, unscaled, relative to the
// data: for a convex QP, the proof of its optimality.
inline void ExpectKktSatisfied(const QpProblem& qp, const QpSolution& sol, double tol) {
  const Eigen::VectorXd Ax = qp.A * sol.x;
  const Eigen::VectorXd proj = Ax.cwiseMax(qp.l).cwiseMin(qp.u);
  const Eigen::VectorXd Px = qp.P.selfadjointView<Eigen::Upper>() * sol.x;
  const Eigen::VectorXd grad = Px + qp.q + qp.A.transpose() * sol.y;
  const double scale = 1.0 + std::max(qp.q.lpNorm<Eigen::Infinity>(), Px.lpNorm<Eigen::Infinity>());
  EXPECT_LE((Ax - proj).lpNorm<Eigen::Infinity>(), tol * (1.0 + Ax.lpNorm<Eigen::Infinity>()));
  EXPECT_LE(grad.lpNorm<Eigen::Infinity>(), tol * scale);
  for (int i = 0; i < qp.num_constraints(); ++i) {
    // Complementarity: a dual times the distance of its row to the bound it
    // pushes against is zero (to the tolerance), and a dual of a free side
    // is zero.
    if (sol.y[i] > 0) {
      ASSERT_LT(qp.u[i], INFINITY) << "row " << i;
      EXPECT_LE(sol.y[i] * (qp.u[i] - Ax[i]), tol * scale) << "row " << i;
    }
    if (sol.y[i] < 0) {
      ASSERT_GT(qp.l[i], -INFINITY) << "row " << i;
      EXPECT_LE(-sol.y[i] * (Ax[i] - qp.l[i]), tol * scale) << "row " << i;
    }
  }
}

}  // namespace trajopt::qp::testing
