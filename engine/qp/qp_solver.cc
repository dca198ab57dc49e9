#include "engine/qp/qp_solver.h"

#include <cassert>
#include <cmath>
#include <limits>
#include <vector>

#include <fmt/format.h>

#include "engine/qp/interior_point_solver.h"

namespace trajopt::qp {

Status Validate(const QpSettings& s) {
  auto bad = [](const char* field, double value, const char* rule) {
    return InvalidArgument("INVALID_QP_SETTINGS",
                           fmt::format("QpSettings.{} = {}; must be {}", field, value, rule));
  };
  if (!(s.eps_abs >= 0)) return bad("eps_abs", s.eps_abs, ">= 0");
  if (!(s.eps_rel >= 0)) return bad("eps_rel", s.eps_rel, ">= 0");
  if (!(s.eps_abs > 0 || s.eps_rel > 0)) return bad("eps_abs", s.eps_abs, "> 0 when eps_rel = 0");
  if (s.max_iterations < 1) return bad("max_iterations", s.max_iterations, ">= 1");
  if (s.max_kkt_terms < 1)
    return bad("max_kkt_terms", static_cast<double>(s.max_kkt_terms), ">= 1");
  return absl::OkStatus();
}

int64_t KktTermsOfRow(int64_t nonzeros, double l, double u) {
  constexpr double kInf = std::numeric_limits<double>::infinity();
  if (nonzeros < 2 || l == u) return 0;
  return ((u < kInf ? 1 : 0) + (l > -kInf ? 1 : 0)) * nonzeros * (nonzeros + 1) / 2;
}

Status CheckKktTerms(int64_t terms, const QpSettings& settings) {
  if (terms <= settings.max_kkt_terms) return absl::OkStatus();
  return WithReason(absl::ResourceExhaustedError(fmt::format(
                        "the QP's KKT matrix would be assembled from {} terms; at most {} "
                        "(QpSettings.max_kkt_terms)",
                        terms, settings.max_kkt_terms)),
                    "QP_TOO_LARGE");
}

const char* ToString(QpStatus status) {
  switch (status) {
    case QpStatus::kSolved:
      return "solved";
    case QpStatus::kPrimalInfeasible:
      return "primal infeasible";
    case QpStatus::kDualInfeasible:
      return "dual infeasible";
    case QpStatus::kIterationLimit:
      return "iteration limit";
  }
  return "unknown";
}

Status QpSolver::Setup(const QpProblem& problem, const QpSettings& settings) {
  ready_ = false;
  TRAJOPT_RETURN_IF_ERROR(Validate(problem));
  TRAJOPT_RETURN_IF_ERROR(Validate(settings));
  const int m = problem.num_constraints();
  std::vector<int64_t> row_nonzeros(m, 0);
  for (int j = 0; j < problem.A.outerSize(); ++j) {
    for (SparseMatrix::InnerIterator it(problem.A, j); it; ++it) ++row_nonzeros[it.row()];
  }
  int64_t kkt_terms = 0;
  for (int i = 0; i < m; ++i) {
    kkt_terms += KktTermsOfRow(row_nonzeros[i], problem.l[i], problem.u[i]);
  }
  TRAJOPT_RETURN_IF_ERROR(CheckKktTerms(kkt_terms, settings));
  TRAJOPT_RETURN_IF_ERROR(DoSetup(problem, settings));
  num_constraints_ = m;
  ready_ = true;
  return absl::OkStatus();
}

Status QpSolver::UpdateBounds(const Eigen::VectorXd& l, const Eigen::VectorXd& u) {
  if (!ready_) return FailedPrecondition("QP_NOT_SET_UP", "UpdateBounds before Setup");
  const int m = num_constraints_;
  if (l.size() != m || u.size() != m) {
    return InvalidArgument("INVALID_QP",
                           fmt::format("UpdateBounds: l and u must have {} entries", m));
  }
  for (int i = 0; i < m; ++i) {
    if (std::isnan(l[i]) || std::isnan(u[i]) || l[i] > u[i]) {
      return InvalidArgument(
          "INVALID_QP", fmt::format("UpdateBounds: l[{0}] = {1} > u[{0}] = {2}", i, l[i], u[i]));
    }
  }
  DoUpdateBounds(l, u);
  return absl::OkStatus();
}

const QpSolution& QpSolver::Solve() {
  if (!ready_) {
    solution_ = QpSolution{};
    return solution_;
  }
  const auto t0 = std::chrono::steady_clock::now();
  DoSolve(&solution_);
  solution_.solve_time = std::chrono::steady_clock::now() - t0;
  return solution_;
}

std::unique_ptr<QpSolver> MakeQpSolver(QpBackend backend) {
  switch (backend) {
    case QpBackend::kInteriorPoint:
      return std::make_unique<InteriorPointSolver>();
  }
  assert(false && "MakeQpSolver: not a QpBackend");
  return nullptr;
}

}  // namespace trajopt::qp
