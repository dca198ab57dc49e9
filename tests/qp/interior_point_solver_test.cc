// What only the interior point does: its restart, its own settings, and its
// breakdown on overflow. The QP zoo (qp_solver_test.cc) runs it with every
// other backend.
#include "engine/qp/interior_point_solver.h"

#include <cmath>

#include <gtest/gtest.h>

#include "tests/qp/qp_checks.h"
#include "tests/qp/trajectory_qp.h"

namespace trajopt::qp {
namespace {

using Eigen::VectorXd;

// A bounds update restarts from the last cold solve: fewer Newton steps than
// a fresh solver needs, to the same optimum; restart_mu_fraction = 0 turns
// the restart off.
TEST(InteriorPointSolver, RestartsABoundsUpdateFromTheLastColdSolve) {
  testing::TrajectoryQpShape shape;
  QpProblem qp = testing::MakeTrajectoryQp(shape);
  InteriorPointSettings no_restart;
  no_restart.restart_mu_fraction = 0;
  InteriorPointSolver solver, cold_solver(no_restart), fresh_solver;
  ASSERT_TRUE(solver.Setup(qp).ok());
  ASSERT_TRUE(cold_solver.Setup(qp).ok());
  ASSERT_EQ(solver.Solve().status, QpStatus::kSolved);
  ASSERT_EQ(cold_solver.Solve().status, QpStatus::kSolved);
  testing::ScaleTrustRegion(shape, 0.5, &qp.l, &qp.u);
  ASSERT_TRUE(solver.UpdateBounds(qp.l, qp.u).ok());
  ASSERT_TRUE(cold_solver.UpdateBounds(qp.l, qp.u).ok());
  ASSERT_TRUE(fresh_solver.Setup(qp).ok());
  const QpSolution restarted = solver.Solve();
  const QpSolution cold = cold_solver.Solve();
  const QpSolution& fresh = fresh_solver.Solve();
  ASSERT_EQ(restarted.status, QpStatus::kSolved);
  EXPECT_LT(restarted.iterations, fresh.iterations);
  EXPECT_EQ(cold.iterations, fresh.iterations);
  EXPECT_NEAR(restarted.objective, fresh.objective, 1e-7 * (1.0 + std::abs(fresh.objective)));
  testing::ExpectKktSatisfied(qp, restarted, 1e-6);
}

TEST(InteriorPointSolver, StopsAtOnceWhenItsIterateOverflows) {
  // Finite data whose products overflow: the cold start's x is about 1e300,
  // so its objective is not finite. Newton steps from there only made NaN,
  // until the iteration limit.
  const QpProblem qp = testing::TwoVariableQp(
      Eigen::Vector2d(1e300, -1e300), {{0, 0, 1e300}, {0, 1, 1.0}, {1, 0, 1.0}, {2, 1, 1.0}},
      -VectorXd::Ones(3), VectorXd::Ones(3));
  const QpSettings settings;
  InteriorPointSolver solver;
  ASSERT_TRUE(solver.Setup(qp, settings).ok());
  const QpSolution& sol = solver.Solve();
  EXPECT_EQ(sol.status, QpStatus::kIterationLimit);
  EXPECT_LT(sol.iterations, settings.max_iterations);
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
  // Setup refuses a solver made with bad settings, and Solve has no problem.
  InteriorPointSolver solver(settings);
  EXPECT_EQ(Validate(settings), solver.Setup(testing::MakeTrajectoryQp({})));
  EXPECT_EQ(solver.Solve().x.size(), 0);
}

}  // namespace
}  // namespace trajopt::qp
