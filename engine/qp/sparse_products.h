#pragma once
// The products and the norm that the phases of the interior-point solver
// (presolve.h, kkt_system.h, interior_point_solver.cc) share.

#include <Eigen/Core>
#include <Eigen/SparseCore>

namespace trajopt::qp {

using RowMajorMatrix = Eigen::SparseMatrix<double, Eigen::RowMajor, int>;

inline double InfNorm(const Eigen::VectorXd& v) {
  return v.size() == 0 ? 0.0 : v.lpNorm<Eigen::Infinity>();
}

// sum + (outer vector k of M)'x, summed in order: a row of a row-major M,
// or a column of a column-major M. Plain loops; Eigen's sparse-dense
// product, which goes through its evaluators, made the bounds updates of
// the benchmark QPs 9% slower in K's assembly and the Newton step's
// products.
template <typename Matrix>
double OuterDot(const Matrix& M, Eigen::Index k, const Eigen::VectorXd& x, double sum = 0.0) {
  const int* index = M.innerIndexPtr();
  const double* value = M.valuePtr();
  for (int p = M.outerIndexPtr()[k]; p < M.outerIndexPtr()[k + 1]; ++p) {
    sum += value[p] * x[index[p]];
  }
  return sum;
}

// y = base + M x (base = 0 when null) for a compressed M (every matrix
// here is), by its outer vectors: M'x for a column-major M.
template <typename Matrix>
void MultiplyOuter(const Matrix& M, const Eigen::VectorXd& x, const double* base, double* y) {
  for (Eigen::Index k = 0; k < M.outerSize(); ++k) y[k] = OuterDot(M, k, x, base ? base[k] : 0.0);
}

}  // namespace trajopt::qp
