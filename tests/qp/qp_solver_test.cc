// The QP zoo: every case runs against every backend, through the QpSolver
// interface: engine/qp's interior point with each of its two LDL's (see
// InteriorPointSettings::max_band_fill), and Ipopt (ipopt_reference.h), the
// reference the others' optima are compared with. A case that needs what a
// backend does not do skips it and says why.
#include "engine/qp/qp_solver.h"

#include <cmath>
#include <functional>
#include <memory>
#include <ostream>
#include <random>
#include <string>
#include <tuple>
#include <vector>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "engine/qp/interior_point_solver.h"
#include "tests/qp/ipopt_reference.h"
#include "tests/qp/qp_checks.h"
#include "tests/qp/trajectory_qp.h"

namespace trajopt::qp {
namespace {

using Eigen::VectorXd;
using testing::ExpectKktSatisfied;
using testing::FromTriplets;
using testing::Triplets;
using testing::TwoVariableQp;

struct Backend {
  std::string name;  // a part of the test names
  std::function<std::unique_ptr<QpSolver>()> make;
  QpSettings settings;  // what the zoo solves with
  bool is_reference = false;
  // kPrimalInfeasible comes with a dual ray in y.
  bool certifies_infeasibility = true;
  // Equality rows that are linearly dependent, or more of them than
  // variables, are solved.
  bool solves_dependent_equalities = true;
  // An LP whose optimum has more active rows than variables ends at the
  // optimum.
  bool solves_degenerate_lps = true;
};

// gtest's message of a failed case names its backend.
void PrintTo(const Backend& backend, std::ostream* os) { *os << backend.name; }

Backend InteriorPoint(const std::string& name, double max_band_fill) {
  Backend backend;
  backend.name = name;
  backend.make = [max_band_fill] {
    InteriorPointSettings settings;
    settings.max_band_fill = max_band_fill;
    return std::make_unique<InteriorPointSolver>(settings);
  };
  return backend;
}

Backend Ipopt() {
  Backend backend;
  backend.name = "Ipopt";
  backend.make = [] { return std::make_unique<testing::IpoptQpSolver>(); };
  backend.settings.eps_abs = backend.settings.eps_rel = 1e-10;
  backend.settings.max_iterations = 3000;
  backend.is_reference = true;
  backend.certifies_infeasibility = false;
  // Ipopt stops in restoration on duplicate equality rows, and finds too few
  // degrees of freedom when they outnumber the variables.
  backend.solves_dependent_equalities = false;
  // It stops at a vertex that is not optimal on SolvesADegenerateLinearProgram.
  backend.solves_degenerate_lps = false;
  return backend;
}

std::vector<Backend> Backends() {
  return {InteriorPoint("InteriorPointSparseLdlt", 0.0),
          InteriorPoint("InteriorPointBandLdlt", INFINITY), Ipopt()};
}

// Setup + Solve on a fresh solver of `backend`.
StatusOr<QpSolution> Solve(const Backend& backend, const QpProblem& qp,
                           const QpSettings& settings) {
  const std::unique_ptr<QpSolver> solver = backend.make();
  TRAJOPT_RETURN_IF_ERROR(solver->Setup(qp, settings));
  return solver->Solve();
}
StatusOr<QpSolution> Solve(const Backend& backend, const QpProblem& qp) {
  return Solve(backend, qp, backend.settings);
}

// A solved `sol` whose objective is its x's, and (unless `backend` is the
// reference) the reference's optimum.
void ExpectMatchesReference(const Backend& backend, const QpProblem& qp, const QpSolution& sol) {
  ASSERT_EQ(sol.status, QpStatus::kSolved);
  EXPECT_NEAR(Objective(qp, sol.x), sol.objective, 1e-9 * (1.0 + std::abs(sol.objective)));
  if (backend.is_reference) return;
  auto ref = Solve(Ipopt(), qp);
  ASSERT_TRUE(ref.ok()) << ref.status();
  ASSERT_EQ(ref->status, QpStatus::kSolved) << "the reference: " << ToString(ref->status);
  EXPECT_NEAR(sol.objective, ref->objective, 1e-6 * (1.0 + std::abs(ref->objective)));
}

// Farkas: A'y = 0 and sum over rows of (u_i y_i if y_i > 0, l_i y_i if
// y_i < 0) < 0.
void ExpectInfeasibilityCertificate(const QpProblem& qp, const VectorXd& y) {
  EXPECT_LE((qp.A.transpose() * y).lpNorm<Eigen::Infinity>(), 1e-6 * y.lpNorm<Eigen::Infinity>());
  double support = 0;
  for (int i = 0; i < qp.num_constraints(); ++i) {
    support += y[i] > 0 ? qp.u[i] * y[i] : qp.l[i] * y[i];
  }
  EXPECT_LT(support, 0.0);
}

// A random sparse convex QP, feasible by construction, bounded by a box.
QpProblem RandomQp(std::uint32_t seed, bool singular_p) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> uniform(-1.0, 1.0);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  const int n = 20 + static_cast<int>(seed % 4) * 10;
  const int k = singular_p ? n / 3 : n;  // rank of P
  const int mr = n;                      // general rows, plus n box rows
  Triplets m_t, a_t;
  for (int i = 0; i < n; ++i) {
    for (int j = 0; j < k; ++j) {
      if (unit(rng) < 0.15) m_t.emplace_back(i, j, uniform(rng));
    }
  }
  const SparseMatrix M = FromTriplets(n, k, m_t);
  QpProblem qp;
  qp.P = M * M.transpose();
  qp.q.resize(n);
  for (int j = 0; j < n; ++j) qp.q[j] = uniform(rng);
  VectorXd x0(n);
  for (int j = 0; j < n; ++j) x0[j] = uniform(rng);
  for (int i = 0; i < mr; ++i) {
    for (int j = 0; j < n; ++j) {
      if (unit(rng) < 0.1) a_t.emplace_back(i, j, uniform(rng));
    }
  }
  for (int j = 0; j < n; ++j) a_t.emplace_back(mr + j, j, 1.0);
  qp.A = FromTriplets(mr + n, n, a_t);
  const VectorXd Ax0 = qp.A * x0;
  qp.l.resize(mr + n);
  qp.u.resize(mr + n);
  for (int i = 0; i < mr; ++i) {
    const double r = unit(rng);
    if (r < 0.1) {  // equality
      qp.l[i] = qp.u[i] = Ax0[i];
    } else if (r < 0.2) {  // one-sided
      qp.l[i] = -INFINITY;
      qp.u[i] = Ax0[i] + unit(rng);
    } else {
      qp.l[i] = Ax0[i] - unit(rng);
      qp.u[i] = Ax0[i] + unit(rng);
    }
  }
  for (int j = 0; j < n; ++j) {
    qp.l[mr + j] = -2.0;
    qp.u[mr + j] = 2.0;
  }
  return qp;
}

class QpZoo : public ::testing::TestWithParam<Backend> {};

std::string BackendName(const ::testing::TestParamInfo<Backend>& info) { return info.param.name; }

INSTANTIATE_TEST_SUITE_P(Backends, QpZoo, ::testing::ValuesIn(Backends()), BackendName);

TEST_P(QpZoo, SolvesTheOsqpDemoProblemExactly) {
  QpProblem qp;
  qp.P = FromTriplets(2, 2, {{0, 0, 4.0}, {0, 1, 1.0}, {1, 1, 2.0}});  // upper triangle
  qp.q = VectorXd::Ones(2);
  qp.A = FromTriplets(3, 2, {{0, 0, 1.0}, {0, 1, 1.0}, {1, 0, 1.0}, {2, 1, 1.0}});
  qp.l = (VectorXd(3) << 1.0, 0.0, 0.0).finished();
  qp.u = (VectorXd(3) << 1.0, 0.7, 0.7).finished();
  auto sol = Solve(GetParam(), qp);
  ASSERT_TRUE(sol.ok()) << sol.status();
  ASSERT_EQ(sol->status, QpStatus::kSolved);
  EXPECT_NEAR(sol->x[0], 0.3, 1e-7);
  EXPECT_NEAR(sol->x[1], 0.7, 1e-7);
  EXPECT_NEAR(sol->objective, 1.88, 1e-8);
  ExpectKktSatisfied(qp, *sol, 1e-8);
}

TEST_P(QpZoo, ReadsOnlyTheUpperTriangleOfP) {
  QpProblem upper;
  upper.P = FromTriplets(2, 2, {{0, 0, 4.0}, {0, 1, 1.0}, {1, 1, 2.0}});
  upper.q = VectorXd::Ones(2);
  upper.A = FromTriplets(1, 2, {{0, 0, 1.0}, {0, 1, 1.0}});
  upper.l = VectorXd::Constant(1, 1.0);
  upper.u = VectorXd::Constant(1, 1.0);
  QpProblem full = upper;
  full.P = FromTriplets(2, 2, {{0, 0, 4.0}, {0, 1, 1.0}, {1, 0, 1.0}, {1, 1, 2.0}});
  auto a = Solve(GetParam(), upper);
  auto b = Solve(GetParam(), full);
  ASSERT_TRUE(a.ok() && b.ok());
  EXPECT_NEAR((a->x - b->x).norm(), 0.0, 1e-12);
}

TEST_P(QpZoo, SolvesADegenerateLinearProgram) {
  if (!GetParam().solves_degenerate_lps) GTEST_SKIP() << "ends at a vertex that is not optimal";
  // min -x0 - x1 over x0 + x1 <= 1 (twice: a duplicated row), x0 - x1 = 0
  // (also twice), 0 <= x <= 1: an LP (P = 0) whose optimum x = (0.5, 0.5) has
  // more active rows than variables.
  QpProblem qp;
  qp.P = SparseMatrix(2, 2);
  qp.q = -VectorXd::Ones(2);
  qp.A = FromTriplets(6, 2,
                      {{0, 0, 1.0},
                       {0, 1, 1.0},
                       {1, 0, 1.0},
                       {1, 1, 1.0},
                       {2, 0, 1.0},
                       {2, 1, -1.0},
                       {3, 0, 2.0},
                       {3, 1, -2.0},
                       {4, 0, 1.0},
                       {5, 1, 1.0}});
  qp.l = (VectorXd(6) << -INFINITY, -INFINITY, 0.0, 0.0, 0.0, 0.0).finished();
  qp.u = (VectorXd(6) << 1.0, 1.0, 0.0, 0.0, 1.0, 1.0).finished();
  auto sol = Solve(GetParam(), qp);
  ASSERT_TRUE(sol.ok());
  // The reference cannot solve it, so the known optimum is the reference:
  // -1 at x = (0.5, 0.5).
  ASSERT_EQ(sol->status, QpStatus::kSolved);
  EXPECT_NEAR(sol->objective, -1.0, 1e-8);
  ExpectKktSatisfied(qp, *sol, 1e-6);
  EXPECT_NEAR(sol->x[0], 0.5, 1e-6);
  EXPECT_NEAR(sol->x[1], 0.5, 1e-6);
}

TEST_P(QpZoo, FindsAnOptimumWhenItIsNotUnique) {
  // min (x0 + x1 - 1)^2 / 2 with 0 <= x <= 1: a whole segment of optima.
  QpProblem qp;
  qp.P = FromTriplets(2, 2, {{0, 0, 1.0}, {0, 1, 1.0}, {1, 1, 1.0}});
  qp.q = -VectorXd::Ones(2);
  qp.A = FromTriplets(2, 2, {{0, 0, 1.0}, {1, 1, 1.0}});
  qp.l = VectorXd::Zero(2);
  qp.u = VectorXd::Ones(2);
  auto sol = Solve(GetParam(), qp);
  ASSERT_TRUE(sol.ok());
  ExpectMatchesReference(GetParam(), qp, *sol);
  EXPECT_NEAR(sol->x.sum(), 1.0, 1e-6);
}

TEST_P(QpZoo, ReportsPrimalInfeasibilityWithACertificate) {
  // x0 + x1 <= 1 and x0 + x1 >= 2.
  const QpProblem qp = TwoVariableQp(
      VectorXd::Zero(2), {{0, 0, 1.0}, {0, 1, 1.0}, {1, 0, 1.0}, {1, 1, 1.0}},
      (VectorXd(2) << -INFINITY, 2.0).finished(), (VectorXd(2) << 1.0, INFINITY).finished());
  auto sol = Solve(GetParam(), qp);
  ASSERT_TRUE(sol.ok());
  EXPECT_EQ(sol->status, QpStatus::kPrimalInfeasible);
  if (!GetParam().certifies_infeasibility) return;
  ExpectInfeasibilityCertificate(qp, sol->y);
  EXPECT_GT(sol->y[0], 0.0);
  EXPECT_LT(sol->y[1], 0.0);
}

TEST_P(QpZoo, ReportsDualInfeasibilityForAnUnboundedProblem) {
  // min -x0 + x1^2 with 0 <= x1 <= 1 and x0 >= 0 free above: unbounded in x0.
  QpProblem qp;
  qp.P = FromTriplets(2, 2, {{1, 1, 2.0}});
  qp.q = (VectorXd(2) << -1.0, 0.0).finished();
  qp.A = FromTriplets(2, 2, {{0, 0, 1.0}, {1, 1, 1.0}});
  qp.l = (VectorXd(2) << 0.0, 0.0).finished();
  qp.u = (VectorXd(2) << INFINITY, 1.0).finished();
  auto sol = Solve(GetParam(), qp);
  ASSERT_TRUE(sol.ok());
  ASSERT_EQ(sol->status, QpStatus::kDualInfeasible);
  const VectorXd& dx = sol->x;
  const double norm = dx.lpNorm<Eigen::Infinity>();
  EXPECT_GT(norm, 0.0);
  EXPECT_LT(qp.q.dot(dx), 0.0);
  EXPECT_LE(std::abs(dx[1]), 1e-6 * norm);  // A dx in the recession cone of [l, u]
  EXPECT_GE(dx[0], 0.0);
}

// Scaled bounds keep the scaled feasible point feasible: tighter, like a
// rejected trust-region step, and looser, like an accepted one. Each update
// (for the interior point, restarted from the first solve) matches a fresh
// solver and the reference.
TEST_P(QpZoo, BoundUpdatesMatchAFreshSolve) {
  for (std::uint32_t seed : {3u, 5u, 8u}) {
    for (bool singular_p : {false, true}) {
      const QpProblem original = RandomQp(seed, singular_p);
      const std::unique_ptr<QpSolver> solver = GetParam().make();
      ASSERT_TRUE(solver->Setup(original, GetParam().settings).ok());
      ASSERT_EQ(solver->Solve().status, QpStatus::kSolved);
      for (double factor : {0.3, 0.8, 1.7}) {
        SCOPED_TRACE(::testing::Message()
                     << "seed " << seed << " singular " << singular_p << " factor " << factor);
        QpProblem qp = original;
        qp.l *= factor;
        qp.u *= factor;
        ASSERT_TRUE(solver->UpdateBounds(qp.l, qp.u).ok());
        const QpSolution warm = solver->Solve();
        auto fresh = Solve(GetParam(), qp);
        ASSERT_TRUE(fresh.ok());
        ASSERT_EQ(warm.status, QpStatus::kSolved);
        EXPECT_NEAR(warm.objective, fresh->objective, 1e-7 * (1.0 + std::abs(fresh->objective)));
        ExpectKktSatisfied(qp, warm, 1e-6);
        ExpectMatchesReference(GetParam(), qp, warm);
      }
    }
  }
}

// Variables fixed by a single-variable equality row (SCO's start and goal;
// the interior point substitutes them out of its Newton system). Here the
// box rows of five variables become equalities at the optimum of the
// unfixed problem, a sixth is fixed by an added row 2 x_j = 2 v_j (its box
// row then constrains a fixed variable only), and a seventh gets two
// single-variable equality rows, which keep it free. The fixing rows' duals
// come back with the solution (the KKT check includes them, and for a convex
// QP proves the optimum), and a bounds update that moves the fixed values
// matches a fresh solve.
TEST_P(QpZoo, SolvesFixedVariablesAndRecoversTheirDuals) {
  if (!GetParam().solves_dependent_equalities) GTEST_SKIP() << "duplicate equality rows";
  const QpProblem original = RandomQp(5, /*singular_p=*/true);
  auto unfixed = Solve(GetParam(), original);
  ASSERT_TRUE(unfixed.ok());
  ASSERT_EQ(unfixed->status, QpStatus::kSolved);
  const int n = original.num_variables(), m = original.num_constraints();
  const int box = m - n;  // the box row of variable j is box + j
  QpProblem qp = original;
  Triplets a_t;
  for (int k = 0; k < qp.A.outerSize(); ++k) {
    for (SparseMatrix::InnerIterator it(qp.A, k); it; ++it) {
      a_t.emplace_back(static_cast<int>(it.row()), static_cast<int>(it.col()), it.value());
    }
  }
  a_t.emplace_back(m, 5, 2.0);  // 2 x5 = 2 v5
  a_t.emplace_back(m + 1, 6, 1.0);
  a_t.emplace_back(m + 2, 6, 1.0);  // x6 = v6 twice
  qp.A = FromTriplets(m + 3, n, a_t);
  qp.l.conservativeResize(m + 3);
  qp.u.conservativeResize(m + 3);
  const VectorXd& v = unfixed->x;
  for (int j = 0; j < 5; ++j) qp.l[box + j] = qp.u[box + j] = v[j];
  qp.l[m] = qp.u[m] = 2.0 * v[5];
  qp.l[m + 1] = qp.u[m + 1] = qp.l[m + 2] = qp.u[m + 2] = v[6];

  const std::unique_ptr<QpSolver> solver = GetParam().make();
  ASSERT_TRUE(solver->Setup(qp, GetParam().settings).ok());
  const QpSolution sol = solver->Solve();
  ASSERT_EQ(sol.status, QpStatus::kSolved);
  ExpectKktSatisfied(qp, sol, 1e-6);
  EXPECT_NEAR(sol.objective, unfixed->objective, 1e-7 * (1.0 + std::abs(unfixed->objective)));
  for (int j = 0; j < 5; ++j) EXPECT_EQ(sol.x[j], v[j]) << "fixed variable " << j;
  EXPECT_EQ(sol.x[5], 2.0 * v[5] / 2.0);

  // New fixed values, inside the other rows' slack: halfway to zero.
  for (int j = 0; j < 5; ++j) qp.l[box + j] = qp.u[box + j] = 0.5 * v[j];
  qp.l[m] = qp.u[m] = v[5];
  ASSERT_TRUE(solver->UpdateBounds(qp.l, qp.u).ok());
  const QpSolution moved = solver->Solve();
  auto fresh = Solve(GetParam(), qp);
  ASSERT_TRUE(fresh.ok());
  ASSERT_EQ(fresh->status, QpStatus::kSolved);
  ASSERT_EQ(moved.status, QpStatus::kSolved);
  EXPECT_NEAR(moved.objective, fresh->objective, 1e-7 * (1.0 + std::abs(fresh->objective)));
  ExpectKktSatisfied(qp, moved, 1e-6);
}

// The random QPs with every fourth variable fixed (its box row an equality
// at the unfixed optimum).
TEST_P(QpZoo, MatchesTheReferenceWithFixedVariables) {
  for (std::uint32_t seed : {3u, 5u, 8u}) {
    for (bool singular_p : {false, true}) {
      SCOPED_TRACE(::testing::Message() << "seed " << seed << " singular " << singular_p);
      QpProblem qp = RandomQp(seed, singular_p);
      auto unfixed = Solve(GetParam(), qp);
      ASSERT_TRUE(unfixed.ok());
      ASSERT_EQ(unfixed->status, QpStatus::kSolved);
      const int n = qp.num_variables(), box = qp.num_constraints() - n;
      for (int j = 0; j < n; j += 4) qp.l[box + j] = qp.u[box + j] = unfixed->x[j];
      auto sol = Solve(GetParam(), qp);
      ASSERT_TRUE(sol.ok());
      ExpectMatchesReference(GetParam(), qp, *sol);
      ExpectKktSatisfied(qp, *sol, 1e-6);
    }
  }
}

// Every variable fixed: the interior point's Newton system has no variable
// left, and the rows on fixed variables alone are checked through their
// slacks and duals.
TEST_P(QpZoo, SolvesAQpWhoseVariablesAreAllFixed) {
  if (!GetParam().solves_dependent_equalities) GTEST_SKIP() << "three equalities, two variables";
  // x0 = 1, x1 = 2 (fixing rows), x0 + x1 <= 4 and x0 - x1 = -1.
  QpProblem qp =
      TwoVariableQp((VectorXd(2) << 1.0, -1.0).finished(),
                    {{0, 0, 1.0}, {1, 1, 1.0}, {2, 0, 1.0}, {2, 1, 1.0}, {3, 0, 1.0}, {3, 1, -1.0}},
                    (VectorXd(4) << 1.0, 2.0, -INFINITY, -1.0).finished(),
                    (VectorXd(4) << 1.0, 2.0, 4.0, -1.0).finished());
  auto sol = Solve(GetParam(), qp);
  ASSERT_TRUE(sol.ok());
  ASSERT_EQ(sol->status, QpStatus::kSolved);
  EXPECT_EQ(sol->x, (VectorXd(2) << 1.0, 2.0).finished());
  EXPECT_NEAR(sol->objective, 1.5, 1e-12);
  ExpectKktSatisfied(qp, *sol, 1e-6);
  // x0 + x1 = 3 > 2.5, then x0 - x1 = 0 instead of -1: both infeasible.
  qp.u[2] = 2.5;
  auto over = Solve(GetParam(), qp);
  ASSERT_TRUE(over.ok());
  EXPECT_EQ(over->status, QpStatus::kPrimalInfeasible);
  qp.u[2] = 4.0;
  qp.l[3] = qp.u[3] = 0.0;
  auto inconsistent = Solve(GetParam(), qp);
  ASSERT_TRUE(inconsistent.ok());
  EXPECT_EQ(inconsistent->status, QpStatus::kPrimalInfeasible);
}

// A fixed variable that no other row admits: x0 = 1 (a fixing row) with
// x0 + x1 <= 0 and x1 >= 0. The certificate covers the fixing row.
TEST_P(QpZoo, CertifiesInfeasibilityThroughAFixedVariable) {
  const QpProblem qp =
      TwoVariableQp(VectorXd::Zero(2), {{0, 0, 1.0}, {1, 0, 1.0}, {1, 1, 1.0}, {2, 1, 1.0}},
                    (VectorXd(3) << 1.0, -INFINITY, 0.0).finished(),
                    (VectorXd(3) << 1.0, 0.0, INFINITY).finished());
  auto sol = Solve(GetParam(), qp);
  ASSERT_TRUE(sol.ok());
  ASSERT_EQ(sol->status, QpStatus::kPrimalInfeasible);
  if (GetParam().certifies_infeasibility) ExpectInfeasibilityCertificate(qp, sol->y);
}

// Bounds that make the QP infeasible after a solved one (for the interior
// point: the restart does not solve, so a cold solve certifies the
// infeasibility).
TEST_P(QpZoo, CertifiesInfeasibilityAfterABoundsUpdate) {
  // x0 + x1 in [0, 1], then in [2, 3] with x0, x1 in [0, 0.5].
  QpProblem qp =
      TwoVariableQp(VectorXd::Ones(2), {{0, 0, 1.0}, {0, 1, 1.0}, {1, 0, 1.0}, {2, 1, 1.0}},
                    VectorXd::Zero(3), (VectorXd(3) << 1.0, 0.5, 0.5).finished());
  const std::unique_ptr<QpSolver> solver = GetParam().make();
  ASSERT_TRUE(solver->Setup(qp, GetParam().settings).ok());
  ASSERT_EQ(solver->Solve().status, QpStatus::kSolved);
  qp.l[0] = 2.0;
  qp.u[0] = 3.0;
  ASSERT_TRUE(solver->UpdateBounds(qp.l, qp.u).ok());
  const QpSolution& sol = solver->Solve();
  EXPECT_EQ(sol.status, QpStatus::kPrimalInfeasible);
  if (GetParam().certifies_infeasibility) ExpectInfeasibilityCertificate(qp, sol.y);
}

TEST_P(QpZoo, SolvesAnUnconstrainedQp) {
  QpProblem qp;
  qp.P = FromTriplets(2, 2, {{0, 0, 2.0}, {1, 1, 4.0}});
  qp.q = (VectorXd(2) << -2.0, -4.0).finished();
  qp.A = SparseMatrix(0, 2);
  qp.l.resize(0);
  qp.u.resize(0);
  auto sol = Solve(GetParam(), qp);
  ASSERT_TRUE(sol.ok());
  ASSERT_EQ(sol->status, QpStatus::kSolved);
  EXPECT_NEAR((sol->x - VectorXd::Ones(2)).norm(), 0.0, 1e-6);
}

TEST_P(QpZoo, StopsAtTheIterationLimitWithTheLastIterate) {
  QpSettings settings = GetParam().settings;
  settings.max_iterations = 3;
  auto sol = Solve(GetParam(), testing::MakeTrajectoryQp({}), settings);
  ASSERT_TRUE(sol.ok());
  EXPECT_EQ(sol->status, QpStatus::kIterationLimit);
  EXPECT_EQ(sol->iterations, 3);
  EXPECT_TRUE(sol->x.allFinite());
}

TEST_P(QpZoo, SetupNamesTheBadSettingsField) {
  QpSettings settings = GetParam().settings;
  settings.max_iterations = 0;
  const QpProblem qp = testing::MakeTrajectoryQp({});
  const std::unique_ptr<QpSolver> solver = GetParam().make();
  const Status status = solver->Setup(qp, settings);
  EXPECT_EQ(status.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(ReasonOf(status), "INVALID_QP_SETTINGS");
  EXPECT_EQ(status.message(), "QpSettings.max_iterations = 0; must be >= 1");
  settings = GetParam().settings;
  settings.eps_abs = settings.eps_rel = 0;
  EXPECT_EQ(solver->Setup(qp, settings).message(),
            "QpSettings.eps_abs = 0; must be > 0 when eps_rel = 0");
  EXPECT_EQ(solver->Solve().status, QpStatus::kIterationLimit);
  EXPECT_EQ(solver->Solve().x.size(), 0);
}

TEST_P(QpZoo, SetupRejectsBoundsThatAreNotAnInterval) {
  QpProblem qp;
  qp.P = FromTriplets(1, 1, {{0, 0, 1.0}});
  qp.q = VectorXd::Zero(1);
  qp.A = FromTriplets(1, 1, {{0, 0, 1.0}});
  qp.l = VectorXd::Constant(1, 2.0);
  qp.u = VectorXd::Constant(1, 1.0);
  const std::unique_ptr<QpSolver> solver = GetParam().make();
  const Status status = solver->Setup(qp, GetParam().settings);
  EXPECT_EQ(ReasonOf(status), "INVALID_QP");
  EXPECT_THAT(std::string(status.message()), ::testing::HasSubstr("QpProblem.l[0] = 2"));
  EXPECT_EQ(ReasonOf(solver->UpdateBounds(qp.l, qp.u)), "QP_NOT_SET_UP");
}

// Three dense rows over 10 variables: 55 terms g_ri g_rj per finite side.
TEST_P(QpZoo, SetupRefusesAKktMatrixPastItsTermBudget) {
  QpProblem qp;
  qp.P = FromTriplets(10, 10, {});
  qp.q = VectorXd::Ones(10);
  Triplets a;
  for (int r = 0; r < 3; ++r) {
    for (int j = 0; j < 10; ++j) a.push_back({r, j, 1.0 + r + j});
  }
  qp.A = FromTriplets(3, 10, a);
  qp.l = VectorXd::Constant(3, -INFINITY);
  qp.u = VectorXd::Ones(3);
  qp.l[2] = -1;  // two finite sides: counted twice
  QpSettings settings = GetParam().settings;
  settings.max_kkt_terms = 4 * 55;
  const std::unique_ptr<QpSolver> solver = GetParam().make();
  EXPECT_TRUE(solver->Setup(qp, settings).ok());
  settings.max_kkt_terms = 4 * 55 - 1;
  const Status status = solver->Setup(qp, settings);
  EXPECT_EQ(status.code(), absl::StatusCode::kResourceExhausted);
  EXPECT_EQ(ReasonOf(status), "QP_TOO_LARGE");
  EXPECT_EQ(status.message(),
            "the QP's KKT matrix would be assembled from 220 terms; at most 219 "
            "(QpSettings.max_kkt_terms)");
  EXPECT_EQ(ReasonOf(solver->UpdateBounds(qp.l, qp.u)), "QP_NOT_SET_UP");
}

// The zoo's parameterized problems: a backend and a seed or a size.
class SizedQpZoo : public ::testing::TestWithParam<std::tuple<Backend, int>> {
 protected:
  const Backend& backend() const { return std::get<0>(GetParam()); }
  int size() const { return std::get<1>(GetParam()); }
};

std::string BackendAndSize(const ::testing::TestParamInfo<std::tuple<Backend, int>>& info) {
  return std::get<0>(info.param).name + "Size" + std::to_string(std::get<1>(info.param));
}

class RandomQpZoo : public SizedQpZoo {};

TEST_P(RandomQpZoo, MatchesTheReferenceOnRandomSparseConvexQps) {
  for (bool singular : {false, true}) {
    SCOPED_TRACE(singular ? "rank-deficient P" : "full-rank P");
    const QpProblem qp = RandomQp(static_cast<std::uint32_t>(size()), singular);
    auto sol = Solve(backend(), qp);
    ASSERT_TRUE(sol.ok()) << sol.status();
    ExpectMatchesReference(backend(), qp, *sol);
    ExpectKktSatisfied(qp, *sol, 1e-6);
  }
}

INSTANTIATE_TEST_SUITE_P(Seeds, RandomQpZoo,
                         ::testing::Combine(::testing::ValuesIn(Backends()),
                                            ::testing::Range(1, 13)),
                         BackendAndSize);

class TrajectoryQpZoo : public SizedQpZoo {};

TEST_P(TrajectoryQpZoo, MatchesTheReferenceOnBandedTrajectoryShapedQps) {
  testing::TrajectoryQpShape shape;
  shape.steps = size();
  const QpProblem qp = testing::MakeTrajectoryQp(shape);
  auto sol = Solve(backend(), qp);
  ASSERT_TRUE(sol.ok());
  ExpectMatchesReference(backend(), qp, *sol);
  ExpectKktSatisfied(qp, *sol, 1e-6);
}

INSTANTIATE_TEST_SUITE_P(Steps, TrajectoryQpZoo,
                         ::testing::Combine(::testing::ValuesIn(Backends()),
                                            ::testing::Values(11, 21, 41)),
                         BackendAndSize);

TEST(MakeQpSolver, MakesTheInteriorPoint) {
  const std::unique_ptr<QpSolver> solver = MakeQpSolver(QpBackend::kInteriorPoint);
  EXPECT_NE(dynamic_cast<InteriorPointSolver*>(solver.get()), nullptr);
}

}  // namespace
}  // namespace trajopt::qp
