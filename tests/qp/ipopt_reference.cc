#include "tests/qp/ipopt_reference.h"

#include <cmath>
#include <vector>

#include <IpIpoptApplication.hpp>
#include <IpTNLP.hpp>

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
                         const Number*, Index, const Number*, const Number*, Number obj_value,
                         const Ipopt::IpoptData*, Ipopt::IpoptCalculatedQuantities*) override {
    x_ = Eigen::Map<const Eigen::VectorXd>(x, n);
    objective_ = obj_value;
  }

  Eigen::VectorXd x_;
  double objective_ = 0.0;

 private:
  const QpProblem& problem_;
  SparseMatrix upper_;
  SparseMatrix A_;
};

}  // namespace

IpoptResult SolveWithIpopt(const QpProblem& problem) {
  Ipopt::SmartPtr<QpNlp> nlp = new QpNlp(problem);
  Ipopt::SmartPtr<Ipopt::IpoptApplication> app = IpoptApplicationFactory();
  app->Options()->SetIntegerValue("print_level", 0);
  app->Options()->SetStringValue("sb", "yes");
  app->Options()->SetNumericValue("tol", 1e-10);
  // Ipopt relaxes every bound by 1e-8 by default, which lowers the optimum of
  // LP-like QPs (90 hinge slacks at cost 200 move it by 1.8e-4): compare
  // against the exact bounds.
  app->Options()->SetNumericValue("bound_relax_factor", 0.0);
  app->Options()->SetStringValue("hessian_constant", "yes");
  app->Options()->SetStringValue("jac_c_constant", "yes");
  app->Options()->SetStringValue("jac_d_constant", "yes");
  app->Options()->SetStringValue("mu_strategy", "adaptive");
  app->Options()->SetIntegerValue("max_iter", 3000);
  IpoptResult result;
  if (app->Initialize() != Ipopt::Solve_Succeeded) return result;
  const Ipopt::ApplicationReturnStatus status = app->OptimizeTNLP(nlp);
  result.status = static_cast<int>(status);
  result.x = nlp->x_;
  result.objective = nlp->objective_;
  if (status == Ipopt::Solve_Succeeded || status == Ipopt::Solved_To_Acceptable_Level) {
    result.outcome = IpoptResult::Outcome::kOptimal;
  } else if (status == Ipopt::Infeasible_Problem_Detected) {
    result.outcome = IpoptResult::Outcome::kInfeasible;
  }
  return result;
}

}  // namespace trajopt::qp::testing
