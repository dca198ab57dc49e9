#include "engine/sco/optimizer.h"

#include <cmath>
#include <functional>
#include <limits>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

namespace trajopt::sco {
namespace {

using Eigen::VectorXd;
using Function = std::function<double(const VectorXd&)>;
using Gradient = std::function<VectorXd(const VectorXd&)>;

// f(x) + g(x)' delta: the first-order model at x, affine in the step.
AffExpr Linearize(const Function& f, const Gradient& g, const VectorXd& x) {
  AffExpr expr(f(x));
  const VectorXd grad = g(x);
  for (int i = 0; i < grad.size(); ++i) expr.AddTerm(i, grad[i]);
  return expr;
}

// Checks the optimizer's call-order contract: Convexify(x) follows Value(x)
// at the same x with no other call in between.
class CallOrder {
 public:
  void Value(const VectorXd& x) { last_value_x_ = x; }
  void Convexify(const VectorXd& x) {
    ASSERT_TRUE(last_value_x_.has_value());
    EXPECT_EQ(*last_value_x_, x) << "Convexify(x) not preceded by Value(x)";
    last_value_x_.reset();
  }

 private:
  std::optional<VectorXd> last_value_x_;
};

// A smooth cost f, convexified as its first-order model (one kLinear piece).
class SmoothCost : public CostTerm {
 public:
  SmoothCost(std::string name, Function f, Gradient g)
      : name_(std::move(name)), f_(std::move(f)), g_(std::move(g)) {}
  const std::string& name() const override { return name_; }
  double Value(const VectorXd& x) override {
    order_.Value(x);
    return f_(x);
  }
  void Convexify(const VectorXd& x, std::vector<CostPiece>* pieces) override {
    order_.Convexify(x);
    pieces->push_back({1.0, Linearize(f_, g_, x), PieceKind::kLinear});
  }

 private:
  std::string name_;
  Function f_;
  Gradient g_;
  CallOrder order_;
};

// One smooth scalar constraint h(x) = 0 or g(x) <= 0, linearized.
class SmoothConstraint : public ConstraintTerm {
 public:
  SmoothConstraint(std::string name, ConstraintType type, Function f, Gradient g,
                   double coefficient = 1.0)
      : name_(std::move(name)),
        type_(type),
        f_(std::move(f)),
        g_(std::move(g)),
        coefficient_(coefficient) {}
  const std::string& name() const override { return name_; }
  ConstraintType type() const override { return type_; }
  void Value(const VectorXd& x, std::vector<ConstraintValue>* values) override {
    order_.Value(x);
    values->push_back({coefficient_, f_(x)});
  }
  void Convexify(const VectorXd& x, std::vector<ConstraintPiece>* pieces) override {
    order_.Convexify(x);
    pieces->push_back({coefficient_, Linearize(f_, g_, x)});
  }

