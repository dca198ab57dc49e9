#pragma once
// An OSQP-style ADMM solver for sparse convex QPs (qp_problem.h), written for
// the subproblems of sequential convex optimization (engine/sco).
//
// Why not a packaged solver: Debian 12 ships no OSQP, qpOASES or HiGHS. Of
// what it does ship, Ipopt needs about 58 ms per trajectory-sized QP, Clp's
// primal() returns wrong optima on QPs while reporting success, and Clp's
// barrier is slower still (measured, /work/shared/DEPENDENCIES.md). Ipopt is
// used as an independent reference in tests/qp only.
//
// Algorithm (Stellato et al., "OSQP", Math. Prog. Comp. 2020), one phase per
// function in admm_solver.cc:
//   - Setup: Ruiz equilibration of [P A'; A 0] and cost scaling, then one
//     sparse LDL' factorization (Eigen SimplicialLDLT) of the reduced,
//     positive definite system  P + sigma I + A' diag(rho) A.
//     Equality rows get rho * 1e3, free rows rho_min, as in OSQP.
//   - Solve: relaxed ADMM iterations; every `check_interval` iterations the
//     unscaled residuals are tested for optimality and the iterate deltas for
//     primal/dual infeasibility certificates; rho adapts (refactorizing only
//     when it changes by more than `adaptive_rho_tolerance`x).
//   - Polish: once the residuals are below `polish_tolerance_factor` times
//     the target (and at iterations 25, 50, 100, ... regardless), the active
//     set is guessed from the duals, the equality constrained QP on it is
//     solved directly (with iterative refinement), and the guess is corrected
//     by primal-dual active-set steps; the polished point is accepted when its
//     KKT residuals (including dual signs) meet the target. That makes solutions accurate to ~1e-9
//     instead of the ~1e-4 plain ADMM reaches cheaply, which the SCO merit ratio test needs.
//   - Updates: UpdateBounds/UpdateLinearCost keep the factorization (only
//     rho changes refactor); the last x, y, z warm-start the next Solve. Inside
//     an SCO trust-region loop only bounds change, so no refactorization.
//
// Not thread safe; one solver per worker.

#include <chrono>
#include <memory>

#include <Eigen/Core>

#include "engine/common/status.h"
#include "engine/qp/qp_problem.h"

namespace trajopt::qp {

struct AdmmSettings {
  double rho = 0.1;                      // initial ADMM step size (inequality rows)
  double sigma = 1e-6;                   // x-regularization, makes the system definite
  double alpha = 1.6;                    // over-relaxation in (0, 2)
  double eps_abs = 1e-6;                 // stop when ||Ax - z||inf <= eps_abs + eps_rel *
  double eps_rel = 1e-6;                 //   max(||Ax||, ||z||) and ||Px + q + A'y||inf <=
                                         //   eps_abs + eps_rel * max(||Px||, ||A'y||, ||q||)
  double eps_primal_infeasible = 1e-7;   // certificate tolerance, ||A'dy|| <= eps ||dy||
  double eps_dual_infeasible = 1e-7;     // certificate tolerance, ||P dx|| <= eps ||dx||
  int max_iterations = 10000;            // ADMM iterations per Solve
  int check_interval = 5;                // residual/certificate check period, >= 1
  bool adaptive_rho = true;              // rebalance rho from residual ratios
  double adaptive_rho_tolerance = 5.0;   // refactor only if rho changes by > this factor
  int adaptive_rho_interval = 25;        // iterations between rho adaptations, >= 1
  int scaling_iterations = 10;           // Ruiz equilibration passes, 0 = off
  bool polish = true;                    // active-set polishing (see above)
  double polish_tolerance_factor = 1e3;  // try polishing when residuals < factor * target
  double polish_delta = 1e-9;            // regularization of the polishing KKT system
  int polish_active_set_rounds = 8;      // active-set corrections per polish attempt
  int polish_refine_iterations = 5;      // iterative refinement steps on the polishing KKT
};

// "AdmmSettings.alpha = 2.5; must be in (0, 2)"; reason "INVALID_QP_SETTINGS".
Status Validate(const AdmmSettings& settings);

// What the solver determined; the state of `x`/`y` in each case is stated.
enum class QpStatus {
  kSolved,            // x, y meet eps_abs/eps_rel (or better, when polished)
  kPrimalInfeasible,  // y holds the certificate dy (A'dy ~ 0, u'dy+ + l'dy- < 0)
  kDualInfeasible,    // x holds the certificate dx (P dx ~ 0, q'dx < 0, A dx in rec. cone)
  kIterationLimit,    // x, y are the last ADMM iterate (not accurate)
};
const char* ToString(QpStatus status);

struct QpSolution {
  QpStatus status = QpStatus::kIterationLimit;
  Eigen::VectorXd x;             // primal solution, n (or certificate, see QpStatus)
  Eigen::VectorXd y;             // duals of l <= Ax <= u, m: y_i > 0 at upper, < 0 at lower bound
  double objective = 0.0;        // 0.5 x'Px + q'x (NaN unless kSolved)
  double primal_residual = 0.0;  // ||Ax - proj_[l,u](Ax)||inf, unscaled
  double dual_residual = 0.0;    // ||Px + q + A'y||inf, unscaled
  int iterations = 0;            // ADMM iterations in this Solve
  bool polished = false;         // x, y come from the polishing step
  int refactorizations = 0;      // rho updates in this Solve
  double rho = 0.0;              // final rho (use as AdmmSettings.rho of a similar QP)
  std::chrono::nanoseconds setup_time{0};  // last Setup (scaling + factorization)
  std::chrono::nanoseconds solve_time{0};  // this Solve, polishing included
};

class AdmmSolver {
 public:
  AdmmSolver();
  ~AdmmSolver();
  AdmmSolver(AdmmSolver&&) noexcept;
  AdmmSolver& operator=(AdmmSolver&&) noexcept;

  // Scales and factorizes `problem`; x, y, z start at zero. Reuses the
  // symbolic analysis of the previous Setup when the sparsity pattern of the
  // system is identical (successive SCO convexifications often are).
  Status Setup(const QpProblem& problem, const AdmmSettings& settings = {});

  // New bounds, same rows (an SCO trust-region step). Keeps the factorization
  // (the rho class of a row, equality or not, is fixed at Setup; a row that
  // turns into an equality is still solved correctly, only more slowly).
  Status UpdateBounds(const Eigen::VectorXd& l, const Eigen::VectorXd& u);
  // New linear cost q, same P and A. Keeps the factorization.
  Status UpdateLinearCost(const Eigen::VectorXd& q);
  // Starting point for the next Solve: x (size n) and y (size m, or empty for
  // zero duals). Without it, Solve starts from the previous solution.
  Status WarmStart(const Eigen::VectorXd& x, const Eigen::VectorXd& y = {});

  // Runs ADMM from the current (warm) start. Requires a successful Setup.
  const QpSolution& Solve();
  const QpSolution& solution() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// Convenience: Setup + Solve on a fresh solver.
StatusOr<QpSolution> SolveQp(const QpProblem& problem, const AdmmSettings& settings = {});

}  // namespace trajopt::qp
