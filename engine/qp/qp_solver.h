#pragma once
// The interface of the QP backends, and the settings they all read. A
// backend solves the convex QPs of qp_problem.h the way the trust-region
// loop of engine/sco needs them (as OSQP's API does): Setup once per
// problem, then new bounds on the same rows and a Solve per trust-region
// step. The warm start is the backend's: it knows which of its iterates a
// restart can use, which a caller-supplied starting point could not say
// (the interior point restarts from an iterate of its own split problem).
//
// Setup and UpdateBounds check their input here, for every backend, so
// each refuses the same input with the same reason; a backend sees only a
// valid problem within the size budget. Each backend's own settings are
// its own struct, given to its constructor (InteriorPointSettings).

#include <chrono>
#include <cstdint>
#include <memory>

#include <Eigen/Core>

#include "engine/common/status.h"
#include "engine/qp/qp_problem.h"

namespace trajopt::qp {

struct QpSettings {
  // A solve is kSolved when its primal and dual residuals and its
  // complementarity are below eps_abs + eps_rel * (the scale of the terms
  // they are made of), each backend measuring them as its method does (the
  // interior point: every product s_i z_i).
  double eps_abs = 1e-9;
  double eps_rel = 1e-9;
  // The backend's iterations per Solve (the interior point's Newton steps,
  // for its restart and its cold solve each).
  int max_iterations = 100;
  // The size budget of a QP: the most terms g_ri g_rj (the pairs of
  // coefficients of one inequality row, counted once per finite side) its
  // KKT matrix may be assembled from, 12 bytes each in the interior point:
  // Setup refuses a larger problem (RESOURCE_EXHAUSTED / QP_TOO_LARGE)
  // before a backend allocates. Dense rows make it grow as their length
  // squared: a 99-joint arm's 200-step plan, whose swept self-collision rows
  // have ~200 coefficients each, took a server to 16 GB.
  int64_t max_kkt_terms = 25'000'000;
};

// "QpSettings.max_iterations = 0; must be >= 1"; reason "INVALID_QP_SETTINGS".
Status Validate(const QpSettings& settings);

// The terms a row of A with `nonzeros` entries and bounds l <= a'x <= u adds
// to the KKT assembly (see max_kkt_terms): k (k + 1) / 2 per finite side of
// an inequality row of k >= 2 entries, none otherwise.
int64_t KktTermsOfRow(int64_t nonzeros, double l, double u);
// OK when `terms` (a sum of KktTermsOfRow) is within settings.max_kkt_terms,
// else RESOURCE_EXHAUSTED / QP_TOO_LARGE. Setup applies it; a caller that
// assembles a QP can apply it before building A.
Status CheckKktTerms(int64_t terms, const QpSettings& settings);

// What the solver determined; the state of `x`/`y` in each case is stated.
enum class QpStatus {
  kSolved,            // x, y meet the tolerances
  kPrimalInfeasible,  // no x satisfies l <= Ax <= u; y holds the dual ray
                      // when the backend certifies (the interior point does)
  kDualInfeasible,    // the objective is unbounded below; x holds the ray
  kIterationLimit,    // x, y are the last iterate (feasible for the bounds only
                      // approximately); max_iterations used, or fewer when
                      // the iteration broke down (the interior point: a
                      // factorization failed, or data near 1e300 overflowed)
};
const char* ToString(QpStatus status);

struct QpSolution {
  QpStatus status = QpStatus::kIterationLimit;
  Eigen::VectorXd x;             // primal solution, n (or certificate, see QpStatus)
  Eigen::VectorXd y;             // duals of l <= Ax <= u, m: y_i > 0 at upper, < 0 at lower bound
  double objective = 0.0;        // 0.5 x'Px + q'x (NaN unless kSolved)
  double primal_residual = 0.0;  // ||Ax - proj_[l,u](Ax)||inf
  double dual_residual = 0.0;    // ||Px + q + A'y||inf
  int iterations = 0;            // the backend's iterations in this Solve
  std::chrono::nanoseconds solve_time{0};
};

// Not thread safe; one solver per worker.
class QpSolver {
 public:
  QpSolver() = default;
  QpSolver(QpSolver&&) noexcept = default;
  QpSolver& operator=(QpSolver&&) noexcept = default;
  virtual ~QpSolver() = default;

  // Takes `problem` unless it is invalid (INVALID_QP), `settings` are
  // (INVALID_QP_SETTINGS), or its KKT matrix is too large for its bounds
  // (see max_kkt_terms). Cheap for the interior point: it factorizes in
  // Solve.
  Status Setup(const QpProblem& problem, const QpSettings& settings = {});
  // New bounds, same rows (an SCO trust-region step): the next Solve may
  // warm start from the last ones.
  Status UpdateBounds(const Eigen::VectorXd& l, const Eigen::VectorXd& u);
  // Solves the current problem. Without a successful Setup: kIterationLimit
  // with no x.
  const QpSolution& Solve();

 private:
  // Called with a problem and settings that passed Setup's checks; an error
  // leaves the solver without a problem.
  virtual Status DoSetup(const QpProblem& problem, const QpSettings& settings) = 0;
  // Bounds that passed UpdateBounds' checks, after a successful Setup.
  virtual void DoUpdateBounds(const Eigen::VectorXd& l, const Eigen::VectorXd& u) = 0;
  // Fills every field of `solution` but solve_time.
  virtual void DoSolve(QpSolution* solution) = 0;

  bool ready_ = false;
  int num_constraints_ = 0;
  QpSolution solution_;
};

// The backends of engine/ (tests/qp adds Ipopt, a reference for tests only).
enum class QpBackend {
  kInteriorPoint,  // interior_point_solver.h, with its default settings
};

// A solver of `backend`, with that backend's default settings.
std::unique_ptr<QpSolver> MakeQpSolver(QpBackend backend);

}  // namespace trajopt::qp
