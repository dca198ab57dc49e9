#pragma once
// The l1-penalty trust-region SQP of Schulman et al. (IJRR 2014), Algorithm 1:
//
//   for PenaltyIteration:                         (mu <- k mu, line 18)
//     for ConvexifyIteration:                     (budget: max_iterations)
//       convexify costs/constraints at x          (line 3)
//       for TrustRegionIteration:                 (line 4)
//         delta = argmin model merit s.t. |delta_j| <= s scale_j, linear constraints
//         if TrueImprove / ModelImprove > c: s <- tau+ s, accept, break
//         else s <- tau- s; if s < min_trust_region: goto penalty check
//       if |delta|inf < xtol or ModelImprove < ftol |merit|: converged
//     if max violation <= ctol: done, else mu <- k mu
//
// Merit = exact cost + mu * sum_j c_j viol_j(x). QP subproblems are solved by
// an engine/qp backend (ScoOptions::qp_backend) through its QpSolver
// interface: per convexification one QP is set up; the trust-region loop
// only changes its bounds.
//
// Deterministic: the same problem, x0 and options give bit-identical results
// (no unordered containers, no time-dependent decisions except time_limit).

#include <chrono>
#include <functional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "engine/common/status.h"
#include "engine/qp/qp_solver.h"
#include "engine/sco/problem.h"

namespace trajopt::sco {

// The largest penalty mu0 * k^max_penalty_increases that options may reach
// (1e6 with the defaults). The QP subproblems weigh the l1 slacks by mu times
// each term's coefficient; measured on the demo arm's plans, their interior
// point still converges at 1e16 in all and overflows at 1e21.
inline constexpr double kMaxPenalty = 1e9;

// Defaults are the paper's (Sec. V) and the original TrajOpt code's.
struct ScoOptions {
  // Budget of ConvexifyIterations over all penalty rounds (the paper's 40).
  int max_iterations = 40;
  // Penalty rounds after the first: mu takes at most 1 + this many values.
  int max_penalty_increases = 5;
  double initial_penalty = 10.0;          // mu0
  double penalty_increase_factor = 10.0;  // k: mu <- k mu when constraints are violated
  // s0: the box's half-width, variable j's being s * Problem::trust_region_scale()[j].
  double initial_trust_region = 0.1;
  double trust_expand = 1.5;  // tau+: s <- tau+ s after an accepted step
  double trust_shrink = 0.1;  // tau-: s <- tau- s after a rejected step
  // c: accept a step when TrueImprove / ModelImprove > this.
  double improve_ratio_threshold = 0.25;
  // The trust-region loop gives up (line 11) when s < this; the penalty
  // check follows. On a penalty increase s becomes at least
  // 1.5 * this / trust_shrink, so one rejected step still leaves it above this.
  double min_trust_region = 1e-4;
  // ftol: converged when ModelImprove < ftol * |merit| (merit improvement ratio).
  double ftol = 1e-4;
  // Converged when ModelImprove < this (absolute; guards merit ~ 0).
  double min_model_improve = 1e-9;
  // xtol: converged when an accepted step has |delta / trust_region_scale|inf < xtol.
  double xtol = 1e-6;
  // ctol: constraints are satisfied when every violation (|h|, |g|+, without
  // coefficients) is <= this.
  double constraint_tolerance = 1e-4;
  // When > 0: skip the remaining penalty rounds (kPenaltyLimit) once the
  // penalty term mu * sum_j c_j viol_j exceeds this many times |cost| at a
  // converged iterate. The violation then dominates the merit already, so a
  // larger mu does not move the minimizer: x is a local minimum of the
  // violation (an arm stuck through an obstacle), and only another
  // initialization helps. 0 runs every round (the paper's Algorithm 1).
  double penalty_dominance_stop = 0.0;
  // Wall-clock budget of the whole Optimize call; checked before every QP.
  std::chrono::milliseconds time_limit{10'000};
  // The QP subproblems' backend, and the settings every backend reads.
  qp::QpBackend qp_backend = qp::QpBackend::kInteriorPoint;
  qp::QpSettings qp;
};

// "ScoOptions.max_iterations = -1; must be >= 0"; reason "INVALID_SCO_OPTIONS".
Status Validate(const ScoOptions& options);

// Why Optimize returned; ScoResult::x is the best iterate in every case.
enum class Termination {
  kConverged,       // xtol/ftol/min trust region reached and constraints within ctol
  kIterationLimit,  // max_iterations ConvexifyIterations used
  kPenaltyLimit,    // converged for the last mu but constraints still violated
  kTimeLimit,       // time_limit elapsed
  kQpFailure,       // a subproblem was infeasible or unbounded (usually
                    // contradictory linear constraints or bounds)
  kCancelled,       // the iteration callback returned false
};
const char* ToString(Termination termination);

// One ConvexifyIteration (reported after its trust-region loop).
struct IterationSummary {
  int iteration = 0;                    // 1-based, over all penalty rounds
  int penalty_round = 0;                // 0 for mu0, k for mu0 * factor^k
  double penalty = 0.0;                 // mu
  double merit = 0.0;                   // merit at the iterate after this iteration
  double model_improve = 0.0;           // of the last trust-region trial
  double true_improve = 0.0;            // of the last trust-region trial
  double trust_region = 0.0;            // s after the update
  double max_violation = 0.0;           // at the iterate after this iteration
  bool accepted = false;                // the last trial step was accepted
  int qp_solves = 0;                    // trust-region trials in this iteration
  std::chrono::nanoseconds elapsed{0};  // since Optimize started
};

// Return false to stop: Optimize returns kCancelled with the best iterate.
using IterationCallback = std::function<bool(const IterationSummary&)>;

// The largest violation among constraint terms sharing `name`.
struct TermViolation {
  std::string name;
  double max_violation = 0.0;
};

struct PhaseTimes {
  std::chrono::nanoseconds evaluation{0};  // term Value calls (merit)
  std::chrono::nanoseconds convexify{0};   // term Convexify calls + QP assembly
  std::chrono::nanoseconds qp{0};          // QP setup + solve
  std::chrono::nanoseconds total{0};
};

struct ScoResult {
  Termination termination = Termination::kIterationLimit;
  std::string message;  // human-readable reason, e.g. "converged: trust region 8e-05 < 1e-04"
  Eigen::VectorXd x;    // best iterate (always filled; x0 if no step was accepted)
  double merit = 0.0;   // at x, with the final mu
  double cost = 0.0;    // exact cost at x (quadratic + cost terms)
  double max_violation = 0.0;             // over all constraint terms at x
  std::vector<TermViolation> violations;  // per constraint-term name, in problem order
  double penalty = 0.0;                   // final mu
  int penalty_increases = 0;
  std::vector<IterationSummary> iterations;
  int qp_solves = 0;
  int qp_iterations = 0;  // the QP backend's iterations over all solves (Newton steps)
  // QP solves that hit the QP iteration limit; their inexact steps were
  // still tried (the ratio test guards them).
  int qp_inaccurate_solves = 0;
  PhaseTimes times;
};

// Runs Algorithm 1 from x0 (size problem.num_variables(); clipped to the
// bounds first). Returns an error only for invalid options, problem or x0;
// non-convergence is a result. `problem` is non-const because terms are
// stateful; it must not be used by another thread during the call.
StatusOr<ScoResult> Optimize(Problem& problem, const Eigen::VectorXd& x0, const ScoOptions& options,
                             const IterationCallback& callback = {});

}  // namespace trajopt::sco
