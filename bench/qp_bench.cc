// QP solves of trajectory-shaped SCO subproblems (tests/qp/trajectory_qp.h):
// 7 joints, T steps, 10 hinge slacks per interior step. Cold: Setup + Solve.
// Bounds update: the trust-region loop's case (trust region x0.5 / x2
// alternately on a solver that is set up once). Counters report the Newton
// iterations and whether the solve reached kSolved.
#include <benchmark/benchmark.h>

#include "engine/qp/interior_point_solver.h"
#include "tests/qp/trajectory_qp.h"

namespace trajopt::qp {
namespace {

// The accuracy the SCO issue asks of subproblems (residuals <= 1e-6
// relative), which is also what engine/planning solves with.
QpSettings BenchSettings() {
  QpSettings settings;
  settings.eps_abs = 1e-6;
  settings.eps_rel = 1e-6;
  return settings;
}

// Newton iterations and the solved fraction, averaged over the timed solves.
void ReportCounters(double iterations, double solved, benchmark::State* state) {
  state->counters["newton_iterations"] =
      benchmark::Counter(iterations, benchmark::Counter::kAvgIterations);
  state->counters["solved_fraction"] =
      benchmark::Counter(solved, benchmark::Counter::kAvgIterations);
}

void BM_TrajectoryQpCold(benchmark::State& state) {
  testing::TrajectoryQpShape shape;
  shape.steps = static_cast<int>(state.range(0));
  const QpProblem qp = testing::MakeTrajectoryQp(shape);
  double iterations = 0, solved = 0;
  for (auto _ : state) {
    InteriorPointSolver solver;
    if (!solver.Setup(qp, BenchSettings()).ok()) state.SkipWithError("setup failed");
    const QpSolution& sol = solver.Solve();
    iterations += sol.iterations;
    solved += sol.status == QpStatus::kSolved;
  }
  ReportCounters(iterations, solved, &state);
}

void BM_TrajectoryQpWarmBoundsUpdate(benchmark::State& state) {
  testing::TrajectoryQpShape shape;
  shape.steps = static_cast<int>(state.range(0));
  const QpProblem qp = testing::MakeTrajectoryQp(shape);
  Eigen::VectorXd l_small = qp.l, u_small = qp.u;
  testing::ScaleTrustRegion(shape, 0.5, &l_small, &u_small);
  InteriorPointSolver solver;
  if (!solver.Setup(qp, BenchSettings()).ok()) state.SkipWithError("setup failed");
  solver.Solve();
  bool small = false;
  double iterations = 0, solved = 0;
  for (auto _ : state) {
    small = !small;
    if (!solver.UpdateBounds(small ? l_small : qp.l, small ? u_small : qp.u).ok()) {
      state.SkipWithError("update failed");
    }
    const QpSolution& sol = solver.Solve();
    iterations += sol.iterations;
    solved += sol.status == QpStatus::kSolved;
  }
  ReportCounters(iterations, solved, &state);
}

BENCHMARK(BM_TrajectoryQpCold)->Arg(11)->Arg(21)->Arg(41)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_TrajectoryQpWarmBoundsUpdate)
    ->Arg(11)
    ->Arg(21)
    ->Arg(41)
    ->Unit(benchmark::kMicrosecond);

}  // namespace
}  // namespace trajopt::qp

BENCHMARK_MAIN();
