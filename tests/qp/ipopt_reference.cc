#include "tests/qp/ipopt_reference.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include <IpIpoptApplication.hpp>
#include <IpIpoptData.hpp>
#include <IpTNLP.hpp>

#include "engine/qp/sparse_products.h"

namespace trajopt::qp::testing {
namespace {

using Ipopt::Index;
using Ipopt::Number;

constexpr double kIpoptInf = 2e19;

double ToIpopt(double bound) {
  if (bound == INFINITY) return kIpoptInf;
  if (bound == -INFINITY) return -kIpoptInf;
  return bound;
}

class QpNlp : public Ipopt::TNLP {
 public:
  explicit QpNlp(const QpProblem& problem) : problem_(problem) {
    upper_ = problem.P.triangularView<Eigen::Upper>();
    upper_.makeCompressed();
    A_ = problem.A;
    A_.makeCompressed();
  }

  bool get_nlp_info(Index& n, Index& m, Index& nnz_jac_g, Index& nnz_h_lag,
                    IndexStyleEnum& index_style) override {
    n = problem_.num_variables();
    m = problem_.num_constraints();
    nnz_jac_g = static_cast<Index>(A_.nonZeros());
    nnz_h_lag = static_cast<Index>(upper_.nonZeros());
    index_style = C_STYLE;
    return true;
  }

  bool get_bounds_info(Index n, Number* x_l, Number* x_u, Index m, Number* g_l,
                       Number* g_u) override {
    for (Index j = 0; j < n; ++j) {
      x_l[j] = -kIpoptInf;
      x_u[j] = kIpoptInf;
    }
    for (Index i = 0; i < m; ++i) {
      g_l[i] = ToIpopt(problem_.l[i]);
      g_u[i] = ToIpopt(problem_.u[i]);
    }
    return true;
  }

  bool get_starting_point(Index n, bool, Number* x, bool, Number*, Number*, Index, bool,
                          Number*) override {
    for (Index j = 0; j < n; ++j) x[j] = 0.0;
    return true;
  }

  bool eval_f(Index n, const Number* x, bool, Number& obj_value) override {
    obj_value = Objective(problem_, Eigen::Map<const Eigen::VectorXd>(x, n));
    return true;
  }

  bool eval_grad_f(Index n, const Number* x, bool, Number* grad_f) override {
    const Eigen::Map<const Eigen::VectorXd> xv(x, n);
    Eigen::Map<Eigen::VectorXd>(grad_f, n) =
        Eigen::VectorXd(upper_.selfadjointView<Eigen::Upper>() * xv) + problem_.q;
    return true;
  }

  bool eval_g(Index n, const Number* x, bool, Index m, Number* g) override {
    Eigen::Map<Eigen::VectorXd>(g, m) = A_ * Eigen::Map<const Eigen::VectorXd>(x, n);
    return true;
  }

  bool eval_jac_g(Index, const Number*, bool, Index, Index, Index* iRow, Index* jCol,
                  Number* values) override {
    Index k = 0;
    for (int j = 0; j < A_.outerSize(); ++j) {
      for (SparseMatrix::InnerIterator it(A_, j); it; ++it, ++k) {
        if (values == nullptr) {
          iRow[k] = static_cast<Index>(it.row());
          jCol[k] = j;
        } else {
          values[k] = it.value();
        }
      }
    }
    return true;
  }

  bool eval_h(Index, const Number*, bool, Number obj_factor, Index, const Number*, bool, Index,
              Index* iRow, Index* jCol, Number* values) override {
    // Ipopt wants the lower triangle: entry (i, j) of the upper triangle is (j, i).
    Index k = 0;
    for (int j = 0; j < upper_.outerSize(); ++j) {
      for (SparseMatrix::InnerIterator it(upper_, j); it; ++it, ++k) {
        if (values == nullptr) {
          iRow[k] = j;
          jCol[k] = static_cast<Index>(it.row());
        } else {
          values[k] = obj_factor * it.value();
        }
      }
    }
    return true;
  }

