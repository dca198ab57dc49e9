#include "engine/needle/formulation.h"

#include <cmath>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "engine/common/se3.h"

namespace trajopt::needle {
namespace {

using Eigen::VectorXd;

// x with variable i moved by h through its block's retraction.
VectorXd Perturb(const sco::Problem& problem, const VectorXd& x, int i, double h) {
  VectorXd y = x;
  for (const sco::VariableBlock& b : problem.blocks()) {
    if (i < b.offset || i >= b.offset + b.size) continue;
    if (!b.retraction) {
      y(i) += h;
      break;
    }
    VectorXd delta = VectorXd::Zero(b.size), out(b.size);
    delta(i - b.offset) = h;
    b.retraction(x.segment(b.offset, b.size), delta, out);
    y.segment(b.offset, b.size) = out;
  }
  return y;
}

std::vector<double> Values(sco::ConstraintTerm& term, const VectorXd& x) {
  std::vector<sco::ConstraintValue> values;
  term.Value(x, &values);
  std::vector<double> out;
  for (const auto& v : values) out.push_back(v.value);
  return out;
}

// Every piece's constant equals the value and its coefficients the central
// differences of the values through the retraction.
void ExpectJacobianMatches(const sco::Problem& problem, sco::ConstraintTerm& term,
                           const VectorXd& x, double tolerance) {
  const std::vector<double> values = Values(term, x);
  std::vector<sco::ConstraintPiece> pieces;
  term.Convexify(x, &pieces);
  ASSERT_EQ(pieces.size(), values.size()) << term.name();
  ASSERT_FALSE(pieces.empty()) << term.name() << ": nothing to check";
  constexpr double h = 1e-6;
  for (int i = 0; i < problem.num_variables(); ++i) {
    const std::vector<double> plus = Values(term, Perturb(problem, x, i, h));
    const std::vector<double> minus = Values(term, Perturb(problem, x, i, -h));
    ASSERT_EQ(plus.size(), values.size()) << term.name() << " variable " << i;
    ASSERT_EQ(minus.size(), values.size()) << term.name() << " variable " << i;
    for (size_t k = 0; k < pieces.size(); ++k) {
      double analytic = 0;
      for (size_t j = 0; j < pieces[k].expr.indices.size(); ++j) {
        if (pieces[k].expr.indices[j] == i) analytic += pieces[k].expr.coefficients[j];
      }
      const double numeric = (plus[k] - minus[k]) / (2 * h);
      EXPECT_NEAR(analytic, numeric, tolerance)
          << term.name() << " piece " << k << " variable " << i;
    }
    for (size_t k = 0; k < pieces.size(); ++k) {
      EXPECT_NEAR(pieces[k].expr.constant, values[k], 1e-12) << term.name() << " piece " << k;
    }
  }
}

// A world with a sphere between two curves that twist and bend, and a
// fixed segment of a curve planned before.
struct Fixture {
  collision::CollisionWorld world;
  std::vector<CurveSpec> specs;
  NeedleOptions options;
  std::vector<CurveSegment> fixed;
  std::vector<Eigen::Isometry3d> X0;
  std::vector<Controls> u;

