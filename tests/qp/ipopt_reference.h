#pragma once
// Ipopt (coinor-libipopt-dev) as a second QP backend, for the tests only: an
// interior-point method that shares no code with engine/qp's, the reference
// the QP zoo compares every backend with. Each Solve starts Ipopt afresh from
// x = 0; UpdateBounds only replaces the bounds.
//
// Ipopt stops when its scaled NLP error is below min(eps_abs, eps_rel), after
// at most max_iterations; it relaxes no bound. Its outcomes map to kSolved
// (Solve_Succeeded, Solved_To_Acceptable_Level), kPrimalInfeasible
// (Infeasible_Problem_Detected, with no certificate: y = 0), kDualInfeasible
// (Diverging_Iterates, x the last iterate normalized) and kIterationLimit
// (every other one, x and y the last iterate).

#include <memory>

#include "engine/qp/qp_problem.h"
#include "engine/qp/qp_solver.h"

namespace trajopt::qp::testing {

class IpoptQpSolver final : public QpSolver {
 private:
  Status DoSetup(const QpProblem& problem, const QpSettings& settings) override;
  void DoUpdateBounds(const Eigen::VectorXd& l, const Eigen::VectorXd& u) override;
  void DoSolve(QpSolution* solution) override;

  QpProblem problem_;
  QpSettings settings_;
};

}  // namespace trajopt::qp::testing
