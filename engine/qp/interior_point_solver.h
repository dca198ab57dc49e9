#pragma once
// A primal-dual interior-point solver (Mehrotra predictor-corrector) for the
// sparse convex QPs of qp_problem.h, written for the subproblems of
// sequential convex optimization (engine/sco).
//
// Why not a packaged solver: Debian 12 ships no OSQP, qpOASES or HiGHS. Of
// what it does ship, Ipopt needs about 58 ms per trajectory-sized QP, Clp's
// primal() returns wrong optima on QPs while reporting success, and Clp's
// barrier is slower still (measured on this project's benchmark VM). Ipopt is
// a second backend in tests/qp only, the reference of the QP zoo.
//
// Why interior point and not ADMM: SCO subproblems are nearly linear programs
// (l1 penalty slacks with costs mu * c up to 1e5 and little curvature).
// First-order methods need the duals to climb to those costs by rho x
// residual per iteration; an OSQP-style ADMM measured here did not converge
// in 10,000 iterations on a 7-joint, 11-step trajectory QP. An interior-point
// method converges in 10-30 Newton steps whatever the cost scale, each one
// LDL' factorization of the block-banded reduced KKT system (a band LDL'
// when its natural order is banded, as a trajectory's is, else Eigen's
// SimplicialLDLT), and its answers are accurate to ~1e-9, which the SCO
// merit ratio test needs.
//
// Form solved (rows of l <= Ax <= u split by kind):
//   minimize 0.5 x'Px + q'x  s.t.  E x = b (rows with l == u),
//                                   G x + s = h, s >= 0 (each finite side),
// over the free variables: a variable with exactly one single-variable
// equality row (SCO's fixed start and goal) is substituted out first.
// Newton system per step, reduced to x and the equality duals:
//   [P + G' (Z/S) G + dx I    E'  ] [dx]   [-r_d - G'((Z/S) r_i - r_c/S)]
//   [E                      -de I ] [dy] = [-r_e                        ]
// The sparsity pattern and the order K is factorized in (see max_band_fill)
// are computed when the row kinds change (Setup, or bounds that turn a row
// into an equality); every Newton step refactorizes. The cold start is
// CVXOPT's, which puts the duals at the scale of the costs: on trajectory
// QPs 12-17 Newton steps, where unit duals took 41. After UpdateBounds the
// solve restarts from a still well-centred iterate of the last cold solve
// (Gondzio and Grothey's warm start for interior-point re-optimization): on
// trajectory QPs whose trust region is halved or doubled, 8-9 Newton steps
// instead of 12-13.
//
// The solver is split by phase: presolve.h (the rows split by kind, the
// fixed variables substituted out, and the way back), kkt_system.h (the
// Newton system: its pattern, eliminations, order and LDL') and
// interior_point_solver.cc (the cold start, the restart and the Newton loop).

#include <memory>

#include <Eigen/Core>

#include "engine/common/status.h"
#include "engine/qp/qp_problem.h"
#include "engine/qp/qp_solver.h"

namespace trajopt::qp {

// The interior point's own settings; the tolerances, the iteration limit and
// the size budget are the QpSettings of Setup.
struct InteriorPointSettings {
  // Fraction of the distance to the boundary a step may go (keeps s, z > 0).
  double step_to_boundary = 0.995;
  // Primal and dual regularization of the KKT system (it stays
  // quasi-definite, so LDL' needs no pivoting). The residuals are always
  // measured on the unregularized problem, so regularization slows the
  // Newton steps slightly but does not change the answer.
  double primal_regularization = 1e-10;
  double dual_regularization = 1e-8;
  // Once the duals (or x) grow past 1e4, a ray whose residual relative to
  // its size is below this, with a strictly improving objective, certifies
  // primal (or dual) infeasibility. A primal certificate rules out every x
  // with |x|_1 < |h'z + b'y| / |G'z + E'y|_inf, a bound these tests only
  // keep above 1: a feasible QP whose solutions are all large (rows scaled
  // 1e8 times the others, as a pose weight of 1e8 made them, and solutions
  // ~1e7) was reported primal infeasible. The solver does not rescale rows.
  double eps_infeasible = 1e-6;
  // The restart point of solves after UpdateBounds: the first iterate of the
  // last cold solve (after Setup, or after bounds that changed a row's kind)
  // whose mean complementarity s'z / m fell below this fraction of its
  // starting value. Its products s_i z_i are still far from zero, so the new
  // bounds' residual does not pin it to the boundary, as it would the final
  // iterate (which saved at most 2 of 12 Newton steps). A restart that ends
  // unsolved is followed by a cold solve. 0 solves every time from cold.
  double restart_mu_fraction = 3e-4;
  // K is factorized as a band matrix in its natural order (variables in
  // order, each equality row after the last variable it names) when that
  // band holds at most this many times K's entries (its lower triangle),
  // else by Eigen's sparse LDL' in AMD order. A trajectory QP's K is block
  // tridiagonal over its time steps: on the T = 11 benchmark QP its band
  // holds 1.6 times its entries (504 for 308), and the band LDL' took 17%
  // off a bounds update's time. 0: always the sparse LDL'.
  double max_band_fill = 4.0;
};

// "InteriorPointSettings.step_to_boundary = 1.5; must be in (0, 1)"; reason
// "INVALID_QP_SETTINGS".
Status Validate(const InteriorPointSettings& settings);

class InteriorPointSolver final : public QpSolver {
 public:
  // `settings` are validated by Setup.
  explicit InteriorPointSolver(const InteriorPointSettings& settings = {});
  ~InteriorPointSolver() override;
  InteriorPointSolver(InteriorPointSolver&&) noexcept;
  InteriorPointSolver& operator=(InteriorPointSolver&&) noexcept;

 private:
  Status DoSetup(const QpProblem& problem, const QpSettings& settings) override;
  // The next Solve restarts from the last cold solve (see restart_mu_fraction).
  void DoUpdateBounds(const Eigen::VectorXd& l, const Eigen::VectorXd& u) override;
  void DoSolve(QpSolution* solution) override;

  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace trajopt::qp
