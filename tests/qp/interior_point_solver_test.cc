#include "engine/qp/interior_point_solver.h"

#include <cmath>
#include <random>
#include <vector>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "tests/qp/ipopt_reference.h"
#include "tests/qp/trajectory_qp.h"

namespace trajopt::qp {
namespace {

using Eigen::VectorXd;
using testing::IpoptResult;
using Triplets = std::vector<Eigen::Triplet<double>>;

SparseMatrix FromTriplets(int rows, int cols, const Triplets& t) {
  SparseMatrix M(rows, cols);
  M.setFromTriplets(t.begin(), t.end());
  return M;
}

// minimize 0.5 |x|^2 + q'x over two variables s.t. l <= Ax <= u.
QpProblem TwoVariableQp(const VectorXd& q, const Triplets& a, const VectorXd& l,
                        const VectorXd& u) {
  QpProblem qp;
  qp.P = FromTriplets(2, 2, {{0, 0, 1.0}, {1, 1, 1.0}});
  qp.q = q;
  qp.A = FromTriplets(static_cast<int>(l.size()), 2, a);
  qp.l = l;
  qp.u = u;
  return qp;
}

// The KKT conditions of the returned solution, unscaled, relative to the data.
void ExpectKktSatisfied(const QpProblem& qp, const QpSolution& sol, double tol) {
  const VectorXd Ax = qp.A * sol.x;
  const VectorXd proj = Ax.cwiseMax(qp.l).cwiseMin(qp.u);
  const VectorXd Px = qp.P.selfadjointView<Eigen::Upper>() * sol.x;
  const VectorXd grad = Px + qp.q + qp.A.transpose() * sol.y;
  const double scale = 1.0 + std::max(qp.q.lpNorm<Eigen::Infinity>(), Px.lpNorm<Eigen::Infinity>());
  EXPECT_LE((Ax - proj).lpNorm<Eigen::Infinity>(), tol * (1.0 + Ax.lpNorm<Eigen::Infinity>()));
  EXPECT_LE(grad.lpNorm<Eigen::Infinity>(), tol * scale);
  for (int i = 0; i < qp.num_constraints(); ++i) {
    // Complementarity: a dual times the distance of its row to the bound it
    // pushes against is zero (to the tolerance), and a dual of a free side
    // is zero.
    if (sol.y[i] > 0) {
      ASSERT_LT(qp.u[i], INFINITY) << "row " << i;
      EXPECT_LE(sol.y[i] * (qp.u[i] - Ax[i]), tol * scale) << "row " << i;
    }
    if (sol.y[i] < 0) {
      ASSERT_GT(qp.l[i], -INFINITY) << "row " << i;
      EXPECT_LE(-sol.y[i] * (Ax[i] - qp.l[i]), tol * scale) << "row " << i;
    }
  }
}

void ExpectMatchesIpopt(const QpProblem& qp, const QpSolution& sol) {
  const IpoptResult ref = testing::SolveWithIpopt(qp);
  ASSERT_EQ(ref.outcome, IpoptResult::Outcome::kOptimal) << "Ipopt status " << ref.status;
  ASSERT_EQ(sol.status, QpStatus::kSolved);
  EXPECT_NEAR(sol.objective, ref.objective, 1e-6 * (1.0 + std::abs(ref.objective)));
  EXPECT_NEAR(Objective(qp, sol.x), sol.objective, 1e-9 * (1.0 + std::abs(sol.objective)));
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

TEST(InteriorPointSolver, SolvesTheOsqpDemoProblemExactly) {
  QpProblem qp;
  qp.P = FromTriplets(2, 2, {{0, 0, 4.0}, {0, 1, 1.0}, {1, 1, 2.0}});  // upper triangle
  qp.q = VectorXd::Ones(2);
  qp.A = FromTriplets(3, 2, {{0, 0, 1.0}, {0, 1, 1.0}, {1, 0, 1.0}, {2, 1, 1.0}});
  qp.l = (VectorXd(3) << 1.0, 0.0, 0.0).finished();
  qp.u = (VectorXd(3) << 1.0, 0.7, 0.7).finished();
  auto sol = SolveQp(qp);
  ASSERT_TRUE(sol.ok()) << sol.status();
  ASSERT_EQ(sol->status, QpStatus::kSolved);
  EXPECT_NEAR(sol->x[0], 0.3, 1e-7);
  EXPECT_NEAR(sol->x[1], 0.7, 1e-7);
  EXPECT_NEAR(sol->objective, 1.88, 1e-8);
  ExpectKktSatisfied(qp, *sol, 1e-8);
}

TEST(InteriorPointSolver, ReadsOnlyTheUpperTriangleOfP) {
  QpProblem upper;
  upper.P = FromTriplets(2, 2, {{0, 0, 4.0}, {0, 1, 1.0}, {1, 1, 2.0}});
  upper.q = VectorXd::Ones(2);
  upper.A = FromTriplets(1, 2, {{0, 0, 1.0}, {0, 1, 1.0}});
  upper.l = VectorXd::Constant(1, 1.0);
  upper.u = VectorXd::Constant(1, 1.0);
  QpProblem full = upper;
  full.P = FromTriplets(2, 2, {{0, 0, 4.0}, {0, 1, 1.0}, {1, 0, 1.0}, {1, 1, 2.0}});
  auto a = SolveQp(upper);
  auto b = SolveQp(full);
  ASSERT_TRUE(a.ok() && b.ok());
  EXPECT_NEAR((a->x - b->x).norm(), 0.0, 1e-12);
}

// Settings that make the solver factorize K with each of its two LDL's
// (see InteriorPointSettings::max_band_fill): the zoo runs with both.
struct Factorization {
  const char* name;
  double max_band_fill;
};
constexpr Factorization kFactorizations[] = {{"sparse LDL'", 0.0}, {"band LDL'", INFINITY}};

InteriorPointSettings WithFactorization(const Factorization& f) {
  InteriorPointSettings settings;
  settings.max_band_fill = f.max_band_fill;
  return settings;
}

class RandomQpZoo : public ::testing::TestWithParam<int> {};

TEST_P(RandomQpZoo, MatchesIpoptOnRandomSparseConvexQps) {
  for (const Factorization& f : kFactorizations) {
    for (bool singular : {false, true}) {
      SCOPED_TRACE(::testing::Message()
                   << f.name << (singular ? ", rank-deficient P" : ", full-rank P"));
      const QpProblem qp = RandomQp(static_cast<std::uint32_t>(GetParam()), singular);
      auto sol = SolveQp(qp, WithFactorization(f));
      ASSERT_TRUE(sol.ok()) << sol.status();
      ExpectMatchesIpopt(qp, *sol);
      ExpectKktSatisfied(qp, *sol, 1e-6);
    }
  }
}

INSTANTIATE_TEST_SUITE_P(Seeds, RandomQpZoo, ::testing::Range(1, 13));

TEST(InteriorPointSolver, SolvesADegenerateLinearProgram) {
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
  auto sol = SolveQp(qp);
  ASSERT_TRUE(sol.ok());
  // Ipopt stops at a non-optimal vertex on this LP, so the known optimum is
  // the reference: -1 at x = (0.5, 0.5).
  ASSERT_EQ(sol->status, QpStatus::kSolved);
  EXPECT_NEAR(sol->objective, -1.0, 1e-8);
  ExpectKktSatisfied(qp, *sol, 1e-6);
  EXPECT_NEAR(sol->x[0], 0.5, 1e-6);
  EXPECT_NEAR(sol->x[1], 0.5, 1e-6);
}

TEST(InteriorPointSolver, MatchesIpoptWhenTheOptimumIsNotUnique) {
  // min (x0 + x1 - 1)^2 / 2 with 0 <= x <= 1: a whole segment of optima.
  QpProblem qp;
  qp.P = FromTriplets(2, 2, {{0, 0, 1.0}, {0, 1, 1.0}, {1, 1, 1.0}});
  qp.q = -VectorXd::Ones(2);
  qp.A = FromTriplets(2, 2, {{0, 0, 1.0}, {1, 1, 1.0}});
  qp.l = VectorXd::Zero(2);
  qp.u = VectorXd::Ones(2);
  auto sol = SolveQp(qp);
  ASSERT_TRUE(sol.ok());
  ExpectMatchesIpopt(qp, *sol);
  EXPECT_NEAR(sol->x.sum(), 1.0, 1e-6);
}

TEST(InteriorPointSolver, ReportsPrimalInfeasibilityWithACertificate) {
  // x0 + x1 <= 1 and x0 + x1 >= 2.
  const QpProblem qp = TwoVariableQp(
      VectorXd::Zero(2), {{0, 0, 1.0}, {0, 1, 1.0}, {1, 0, 1.0}, {1, 1, 1.0}},
      (VectorXd(2) << -INFINITY, 2.0).finished(), (VectorXd(2) << 1.0, INFINITY).finished());
  auto sol = SolveQp(qp);
  ASSERT_TRUE(sol.ok());
  EXPECT_EQ(sol->status, QpStatus::kPrimalInfeasible);
  // Farkas: A'y = 0 and u'y+ + l'y- < 0.
  const VectorXd& y = sol->y;
  EXPECT_LE((qp.A.transpose() * y).lpNorm<Eigen::Infinity>(), 1e-6 * y.lpNorm<Eigen::Infinity>());
  EXPECT_GT(y[0], 0.0);
  EXPECT_LT(y[1], 0.0);
  EXPECT_LT(1.0 * y[0] + 2.0 * y[1], 0.0);
  EXPECT_EQ(testing::SolveWithIpopt(qp).outcome, IpoptResult::Outcome::kInfeasible);
}

TEST(InteriorPointSolver, ReportsDualInfeasibilityForAnUnboundedProblem) {
  // min -x0 + x1^2 with 0 <= x1 <= 1 and x0 >= 0 free above: unbounded in x0.
  QpProblem qp;
  qp.P = FromTriplets(2, 2, {{1, 1, 2.0}});
  qp.q = (VectorXd(2) << -1.0, 0.0).finished();
  qp.A = FromTriplets(2, 2, {{0, 0, 1.0}, {1, 1, 1.0}});
  qp.l = (VectorXd(2) << 0.0, 0.0).finished();
  qp.u = (VectorXd(2) << INFINITY, 1.0).finished();
  auto sol = SolveQp(qp);
  ASSERT_TRUE(sol.ok());
  ASSERT_EQ(sol->status, QpStatus::kDualInfeasible);
  const VectorXd& dx = sol->x;
  const double norm = dx.lpNorm<Eigen::Infinity>();
  EXPECT_GT(norm, 0.0);
  EXPECT_LT(qp.q.dot(dx), 0.0);
  EXPECT_LE(std::abs(dx[1]), 1e-6 * norm);  // A dx in the recession cone of [l, u]
  EXPECT_GE(dx[0], 0.0);
}

class TrajectoryQpZoo : public ::testing::TestWithParam<int> {};

TEST_P(TrajectoryQpZoo, MatchesIpoptOnBandedTrajectoryShapedQps) {
  testing::TrajectoryQpShape shape;
  shape.steps = GetParam();
  const QpProblem qp = testing::MakeTrajectoryQp(shape);
  for (const Factorization& f : kFactorizations) {
    SCOPED_TRACE(f.name);
    auto sol = SolveQp(qp, WithFactorization(f));
    ASSERT_TRUE(sol.ok());
    ExpectMatchesIpopt(qp, *sol);
    ExpectKktSatisfied(qp, *sol, 1e-6);
  }
}

INSTANTIATE_TEST_SUITE_P(Steps, TrajectoryQpZoo, ::testing::Values(11, 21, 41));

// Scaled bounds keep the scaled feasible point feasible: tighter, like a
// rejected trust-region step, and looser, like an accepted one. Each update
// (restarted from the first solve) matches a fresh solver and Ipopt.
TEST(InteriorPointSolver, BoundUpdatesMatchAFreshSolve) {
  for (const Factorization& f : kFactorizations) {
    for (std::uint32_t seed : {3u, 5u, 8u}) {
      for (bool singular_p : {false, true}) {
        const QpProblem original = RandomQp(seed, singular_p);
        InteriorPointSolver solver;
        ASSERT_TRUE(solver.Setup(original, WithFactorization(f)).ok());
        ASSERT_EQ(solver.Solve().status, QpStatus::kSolved);
        for (double factor : {0.3, 0.8, 1.7}) {
          SCOPED_TRACE(::testing::Message() << f.name << ", seed " << seed << " singular "
                                            << singular_p << " factor " << factor);
          QpProblem qp = original;
          qp.l *= factor;
          qp.u *= factor;
          ASSERT_TRUE(solver.UpdateBounds(qp.l, qp.u).ok());
          const QpSolution warm = solver.Solve();
          auto fresh = SolveQp(qp, WithFactorization(f));
          ASSERT_TRUE(fresh.ok());
          ASSERT_EQ(warm.status, QpStatus::kSolved);
          EXPECT_NEAR(warm.objective, fresh->objective, 1e-7 * (1.0 + std::abs(fresh->objective)));
          ExpectKktSatisfied(qp, warm, 1e-6);
          ExpectMatchesIpopt(qp, warm);
        }
      }
    }
  }
}

// Variables fixed by a single-variable equality row (SCO's start and goal)
// are substituted out of the Newton system. Here the box rows of five
// variables become equalities at the optimum of the unfixed problem, a sixth
// is fixed by an added row 2 x_j = 2 v_j (its box row then constrains a fixed
// variable only), and a seventh gets two single-variable equality rows, which
// keep it free. The fixing rows' duals come back with the solution (the KKT
// check includes them, and for a convex QP proves the optimum), and a bounds
// update that moves the fixed values matches a fresh solve. (Ipopt stops in
// restoration on the duplicate equality rows, so it is no reference here.)
TEST(InteriorPointSolver, SubstitutesFixedVariablesAndRecoversTheirDuals) {
  const QpProblem original = RandomQp(5, /*singular_p=*/true);
  auto unfixed = SolveQp(original);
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

  InteriorPointSolver solver;
  ASSERT_TRUE(solver.Setup(qp).ok());
  const QpSolution sol = solver.Solve();
  ASSERT_EQ(sol.status, QpStatus::kSolved);
  ExpectKktSatisfied(qp, sol, 1e-6);
  EXPECT_NEAR(sol.objective, unfixed->objective, 1e-7 * (1.0 + std::abs(unfixed->objective)));
  for (int j = 0; j < 5; ++j) EXPECT_EQ(sol.x[j], v[j]) << "fixed variable " << j;
  EXPECT_EQ(sol.x[5], 2.0 * v[5] / 2.0);

  // New fixed values, inside the other rows' slack: halfway to zero.
  for (int j = 0; j < 5; ++j) qp.l[box + j] = qp.u[box + j] = 0.5 * v[j];
  qp.l[m] = qp.u[m] = v[5];
  ASSERT_TRUE(solver.UpdateBounds(qp.l, qp.u).ok());
  const QpSolution moved = solver.Solve();
  auto fresh = SolveQp(qp);
  ASSERT_TRUE(fresh.ok());
  ASSERT_EQ(fresh->status, QpStatus::kSolved);
  ASSERT_EQ(moved.status, QpStatus::kSolved);
  EXPECT_NEAR(moved.objective, fresh->objective, 1e-7 * (1.0 + std::abs(fresh->objective)));
  ExpectKktSatisfied(qp, moved, 1e-6);
}

// The random QPs with every fourth variable fixed (its box row an equality
// at the unfixed optimum) against Ipopt.
TEST(InteriorPointSolver, MatchesIpoptWithFixedVariables) {
  for (std::uint32_t seed : {3u, 5u, 8u}) {
    for (bool singular_p : {false, true}) {
      SCOPED_TRACE(::testing::Message() << "seed " << seed << " singular " << singular_p);
      QpProblem qp = RandomQp(seed, singular_p);
      auto unfixed = SolveQp(qp);
      ASSERT_TRUE(unfixed.ok());
      ASSERT_EQ(unfixed->status, QpStatus::kSolved);
      const int n = qp.num_variables(), box = qp.num_constraints() - n;
      for (int j = 0; j < n; j += 4) qp.l[box + j] = qp.u[box + j] = unfixed->x[j];
      auto sol = SolveQp(qp);
      ASSERT_TRUE(sol.ok());
      ExpectMatchesIpopt(qp, *sol);
      ExpectKktSatisfied(qp, *sol, 1e-6);
    }
  }
}

// Every variable fixed: the Newton system has no variable left, and the rows
// on fixed variables alone are checked through their slacks and duals.
TEST(InteriorPointSolver, SolvesAQpWhoseVariablesAreAllFixed) {
  // x0 = 1, x1 = 2 (fixing rows), x0 + x1 <= 4 and x0 - x1 = -1.
  QpProblem qp =
      TwoVariableQp((VectorXd(2) << 1.0, -1.0).finished(),
                    {{0, 0, 1.0}, {1, 1, 1.0}, {2, 0, 1.0}, {2, 1, 1.0}, {3, 0, 1.0}, {3, 1, -1.0}},
                    (VectorXd(4) << 1.0, 2.0, -INFINITY, -1.0).finished(),
                    (VectorXd(4) << 1.0, 2.0, 4.0, -1.0).finished());
  auto sol = SolveQp(qp);
  ASSERT_TRUE(sol.ok());
  ASSERT_EQ(sol->status, QpStatus::kSolved);
  EXPECT_EQ(sol->x, (VectorXd(2) << 1.0, 2.0).finished());
  EXPECT_NEAR(sol->objective, 1.5, 1e-12);
  ExpectKktSatisfied(qp, *sol, 1e-6);  // (Ipopt fails here: three equalities in two variables)
  // x0 + x1 = 3 > 2.5, then x0 - x1 = 0 instead of -1: both infeasible.
  qp.u[2] = 2.5;
  auto over = SolveQp(qp);
  ASSERT_TRUE(over.ok());
  EXPECT_EQ(over->status, QpStatus::kPrimalInfeasible);
  qp.u[2] = 4.0;
  qp.l[3] = qp.u[3] = 0.0;
  auto inconsistent = SolveQp(qp);
  ASSERT_TRUE(inconsistent.ok());
  EXPECT_EQ(inconsistent->status, QpStatus::kPrimalInfeasible);
}

// A fixed variable that no other row admits: x0 = 1 (a fixing row) with
// x0 + x1 <= 0 and x1 >= 0. The certificate covers the fixing row.
TEST(InteriorPointSolver, CertifiesInfeasibilityThroughAFixedVariable) {
  const QpProblem qp =
      TwoVariableQp(VectorXd::Zero(2), {{0, 0, 1.0}, {1, 0, 1.0}, {1, 1, 1.0}, {2, 1, 1.0}},
                    (VectorXd(3) << 1.0, -INFINITY, 0.0).finished(),
                    (VectorXd(3) << 1.0, 0.0, INFINITY).finished());
  auto sol = SolveQp(qp);
  ASSERT_TRUE(sol.ok());
  ASSERT_EQ(sol->status, QpStatus::kPrimalInfeasible);
  // Farkas: A'y = 0 and sum over rows of (u_i y_i if y_i > 0, l_i y_i if y_i < 0) < 0.
  const VectorXd& y = sol->y;
  EXPECT_LE((qp.A.transpose() * y).lpNorm<Eigen::Infinity>(), 1e-6 * y.lpNorm<Eigen::Infinity>());
  double support = 0;
  for (int i = 0; i < 3; ++i) support += y[i] > 0 ? qp.u[i] * y[i] : qp.l[i] * y[i];
  EXPECT_LT(support, 0.0);
  EXPECT_EQ(testing::SolveWithIpopt(qp).outcome, IpoptResult::Outcome::kInfeasible);
}

// A bounds update restarts from the last cold solve: fewer Newton steps than
// a fresh solver needs, to the same optimum; restart_mu_fraction = 0 turns
// the restart off.
TEST(InteriorPointSolver, RestartsABoundsUpdateFromTheLastColdSolve) {
  testing::TrajectoryQpShape shape;
  QpProblem qp = testing::MakeTrajectoryQp(shape);
  InteriorPointSettings settings;
  InteriorPointSettings no_restart = settings;
  no_restart.restart_mu_fraction = 0;
  InteriorPointSolver solver, cold_solver;
  ASSERT_TRUE(solver.Setup(qp, settings).ok());
  ASSERT_TRUE(cold_solver.Setup(qp, no_restart).ok());
  ASSERT_EQ(solver.Solve().status, QpStatus::kSolved);
  ASSERT_EQ(cold_solver.Solve().status, QpStatus::kSolved);
  testing::ScaleTrustRegion(shape, 0.5, &qp.l, &qp.u);
  ASSERT_TRUE(solver.UpdateBounds(qp.l, qp.u).ok());
  ASSERT_TRUE(cold_solver.UpdateBounds(qp.l, qp.u).ok());
  const QpSolution restarted = solver.Solve();
  const QpSolution cold = cold_solver.Solve();
  auto fresh = SolveQp(qp, settings);
  ASSERT_TRUE(fresh.ok());
  ASSERT_EQ(restarted.status, QpStatus::kSolved);
  EXPECT_LT(restarted.iterations, fresh->iterations);
  EXPECT_EQ(cold.iterations, fresh->iterations);
  EXPECT_NEAR(restarted.objective, fresh->objective, 1e-7 * (1.0 + std::abs(fresh->objective)));
  ExpectKktSatisfied(qp, restarted, 1e-6);
}

// Bounds that make the QP infeasible after a solved one: the restart does
// not solve, so a cold solve certifies the infeasibility.
TEST(InteriorPointSolver, CertifiesInfeasibilityAfterABoundsUpdate) {
  // x0 + x1 in [0, 1], then in [2, 3] with x0, x1 in [0, 0.5].
  QpProblem qp =
      TwoVariableQp(VectorXd::Ones(2), {{0, 0, 1.0}, {0, 1, 1.0}, {1, 0, 1.0}, {2, 1, 1.0}},
                    VectorXd::Zero(3), (VectorXd(3) << 1.0, 0.5, 0.5).finished());
  InteriorPointSolver solver;
  ASSERT_TRUE(solver.Setup(qp).ok());
  ASSERT_EQ(solver.Solve().status, QpStatus::kSolved);
  qp.l[0] = 2.0;
  qp.u[0] = 3.0;
  ASSERT_TRUE(solver.UpdateBounds(qp.l, qp.u).ok());
  const QpSolution& sol = solver.Solve();
  EXPECT_EQ(sol.status, QpStatus::kPrimalInfeasible);
  EXPECT_EQ(testing::SolveWithIpopt(qp).outcome, IpoptResult::Outcome::kInfeasible);
}

TEST(InteriorPointSolver, SolvesAnUnconstrainedQp) {
  QpProblem qp;
  qp.P = FromTriplets(2, 2, {{0, 0, 2.0}, {1, 1, 4.0}});
  qp.q = (VectorXd(2) << -2.0, -4.0).finished();
  qp.A = SparseMatrix(0, 2);
  qp.l.resize(0);
  qp.u.resize(0);
  auto sol = SolveQp(qp);
  ASSERT_TRUE(sol.ok());
  ASSERT_EQ(sol->status, QpStatus::kSolved);
  EXPECT_NEAR((sol->x - VectorXd::Ones(2)).norm(), 0.0, 1e-6);
}

TEST(InteriorPointSolver, StopsAtTheIterationLimitWithTheLastIterate) {
  InteriorPointSettings settings;
  settings.max_iterations = 3;
  auto sol = SolveQp(testing::MakeTrajectoryQp({}), settings);
  ASSERT_TRUE(sol.ok());
  EXPECT_EQ(sol->status, QpStatus::kIterationLimit);
  EXPECT_EQ(sol->iterations, 3);
  EXPECT_TRUE(sol->x.allFinite());
}

TEST(InteriorPointSolver, StopsAtOnceWhenItsIterateOverflows) {
  // Finite data whose products overflow: the cold start's x is about 1e300,
  // so its objective is not finite. Newton steps from there only made NaN,
  // until the iteration limit.
  const QpProblem qp = TwoVariableQp(Eigen::Vector2d(1e300, -1e300),
                                     {{0, 0, 1e300}, {0, 1, 1.0}, {1, 0, 1.0}, {2, 1, 1.0}},
                                     -VectorXd::Ones(3), VectorXd::Ones(3));
  const InteriorPointSettings settings;
  auto sol = SolveQp(qp, settings);
  ASSERT_TRUE(sol.ok());
  EXPECT_EQ(sol->status, QpStatus::kIterationLimit);
  EXPECT_LT(sol->iterations, settings.max_iterations);
}

TEST(InteriorPointSolver, ValidateNamesTheBadSettingsField) {
  InteriorPointSettings settings;
  settings.step_to_boundary = 1.5;
  const Status status = Validate(settings);
  EXPECT_EQ(status.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(ReasonOf(status), "INVALID_QP_SETTINGS");
  EXPECT_EQ(status.message(), "InteriorPointSettings.step_to_boundary = 1.5; must be in (0, 1)");
  settings = {};
  settings.restart_mu_fraction = 1;
  EXPECT_EQ(Validate(settings).message(),
            "InteriorPointSettings.restart_mu_fraction = 1; must be in [0, 1)");
  settings = {};
  settings.max_band_fill = NAN;
  EXPECT_EQ(Validate(settings).message(),
            "InteriorPointSettings.max_band_fill = nan; must be >= 0");
}

TEST(InteriorPointSolver, SetupRejectsBoundsThatAreNotAnInterval) {
  QpProblem qp;
  qp.P = FromTriplets(1, 1, {{0, 0, 1.0}});
  qp.q = VectorXd::Zero(1);
  qp.A = FromTriplets(1, 1, {{0, 0, 1.0}});
  qp.l = VectorXd::Constant(1, 2.0);
  qp.u = VectorXd::Constant(1, 1.0);
  InteriorPointSolver solver;
  const Status status = solver.Setup(qp);
  EXPECT_EQ(ReasonOf(status), "INVALID_QP");
  EXPECT_THAT(std::string(status.message()), ::testing::HasSubstr("QpProblem.l[0] = 2"));
  EXPECT_EQ(ReasonOf(solver.UpdateBounds(qp.l, qp.u)), "QP_NOT_SET_UP");
}

// Three dense rows over 10 variables: 55 terms g_ri g_rj per finite side.
TEST(InteriorPointSolver, SetupRefusesAKktMatrixPastItsTermBudget) {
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
  InteriorPointSettings settings;
  settings.max_kkt_terms = 4 * 55;
  InteriorPointSolver solver;
  EXPECT_TRUE(solver.Setup(qp, settings).ok());
  settings.max_kkt_terms = 4 * 55 - 1;
  const Status status = solver.Setup(qp, settings);
  EXPECT_EQ(status.code(), absl::StatusCode::kResourceExhausted);
  EXPECT_EQ(ReasonOf(status), "QP_TOO_LARGE");
  EXPECT_EQ(status.message(),
            "the QP's KKT matrix would be assembled from 220 terms; at most 219 "
            "(InteriorPointSettings.max_kkt_terms)");
  EXPECT_EQ(ReasonOf(solver.UpdateBounds(qp.l, qp.u)), "QP_NOT_SET_UP");
}

}  // namespace
}  // namespace trajopt::qp