  void finalize_solution(Ipopt::SolverReturn, Index n, const Number* x, const Number*,
                         const Number*, Index m, const Number*, const Number* lambda, Number,
                         const Ipopt::IpoptData* data, Ipopt::IpoptCalculatedQuantities*) override {
    x_ = Eigen::Map<const Eigen::VectorXd>(x, n);
    // Ipopt's Lagrangian is f + lambda'g, the sign convention of QpSolution::y.
    y_ = Eigen::Map<const Eigen::VectorXd>(lambda, m);
    iterations_ = data == nullptr ? 0 : static_cast<int>(data->iter_count());
  }

  Eigen::VectorXd x_, y_;
  int iterations_ = 0;

 private:
  const QpProblem& problem_;
  SparseMatrix upper_;
  SparseMatrix A_;
};

}  // namespace

Status IpoptQpSolver::DoSetup(const QpProblem& problem, const QpSettings& settings) {
  problem_ = problem;
  settings_ = settings;
  return absl::OkStatus();
}

void IpoptQpSolver::DoUpdateBounds(const Eigen::VectorXd& l, const Eigen::VectorXd& u) {
  problem_.l = l;
  problem_.u = u;
}

void IpoptQpSolver::DoSolve(QpSolution* solution) {
  QpSolution& sol = *solution;
  sol = QpSolution{};
  Ipopt::SmartPtr<QpNlp> nlp = new QpNlp(problem_);
  Ipopt::SmartPtr<Ipopt::IpoptApplication> app = IpoptApplicationFactory();
  app->Options()->SetIntegerValue("print_level", 0);
  app->Options()->SetStringValue("sb", "yes");
  app->Options()->SetNumericValue("tol", std::min(settings_.eps_abs, settings_.eps_rel));
  // Ipopt relaxes every bound by 1e-8 by default, which lowers the optimum of
  // LP-like QPs (90 hinge slacks at cost 200 move it by 1.8e-4): compare
  // against the exact bounds.
  app->Options()->SetNumericValue("bound_relax_factor", 0.0);
  app->Options()->SetStringValue("hessian_constant", "yes");
  app->Options()->SetStringValue("jac_c_constant", "yes");
  app->Options()->SetStringValue("jac_d_constant", "yes");
  app->Options()->SetStringValue("mu_strategy", "adaptive");
  app->Options()->SetIntegerValue("max_iter", settings_.max_iterations);
  if (app->Initialize() != Ipopt::Solve_Succeeded) return;
  const Ipopt::ApplicationReturnStatus status = app->OptimizeTNLP(nlp);
  const int n = problem_.num_variables(), m = problem_.num_constraints();
  sol.x = nlp->x_.size() == n ? nlp->x_ : Eigen::VectorXd::Zero(n);
  sol.y = nlp->y_.size() == m ? nlp->y_ : Eigen::VectorXd::Zero(m);
  sol.iterations = nlp->iterations_;
  switch (status) {
    case Ipopt::Solve_Succeeded:
    case Ipopt::Solved_To_Acceptable_Level:
      sol.status = QpStatus::kSolved;
      break;
    case Ipopt::Infeasible_Problem_Detected:
      sol.status = QpStatus::kPrimalInfeasible;
      sol.x.setZero();
      sol.y.setZero();
      break;
    case Ipopt::Diverging_Iterates:
      sol.status = QpStatus::kDualInfeasible;
      sol.x /= InfNorm(sol.x);
      sol.y.setZero();
      break;
    default:
      sol.status = QpStatus::kIterationLimit;
      break;
  }
  const Eigen::VectorXd Ax = problem_.A * sol.x;
  const Eigen::VectorXd dual = problem_.P.selfadjointView<Eigen::Upper>() * sol.x + problem_.q +
                               problem_.A.transpose() * sol.y;
  sol.primal_residual = InfNorm(Ax - Ax.cwiseMax(problem_.l).cwiseMin(problem_.u));
  sol.dual_residual = InfNorm(dual);
  sol.objective = sol.status == QpStatus::kSolved ? Objective(problem_, sol.x)
                                                  : std::numeric_limits<double>::quiet_NaN();
}

}  // namespace trajopt::qp::testing
