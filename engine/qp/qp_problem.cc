#include "engine/qp/qp_problem.h"

#include <cmath>

#include <fmt/format.h>

namespace trajopt::qp {
namespace {

Status Invalid(const std::string& message) { return InvalidArgument("INVALID_QP", message); }

Status CheckFinite(const SparseMatrix& M, const char* name) {
  for (int k = 0; k < M.outerSize(); ++k) {
    for (SparseMatrix::InnerIterator it(M, k); it; ++it) {
      if (!std::isfinite(it.value())) {
        return Invalid(fmt::format("QpProblem.{}({}, {}) = {} is not finite", name, it.row(),
                                   it.col(), it.value()));
      }
    }
  }
  return absl::OkStatus();
}

}  // namespace

Status Validate(const QpProblem& problem) {
  const int n = problem.num_variables();
  const int m = problem.num_constraints();
  if (problem.P.rows() != n || problem.P.cols() != n) {
    return Invalid(fmt::format("QpProblem.P is {}x{}; must be {}x{} (size of q)", problem.P.rows(),
                               problem.P.cols(), n, n));
  }
  if (problem.A.rows() != m || problem.A.cols() != n) {
    return Invalid(fmt::format("QpProblem.A is {}x{}; must be {}x{} (size of l x size of q)",
                               problem.A.rows(), problem.A.cols(), m, n));
  }
  if (problem.u.size() != m) {
    return Invalid(
        fmt::format("QpProblem.u has size {}; must be {} (size of l)", problem.u.size(), m));
  }
  TRAJOPT_RETURN_IF_ERROR(CheckFinite(problem.P, "P"));
  TRAJOPT_RETURN_IF_ERROR(CheckFinite(problem.A, "A"));
  for (int j = 0; j < n; ++j) {
    if (!std::isfinite(problem.q[j])) {
      return Invalid(fmt::format("QpProblem.q[{}] = {} is not finite", j, problem.q[j]));
    }
  }
  for (int i = 0; i < m; ++i) {
    if (std::isnan(problem.l[i]) || std::isnan(problem.u[i]) || problem.l[i] > problem.u[i] ||
        problem.l[i] == INFINITY || problem.u[i] == -INFINITY) {
      return Invalid(
          fmt::format("QpProblem.l[{}] = {}, QpProblem.u[{}] = {}; need -inf <= l <= u <= inf, l < "
                      "inf, u > -inf",
                      i, problem.l[i], i, problem.u[i]));
    }
  }
  return absl::OkStatus();
}

double Objective(const QpProblem& problem, const Eigen::VectorXd& x) {
  const Eigen::VectorXd Px = problem.P.selfadjointView<Eigen::Upper>() * x;
  return 0.5 * x.dot(Px) + problem.q.dot(x);
}

}  // namespace trajopt::qp