 private:
  std::string name_;
  ConstraintType type_;
  Function f_;
  Gradient g_;
  double coefficient_;
  CallOrder order_;
};

AffExpr Var(int i, double coefficient = 1.0, double constant = 0.0) {
  AffExpr e(constant);
  e.AddTerm(i, coefficient);
  return e;
}

Eigen::SparseMatrix<double> Dense(const Eigen::MatrixXd& M) { return M.sparseView(); }

// HS021: min 0.01 x1^2 + x2^2 - 100, 10 x1 - x2 >= 10, 2 <= x1 <= 50,
// -50 <= x2 <= 50; x0 = (-1, -1); x* = (2, 0), f* = -99.96.
TEST(ScoHockSchittkowski, SolvesHs021FromTheStandardStart) {
  Problem problem;
  problem.AddVariables("x", 2, Eigen::Vector2d(2, -50), Eigen::Vector2d(50, 50));
  problem.AddSquaredCost(0.01, Var(0));
  problem.AddSquaredCost(1.0, Var(1));
  problem.AddLinearCost(AffExpr(-100.0));
  AffExpr c(10.0);  // 10 - 10 x1 + x2 <= 0
  c.AddTerm(0, -10.0);
  c.AddTerm(1, 1.0);
  problem.AddLinearConstraint(c, ConstraintType::kInequality);
  auto result = Optimize(problem, Eigen::Vector2d(-1, -1), ScoOptions{});
  ASSERT_TRUE(result.ok()) << result.status();
  EXPECT_EQ(result->termination, Termination::kConverged) << result->message;
  EXPECT_NEAR(result->cost, -99.96, 1e-4);
  EXPECT_NEAR(result->x[0], 2.0, 1e-4);
  EXPECT_NEAR(result->x[1], 0.0, 1e-4);
}

// HS035: min 9 - 8x1 - 6x2 - 4x3 + 2x1^2 + 2x2^2 + x3^2 + 2x1x2 + 2x1x3,
// x1 + x2 + 2x3 <= 3, x >= 0; x0 = (0.5, 0.5, 0.5); f* = 1/9 at (4/3, 7/9, 4/9).
TEST(ScoHockSchittkowski, SolvesHs035FromTheStandardStart) {
  Problem problem;
  problem.AddVariables("x", 3, VectorXd::Zero(3), VectorXd::Constant(3, INFINITY));
  Eigen::Matrix3d P;
  P << 4, 2, 2, 2, 4, 0, 2, 0, 2;
  problem.AddQuadraticCost(Dense(P), Eigen::Vector3d(-8, -6, -4));
  problem.AddLinearCost(AffExpr(9.0));
  AffExpr c(-3.0);
  c.AddTerm(0, 1.0);
  c.AddTerm(1, 1.0);
  c.AddTerm(2, 2.0);
  problem.AddLinearConstraint(c, ConstraintType::kInequality);
  auto result = Optimize(problem, VectorXd::Constant(3, 0.5), ScoOptions{});
  ASSERT_TRUE(result.ok()) << result.status();
  EXPECT_EQ(result->termination, Termination::kConverged) << result->message;
  EXPECT_NEAR(result->cost, 1.0 / 9.0, 1e-4);
  EXPECT_NEAR(result->x[0], 4.0 / 3.0, 1e-4);
  EXPECT_NEAR(result->x[1], 7.0 / 9.0, 1e-4);
  EXPECT_NEAR(result->x[2], 4.0 / 9.0, 1e-4);
}

// HS076: min x1^2 + 0.5x2^2 + x3^2 + 0.5x4^2 - x1x3 + x3x4 - x1 - 3x2 + x3 - x4,
// x1 + 2x2 + x3 + x4 <= 5, 3x1 + x2 + 2x3 - x4 <= 4, x2 + 4x3 >= 1.5, x >= 0;
// x0 = (0.5, 0.5, 0.5, 0.5); f* = -4.681818181 at (3/11, 23/11, 0, 6/11).
TEST(ScoHockSchittkowski, SolvesHs076FromTheStandardStart) {
  Problem problem;
  problem.AddVariables("x", 4, VectorXd::Zero(4), VectorXd::Constant(4, INFINITY));
  Eigen::Matrix4d P;
  P << 2, 0, -1, 0, 0, 1, 0, 0, -1, 0, 2, 1, 0, 0, 1, 1;
  problem.AddQuadraticCost(Dense(P), Eigen::Vector4d(-1, -3, 1, -1));
  auto row = [](std::initializer_list<double> a, double b) {
    AffExpr e(b);
    int i = 0;
    for (double v : a) e.AddTerm(i++, v);
    return e;
  };
  problem.AddLinearConstraint(row({1, 2, 1, 1}, -5), ConstraintType::kInequality);
  problem.AddLinearConstraint(row({3, 1, 2, -1}, -4), ConstraintType::kInequality);
  problem.AddLinearConstraint(row({0, -1, -4, 0}, 1.5), ConstraintType::kInequality);
  auto result = Optimize(problem, VectorXd::Constant(4, 0.5), ScoOptions{});
  ASSERT_TRUE(result.ok()) << result.status();
  EXPECT_EQ(result->termination, Termination::kConverged) << result->message;
  EXPECT_NEAR(result->cost, -4.681818181, 1e-4);
  EXPECT_NEAR(result->x[0], 3.0 / 11.0, 1e-4);
  EXPECT_NEAR(result->x[1], 23.0 / 11.0, 1e-4);
  EXPECT_NEAR(result->x[2], 0.0, 1e-4);
  EXPECT_NEAR(result->x[3], 6.0 / 11.0, 1e-4);
}

// HS071: min x1 x4 (x1 + x2 + x3) + x3, x1 x2 x3 x4 >= 25,
// x1^2 + x2^2 + x3^2 + x4^2 = 40, 1 <= x <= 5; x0 = (1, 5, 5, 1);
// f* = 17.0140173 at (1, 4.7429994, 3.8211503, 1.3794082). Cost and both
// constraints are nonlinear: linearized cost, l1-penalized constraints.
Problem MakeHs071() {
  Problem problem;
  problem.AddVariables("x", 4, VectorXd::Ones(4), VectorXd::Constant(4, 5.0));
  problem.AddCost(std::make_unique<SmoothCost>(
      "objective", [](const VectorXd& x) { return x[0] * x[3] * (x[0] + x[1] + x[2]) + x[2]; },
      [](const VectorXd& x) {
        return VectorXd(Eigen::Vector4d(x[3] * (2 * x[0] + x[1] + x[2]), x[0] * x[3],
                                        x[0] * x[3] + 1, x[0] * (x[0] + x[1] + x[2])));
      }));
  problem.AddConstraint(std::make_unique<SmoothConstraint>(
      "product", ConstraintType::kInequality, [](const VectorXd& x) { return 25.0 - x.prod(); },
      [](const VectorXd& x) {
        return VectorXd(-Eigen::Vector4d(x[1] * x[2] * x[3], x[0] * x[2] * x[3], x[0] * x[1] * x[3],
                                         x[0] * x[1] * x[2]));
      }));
  problem.AddConstraint(std::make_unique<SmoothConstraint>(
      "sphere", ConstraintType::kEquality, [](const VectorXd& x) { return x.squaredNorm() - 40; },
      [](const VectorXd& x) { return VectorXd(2 * x); }));
  return problem;
}

ScoOptions Hs071Options() {
  // A linearized cost makes SCO a sequential LP: more iterations and tighter
  // tolerances than the paper's planning defaults to reach 1e-4.
  ScoOptions options;
  options.max_iterations = 300;
  options.ftol = 1e-10;
  options.xtol = 1e-10;
  options.min_trust_region = 1e-7;
  options.constraint_tolerance = 1e-7;
  return options;
}

TEST(ScoHockSchittkowski, SolvesHs071WithNonlinearCostAndConstraints) {
  Problem problem = MakeHs071();
  auto result = Optimize(problem, Eigen::Vector4d(1, 5, 5, 1), Hs071Options());
  ASSERT_TRUE(result.ok()) << result.status();
  EXPECT_EQ(result->termination, Termination::kConverged) << result->message;
  EXPECT_NEAR(result->cost, 17.0140173, 1e-4);
  // The published optimum to 1e-4 in cost; x to 1e-3, because the objective
  // is flat along the constraints there and a linearized cost (a sequential
  // LP) only pins x down to the square root of the cost accuracy.
  EXPECT_NEAR(result->x[0], 1.0, 1e-3);
  EXPECT_NEAR(result->x[1], 4.7429994, 1e-3);
  EXPECT_NEAR(result->x[2], 3.8211503, 1e-3);
  EXPECT_NEAR(result->x[3], 1.3794082, 1e-3);
  EXPECT_LE(result->max_violation, 1e-7);
  ASSERT_EQ(result->violations.size(), 2u);
  EXPECT_EQ(result->violations[0].name, "product");
  EXPECT_EQ(result->violations[1].name, "sphere");
}

TEST(TrustRegionSco, IsBitIdenticalAcrossRuns) {
  Problem a = MakeHs071();
  Problem b = MakeHs071();
  auto ra = Optimize(a, Eigen::Vector4d(1, 5, 5, 1), Hs071Options());
  auto rb = Optimize(b, Eigen::Vector4d(1, 5, 5, 1), Hs071Options());
  ASSERT_TRUE(ra.ok() && rb.ok());
  EXPECT_EQ(ra->x, rb->x);
  EXPECT_EQ(ra->merit, rb->merit);
  EXPECT_EQ(ra->qp_iterations, rb->qp_iterations);
  ASSERT_EQ(ra->iterations.size(), rb->iterations.size());
  for (size_t k = 0; k < ra->iterations.size(); ++k) {
    EXPECT_EQ(ra->iterations[k].merit, rb->iterations[k].merit);
    EXPECT_EQ(ra->iterations[k].trust_region, rb->iterations[k].trust_region);
  }
}

// A point pulled toward the common center of three overlapping disks must
// end up outside all of them: g_i(x) = r_i - |x - c_i| <= 0.
Problem MakeDisks() {
  Problem problem;
  problem.AddVariables("p", 2);
  // 100 |p|^2: stronger than mu0 = 10 can overcome, so penalties must rise.
  problem.AddSquaredCost(100.0, Var(0));
  problem.AddSquaredCost(100.0, Var(1));
  const std::vector<std::pair<Eigen::Vector2d, double>> disks = {
      {{0.3, 0.0}, 0.5}, {{-0.2, 0.2}, 0.4}, {{0.0, -0.3}, 0.45}};
  for (size_t k = 0; k < disks.size(); ++k) {
    const Eigen::Vector2d c = disks[k].first;
    const double r = disks[k].second;
    problem.AddConstraint(std::make_unique<SmoothConstraint>(
        "disk", ConstraintType::kInequality,
        [c, r](const VectorXd& x) { return r - (Eigen::Vector2d(x[0], x[1]) - c).norm(); },
        [c](const VectorXd& x) {
          const Eigen::Vector2d d = Eigen::Vector2d(x[0], x[1]) - c;
          return VectorXd(-d / d.norm());
        }));
  }
  return problem;
}

TEST(TrustRegionSco, PushesAPointOutOfSeveralDisksThroughPenaltyRounds) {
  Problem problem = MakeDisks();
  ScoOptions options;
  options.max_iterations = 100;
  auto result = Optimize(problem, Eigen::Vector2d(0.01, 0.02), options);
  ASSERT_TRUE(result.ok()) << result.status();
  EXPECT_EQ(result->termination, Termination::kConverged) << result->message;
  EXPECT_LE(result->max_violation, options.constraint_tolerance);
  EXPECT_GE(result->penalty_increases, 1);
  EXPECT_GT(result->iterations.back().penalty_round, 0);
  ASSERT_EQ(result->violations.size(), 1u);  // three terms, one name
  EXPECT_EQ(result->violations[0].name, "disk");
  // The start is inside all three disks.
  EXPECT_GT(result->iterations.front().max_violation, 0.1);
}

TEST(TrustRegionSco, ReturnsTheBestIterateAtTheIterationLimit) {
  Problem problem = MakeDisks();
  ScoOptions options;
  options.max_iterations = 2;
  auto result = Optimize(problem, Eigen::Vector2d(0.01, 0.02), options);
  ASSERT_TRUE(result.ok());
  EXPECT_EQ(result->termination, Termination::kIterationLimit);
  EXPECT_EQ(result->iterations.size(), 2u);
  ASSERT_EQ(result->x.size(), 2);
  // The merit MakeDisks defines, at penalty mu: 100 |p|^2 + mu sum of the
  // disks' violations, evaluated here from the problem's own formula.
  auto merit = [](const Eigen::Vector2d& p, double mu) {
    double violation = 0;
    for (const auto& [c, r] : std::vector<std::pair<Eigen::Vector2d, double>>{
             {{0.3, 0.0}, 0.5}, {{-0.2, 0.2}, 0.4}, {{0.0, -0.3}, 0.45}}) {
      violation += std::max(0.0, r - (p - c).norm());
    }
    return 100 * p.squaredNorm() + mu * violation;
  };
  const Eigen::Vector2d x0(0.01, 0.02);
  const Eigen::Vector2d x = result->x;
  EXPECT_NEAR(result->merit, merit(x, result->penalty), 1e-9 * std::abs(result->merit));
  // Two iterations moved it, and what is returned is better than the start.
  EXPECT_GT((x - x0).norm(), 1e-3);
  EXPECT_LT(merit(x, result->penalty), merit(x0, result->penalty));
}

TEST(TrustRegionSco, StopsAtThePenaltyLimitWhenConstraintsCannotBeMet) {
  Problem problem;
  problem.AddVariables("x", 1);
  problem.AddConstraint(std::make_unique<SmoothConstraint>(
      "impossible", ConstraintType::kInequality,
      [](const VectorXd& x) { return 1.0 + x[0] * x[0]; },
      [](const VectorXd& x) { return VectorXd::Constant(1, 2 * x[0]); }));
  ScoOptions options;
  options.max_penalty_increases = 2;
  options.max_iterations = 100;
  auto result = Optimize(problem, VectorXd::Constant(1, 0.5), options);
  ASSERT_TRUE(result.ok());
  EXPECT_EQ(result->termination, Termination::kPenaltyLimit) << result->message;
  EXPECT_EQ(result->penalty_increases, 2);
  EXPECT_NEAR(result->penalty, 1000.0, 1e-9);
  EXPECT_NEAR(result->x[0], 0.0, 1e-2);  // the violation 1 + x^2 is least at 0
  EXPECT_NEAR(result->violations[0].max_violation, 1.0, 1e-3);
}

// min w (x - 1)^2 s.t. 1 + x^2 <= 0: the violation is least near x = 0.
Problem ImpossibleWithCost(double weight) {
  Problem problem;
  problem.AddVariables("x", 1);
  AffExpr x_minus_1(-1.0);
  x_minus_1.AddTerm(0, 1.0);
  problem.AddSquaredCost(weight, x_minus_1);
  problem.AddConstraint(std::make_unique<SmoothConstraint>(
      "impossible", ConstraintType::kInequality,
      [](const VectorXd& x) { return 1.0 + x[0] * x[0]; },
      [](const VectorXd& x) { return VectorXd::Constant(1, 2 * x[0]); }));
  return problem;
}

TEST(TrustRegionSco, SkipsPenaltyRoundsOnceThePenaltyDominatesTheCost) {
  ScoOptions options;
  options.max_iterations = 100;
  options.penalty_dominance_stop = 100;
  // mu0 * 1 = 10 is ~1000 x the cost 0.01 (x - 1)^2 near x = 0: stop at once.
  Problem dominated = ImpossibleWithCost(0.01);
  auto result = Optimize(dominated, VectorXd::Constant(1, 0.5), options);
  ASSERT_TRUE(result.ok());
  EXPECT_EQ(result->termination, Termination::kPenaltyLimit) << result->message;
  EXPECT_EQ(result->penalty_increases, 0);
  EXPECT_THAT(result->message, ::testing::HasSubstr("local minimum of the violation"));

  // A cost that still competes with the penalty (10 (x - 1)^2 ~ 10 vs 10):
  // every round runs, as without the option.
  Problem competing = ImpossibleWithCost(10.0);
  result = Optimize(competing, VectorXd::Constant(1, 0.5), options);
  ASSERT_TRUE(result.ok());
  EXPECT_EQ(result->termination, Termination::kPenaltyLimit) << result->message;
  EXPECT_GT(result->penalty_increases, 0);

  options.penalty_dominance_stop = -1;
  EXPECT_EQ(ReasonOf(Validate(options)), "INVALID_SCO_OPTIONS");
}

TEST(TrustRegionSco, StopsAtTheTimeLimit) {
  Problem problem = MakeHs071();
  ScoOptions options = Hs071Options();
  options.time_limit = std::chrono::milliseconds(0);
  auto result = Optimize(problem, Eigen::Vector4d(1, 5, 5, 1), options);
  ASSERT_TRUE(result.ok());
  EXPECT_EQ(result->termination, Termination::kTimeLimit);
  EXPECT_EQ(result->x, Eigen::Vector4d(1, 5, 5, 1));
}

TEST(TrustRegionSco, ReportsAQpFailureForContradictoryLinearConstraints) {
  Problem problem;
  problem.AddVariables("x", 1);
  problem.AddSquaredCost(1.0, Var(0));
  problem.AddLinearConstraint(Var(0), ConstraintType::kInequality);             // x <= 0
  problem.AddLinearConstraint(Var(0, -1.0, 1.0), ConstraintType::kInequality);  // x >= 1
  auto result = Optimize(problem, VectorXd::Zero(1), ScoOptions{});
  ASSERT_TRUE(result.ok());
  EXPECT_EQ(result->termination, Termination::kQpFailure);
  EXPECT_THAT(result->message, ::testing::HasSubstr("primal infeasible"));
}

TEST(TrustRegionSco, TheCallbackCancelsTheSolve) {
  Problem problem = MakeHs071();
  int calls = 0;
  auto result = Optimize(problem, Eigen::Vector4d(1, 5, 5, 1), Hs071Options(),
                         [&](const IterationSummary& summary) {
                           ++calls;
                           EXPECT_EQ(summary.iteration, calls);
                           return calls < 3;
                         });
  ASSERT_TRUE(result.ok());
  EXPECT_EQ(result->termination, Termination::kCancelled);
  EXPECT_EQ(calls, 3);
  EXPECT_EQ(result->iterations.size(), 3u);
}

TEST(TrustRegionSco, ValidateNamesTheBadOptionsField) {
  ScoOptions options;
  options.max_iterations = -1;
  const Status status = Validate(options);
  EXPECT_EQ(status.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(ReasonOf(status), "INVALID_SCO_OPTIONS");
  EXPECT_EQ(status.message(), "ScoOptions.max_iterations = -1; must be >= 0");
  Problem problem;
  problem.AddVariables("x", 1);
  EXPECT_EQ(Optimize(problem, VectorXd::Zero(1), options).status().code(),
            absl::StatusCode::kInvalidArgument);
}

// Found by fuzzing the service: with penalty coefficients near the largest
// doubles, the QP overflows and returns NaN at its iteration limit. The SCO
// used to step there anyway, and evaluated its terms at NaN. It now ends in a
// QP failure at the last finite iterate. (The planner bounds its weights, so
// this is the engine's own guard.)
TEST(TrustRegionSco, AQpThatOverflowsIsAQpFailureNotAStepToNaN) {
  Problem problem;
  problem.AddVariables("x", 2, Eigen::Vector2d(-10, -10), Eigen::Vector2d(10, 10));
  problem.AddSquaredCost(1.0, Var(0));
  for (double center : {0.0, 0.5}) {  // outside two unit disks
    const Eigen::Vector2d c(center, 0);
    problem.AddConstraint(std::make_unique<SmoothConstraint>(
        "disk", ConstraintType::kInequality,
        [c](const VectorXd& x) { return 1.0 - (x - c).squaredNorm(); },
        [c](const VectorXd& x) -> VectorXd { return -2.0 * (x - c); }, 1e100));
  }
  const Eigen::Vector2d x0(0.1, 0.2);
  auto result = Optimize(problem, x0, ScoOptions{});
  ASSERT_TRUE(result.ok()) << result.status();
  EXPECT_EQ(result->termination, Termination::kQpFailure) << result->message;
  EXPECT_THAT(result->message, ::testing::HasSubstr("QP subproblem gave a non-finite step"));
  EXPECT_EQ(result->x, x0);
}

// x0 + x1 <= 1, linearized the way a self-collision is: as the sum of two
// gradients that both name x0, so its expression holds x0 twice.
class SumWithARepeatedVariable : public ConstraintTerm {
 public:
  const std::string& name() const override { return name_; }
  ConstraintType type() const override { return ConstraintType::kInequality; }
  void Value(const VectorXd& x, std::vector<ConstraintValue>* values) override {
    values->push_back({1.0, x[0] + x[1] - 1.0});
  }
  void Convexify(const VectorXd& x, std::vector<ConstraintPiece>* pieces) override {
    AffExpr e(x[0] + x[1] - 1.0);
    e.AddTerm(0, 0.5);
    e.AddTerm(1, 1.0);
    e.AddTerm(0, 0.5);
    pieces->push_back({1.0, e});
  }

 private:
  std::string name_ = "sum";
};

// The SCO checks the QP's size limit while it assembles the QP, before it
// builds A (the memory that saves is measured, not tested), and counts a
// repeated variable once, as the QP's own check on A does: the constraint's
// hinge row holds x0, x1 and its slack, 3 * 4 / 2 = 6 terms.
TEST(TrustRegionSco, AQpPastItsKktTermLimitIsAQpFailureThatCountsARepeatedVariableOnce) {
  Problem problem;
  problem.AddVariables("x", 2);
  problem.AddSquaredCost(1.0, Var(0, 1.0, -2.0));
  problem.AddConstraint(std::make_unique<SumWithARepeatedVariable>());
  ScoOptions options;
  options.qp.max_kkt_terms = 6;
  auto result = Optimize(problem, VectorXd::Zero(2), options);
  ASSERT_TRUE(result.ok()) << result.status();
  EXPECT_NE(result->termination, Termination::kQpFailure) << result->message;
  options.qp.max_kkt_terms = 5;
  result = Optimize(problem, VectorXd::Zero(2), options);
  ASSERT_TRUE(result.ok()) << result.status();
  EXPECT_EQ(result->termination, Termination::kQpFailure);
  EXPECT_EQ(result->message,
            "QP setup failed: the QP's KKT matrix would be assembled from 6 terms; at most 5 "
            "(QpSettings.max_kkt_terms)");
  EXPECT_EQ(result->qp_solves, 0);
}

// mu0 * k^n is the largest penalty the options can reach: 10 * 10^5 = 1e6 by
// default; one that overflows the QP subproblems is refused before a solve.
TEST(TrustRegionSco, ValidateBoundsTheLargestPenalty) {
  ScoOptions options;
  options.max_penalty_increases = 8;
  EXPECT_TRUE(Validate(options).ok());
  options.max_penalty_increases = 9;
  Status status = Validate(options);
  EXPECT_EQ(ReasonOf(status), "INVALID_SCO_OPTIONS");
  EXPECT_EQ(status.message(),
            "ScoOptions.initial_penalty * penalty_increase_factor^max_penalty_increases = "
            "10000000000; must be <= 1e+09");
  options = ScoOptions{};
  options.penalty_increase_factor = 1e300;
  EXPECT_EQ(ReasonOf(Validate(options)), "INVALID_SCO_OPTIONS");
  options = ScoOptions{};
  options.max_penalty_increases = 0;
  options.initial_penalty = 1e300;
  EXPECT_EQ(ReasonOf(Validate(options)), "INVALID_SCO_OPTIONS");
}

TEST(TrustRegionSco, ValidateKeepsTheMinimumTrustRegionBelowTheInitialOne) {
  ScoOptions options;
  options.min_trust_region = options.initial_trust_region;
  EXPECT_TRUE(Validate(options).ok());
  options.min_trust_region = 1.0;
  const Status status = Validate(options);
  EXPECT_EQ(ReasonOf(status), "INVALID_SCO_OPTIONS");
  EXPECT_EQ(status.message(),
            "ScoOptions.min_trust_region = 1; must be in (0, initial_trust_region = 0.1]");
}

TEST(TrustRegionSco, RejectsBoundsOnARetractionBlock) {
  Problem problem;
  problem.AddVariables("pose", 1, VectorXd::Zero(1), VectorXd::Ones(1),
                       [](const auto& x, const auto& d, auto out) { out = x + d; });
  const Status status = problem.Validate();
  EXPECT_EQ(ReasonOf(status), "INVALID_SCO_PROBLEM");
  EXPECT_THAT(std::string(status.message()), ::testing::HasSubstr("pose[0]"));
}

// Variables in different units share one trust region s: each one's box is
// s times its scale. Two exact quadratics pulled far away take one accepted
// step to the edge of their boxes, 0.1 and 0.5 wide; the step test (xtol)
// reads the step in the same units.
TEST(TrustRegionSco, ScalesTheBoxPerVariable) {
  Problem problem;
  problem.AddVariables("x", 2);
  for (int i = 0; i < 2; ++i) {
    AffExpr e(-10.0);
    e.AddTerm(i, 1.0);
    problem.AddSquaredCost(1.0, e);
  }
  problem.SetTrustRegionScale(1, 5.0);
  ScoOptions options;
  options.max_iterations = 1;
  auto result = Optimize(problem, VectorXd::Zero(2), options);
  ASSERT_TRUE(result.ok()) << result.status();
  ASSERT_EQ(result->iterations.size(), 1u);
  EXPECT_TRUE(result->iterations[0].accepted);
  EXPECT_NEAR(result->x[0], options.initial_trust_region, 1e-6);
  EXPECT_NEAR(result->x[1], 5.0 * options.initial_trust_region, 1e-6);

  // A step of 5 xtol in a variable of scale 10 is half xtol: converged.
  Problem small;
  small.AddVariables("x", 1);
  AffExpr e(-5 * options.xtol);
  e.AddTerm(0, 1.0);
  small.AddSquaredCost(1.0, e);
  small.SetTrustRegionScale(0, 10.0);
  ScoOptions strict;
  strict.ftol = 0;
  strict.min_model_improve = 0;
  auto converged = Optimize(small, VectorXd::Zero(1), strict);
  ASSERT_TRUE(converged.ok()) << converged.status();
  EXPECT_EQ(converged->termination, Termination::kConverged);
  EXPECT_THAT(converged->message, ::testing::HasSubstr("step 5e-07 below xtol"));
}

TEST(TrustRegionSco, RejectsATrustRegionScaleThatIsNotPositive) {
  for (double scale : {0.0, -1.0, std::nan(""), std::numeric_limits<double>::infinity()}) {
    Problem problem;
    problem.AddVariables("q", 2);
    problem.SetTrustRegionScale(1, scale);
    const Status status = problem.Validate();
    EXPECT_EQ(ReasonOf(status), "INVALID_SCO_PROBLEM") << scale;
    EXPECT_THAT(std::string(status.message()), ::testing::HasSubstr("q[1]: trust region scale"));
  }
  Problem problem;
  problem.AddVariables("q", 1);
  problem.SetTrustRegionScale(1, 2.0);
  EXPECT_THAT(std::string(problem.Validate().message()),
              ::testing::HasSubstr("SetTrustRegionScale: variable index 1 out of range"));
}

}  // namespace
}  // namespace trajopt::sco