  explicit Fixture(Method method, bool constant_curvature) {
    collision::Scene scene;
    scene.objects.push_back(
        {"ball", Sphere{0.004}, Eigen::Isometry3d(Eigen::Translation3d(0.009, 0, 0.03))});
    world = collision::CollisionWorld::FromScene(scene).value();
    options.method = method;
    options.num_steps = 5;
    options.constant_curvature = constant_curvature;
    options.check_distance_m = 0.02;
    CurveSpec a, b;
    a.start = BoxZone{Eigen::Vector3d(0, 0, 0), Eigen::Vector3d(0.01, 0.01, 0.001)};
    a.goal = SphereZone{Eigen::Vector3d(0.0, 0.0, 0.06), 0.0025};
    a.start_direction = Eigen::Vector3d(0.1, 0, 1).normalized();
    b.start = SphereZone{Eigen::Vector3d(0.02, 0.001, 0.0), 0.001};
    b.goal = BoxZone{Eigen::Vector3d(0.02, 0, 0.06), Eigen::Vector3d(0.01, 0.01, 0.001)};
    specs = {a, b};
    fixed.push_back(
        {Eigen::Vector3d(-0.01, 0.0, 0.01), Eigen::Vector3d(-0.01, 0.002, 0.05), 0.001, "old"});
    Eigen::Isometry3d Xa = Eigen::Isometry3d::Identity();
    Xa.linear() = So3Exp(Eigen::Vector3d(0.05, -0.2, 0.3));
    Xa.translation() = Eigen::Vector3d(0.001, 0.0005, 0);
    Eigen::Isometry3d Xb = Eigen::Isometry3d::Identity();
    Xb.linear() = So3Exp(Eigen::Vector3d(-0.1, 0.1, 0.7));
    Xb.translation() = Eigen::Vector3d(0.019, 0.0, 0.0);
    X0 = {Xa, Xb};
    const double step = 0.011;
    const double turn = constant_curvature ? 12.5 * step : 0.05;
    u = {Controls{step, {0.3, -0.4, 0.8, 0.1, -1.2}, std::vector<double>(5, turn)},
         Controls{step, {-0.2, 0.5, 0.0, 0.9, 0.3}, {turn, 0.02, 0.1, turn, 0.0}}};
  }
};

class NeedleTerms : public ::testing::TestWithParam<Method> {};

TEST_P(NeedleTerms, JacobiansMatchFiniteDifferences) {
  for (const bool constant : {true, false}) {
    Fixture f(GetParam(), constant);
    std::vector<CurveLayout> layouts;
    sco::Problem problem = BuildProblem(f.world, f.specs, f.options, f.fixed, &layouts);
    ASSERT_TRUE(problem.Validate().ok());
    VectorXd x = InitialValues(problem, layouts, f.X0, f.u);
    // Collocation: move the poses off the rollout so Eq. 33b is not zero.
    if (GetParam() == Method::kCollocation) {
      for (int t = 1; t <= f.options.num_steps; ++t) {
        x.segment<6>(layouts[0].pose + 6 * t) += 0.01 * Vector6d::Constant(t % 2 ? 1 : -1);
      }
    }
    x(problem.num_variables() - 1) = 0.3;  // d_min
    int checked = 0;
    for (const auto& term : problem.constraints()) {
      SCOPED_TRACE(term->name());
      ExpectJacobianMatches(problem, *term, x, 2e-5);
      ++checked;
    }
    EXPECT_EQ(checked, GetParam() == Method::kCollocation ? 9 : 7);
  }
}

INSTANTIATE_TEST_SUITE_P(BothMethods, NeedleTerms,
                         ::testing::Values(Method::kShooting, Method::kCollocation));

TEST(NeedleFormulation, CollocationConstraintVanishesOnTheRolloutAndShootingAgrees) {
  Fixture colloc(Method::kCollocation, true), shoot(Method::kShooting, true);
  std::vector<CurveLayout> lc, ls;
  sco::Problem pc = BuildProblem(colloc.world, colloc.specs, colloc.options, {}, &lc);
  sco::Problem ps = BuildProblem(shoot.world, shoot.specs, shoot.options, {}, &ls);
  const VectorXd xc = InitialValues(pc, lc, colloc.X0, colloc.u);
  const VectorXd xs = InitialValues(ps, ls, shoot.X0, shoot.u);
  for (const auto& term : pc.constraints()) {
    // Curve 0's (the first such term): the one the perturbation below moves.
    if (term->name() != "needle_kinematics") continue;
    for (const double v : Values(*term, xc)) EXPECT_NEAR(v, 0.0, 1e-12);
    // A pose off its rollout violates it by about the offset.
    VectorXd off = xc;
    off(lc[0].pose + 6 * 3 + 1) += 0.05;
    double largest = 0;
    for (const double v : Values(*term, off)) largest = std::max(largest, std::abs(v));
    EXPECT_NEAR(largest, 0.05, 0.01);
    break;
  }
  for (size_t c = 0; c < lc.size(); ++c) {
    CurveState sc, ss;
    EvaluateCurve(lc[c], xc, &sc);
    EvaluateCurve(ls[c], xs, &ss);
    ASSERT_EQ(sc.X.size(), ss.X.size());
    for (size_t t = 0; t < sc.X.size(); ++t) {
      EXPECT_TRUE(sc.X[t].isApprox(ss.X[t], 1e-12)) << "curve " << c << " pose " << t;
    }
  }
}

}  // namespace
}  // namespace trajopt::needle
