// Every planning cost and constraint term's linearization against central
// finite differences of its own value (STYLE.md: "Check every term's Jacobian
// against finite differences").
//
// What the checkers compare, and why that is the whole contract:
//
// - ConstraintTerm. Value(x) lists the inner functions g_j(x): the optimizer
//   applies |h| or |g|+ itself, so no hinge or abs is inside a constraint
//   value. Convexify(x) lists the affine pieces g_j(x) + J_j(x) delta in the
//   step. ExpectLinearizationMatchesFiniteDifferences checks that the pieces
//   match the values one to one (same count, same coefficient), that each
//   constant equals g_j(x), and that the coefficients (repeated indices
//   summed, as AffExpr defines) equal (g_j(x + h e_i) - g_j(x - h e_i)) / 2h
//   for every checked variable i. It also fails when the number of values
//   changes within +-h: the term is not differentiable there (a contact pair
//   enters or leaves d_check), which is a bad test point, not a pass.
// - CostTerm. Value(x) is one scalar, so only the model's total is
//   observable: ExpectCostLinearizationMatchesFiniteDifferences checks that
//   the model at delta = 0 (sum of c e, c |e|, c max(e, 0), c e^2) equals
//   Value(x), and that its gradient (c e', c sign(e0) e', c [e0 > 0] e',
//   2 c e0 e') equals the central differences of Value. It refuses a point
//   where an abs or hinge piece is within reach of its kink (|e0| no more than
//   twice the step's first-order change), where the model has no gradient.
//
// The trajectory variables are Euclidean (TrajectoryLayout has no
// retraction), so x + h e_i is the step the pieces are affine in. Each check
// gathers its mismatches into one failure (so EXPECT_NONFATAL_FAILURE can
// test the checker itself) and returns what it saw, so a test can assert it
// checked something.
//
// BuildProblem (engine/planning/planner.cc) adds no CostTerm: velocity and
// acceleration are exact squared costs of the QP. Its constraint terms are
// the collision term (discrete, swept, self pairs) and the pose, orientation
// and Cartesian velocity terms, each checked below on the demo arm and, when
// ../shared is present, on the Panda. The cost checker is exercised on
// hand-written terms so that it is ready for the first real CostTerm.
//
// One check fails on an engine bug and is skipped (TRAJOPT_RUN_KNOWN_BUGS=1
// runs it); the test's comment has the numbers:
// - DiscreteCollisionTerm.MatchesFiniteDifferencesForCylinderLinks: GJK's
//   distances and normals on cylinders are inexact.

#include <gtest/gtest-spi.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <deque>
#include <limits>
#include <memory>
#include <numeric>
#include <random>
#include <string>
#include <variant>
#include <vector>

#include <fmt/format.h>
#include <Eigen/Geometry>

#include "engine/collision/collision_world.h"
#include "engine/collision/narrowphase.h"
#include "engine/collision/robot_checker.h"
#include "engine/kinematics/kinematics_state.h"
#include "engine/kinematics/robot_model.h"
#include "engine/planning/collision_term.h"
#include "engine/planning/kinematic_terms.h"
#include "engine/planning/planner.h"
#include "engine/planning/trajectory.h"
#include "engine/sco/problem.h"
#include "tests/support/shared_data.h"

namespace trajopt::planning {
namespace {

using collision::CollisionWorld;
using collision::RobotCollisionChecker;
using collision::RobotCollisionModel;
using kinematics::ForwardKinematics;
using kinematics::KinematicsState;
using kinematics::RobotModel;

// ---------------------------------------------------------------------------
// The checkers.

// What a check saw: how many pieces it compared, and the largest
// |finite difference - linearization| over every checked entry.
struct FdReport {
  int num_pieces = 0;
  double max_error = 0;
};

// A constant must reproduce its value to rounding: both come from the same
// arithmetic at the same x.
constexpr double kConstantTolerance = 1e-12;
// At most this many mismatches are spelled out in a failure.
constexpr int kMaxListed = 8;

std::vector<int> AllVariables(int n) {
  std::vector<int> all(n);
  std::iota(all.begin(), all.end(), 0);
  return all;
}

// Entry (j, i) is coefficient of variable i in pieces[j] (repeats summed).
Eigen::MatrixXd DenseJacobian(const std::vector<sco::AffExpr>& exprs, int n, std::string* errors) {
  Eigen::MatrixXd J = Eigen::MatrixXd::Zero(static_cast<int>(exprs.size()), n);
  for (size_t j = 0; j < exprs.size(); ++j) {
    const sco::AffExpr& e = exprs[j];
    if (e.indices.size() != e.coefficients.size()) {
      *errors += fmt::format("  piece {}: {} indices but {} coefficients\n", j, e.indices.size(),
                             e.coefficients.size());
      continue;
    }
    for (size_t k = 0; k < e.indices.size(); ++k) {
      if (e.indices[k] < 0 || e.indices[k] >= n) {
        *errors +=
            fmt::format("  piece {}: variable index {} out of [0, {})\n", j, e.indices[k], n);
        continue;
      }
      J(static_cast<int>(j), e.indices[k]) += e.coefficients[k];
    }
  }
  return J;
}

// Checks term's Convexify(x) against central differences of Value with step
// `step` on `variables` (empty: all). An entry passes when
// |fd - linearized| <= tolerance * (1 + |fd|).
FdReport ExpectLinearizationMatchesFiniteDifferences(sco::ConstraintTerm& term,
                                                     const Eigen::VectorXd& x, double step,
                                                     double tolerance,
                                                     std::vector<int> variables = {}) {
  const int n = static_cast<int>(x.size());
  if (variables.empty()) variables = AllVariables(n);
  FdReport report;
  std::string errors;
  int listed = 0;
  auto list = [&](const std::string& line) {
    if (listed++ < kMaxListed) errors += line;
  };

  // The optimizer's call order: Convexify(x) right after Value(x).
  std::vector<sco::ConstraintValue> values;
  std::vector<sco::ConstraintPiece> pieces;
  term.Value(x, &values);
  term.Convexify(x, &pieces);
  report.num_pieces = static_cast<int>(pieces.size());
  if (pieces.size() != values.size()) {
    ADD_FAILURE() << "term '" << term.name() << "': Convexify gave " << pieces.size()
                  << " pieces for " << values.size() << " values";
    return report;
  }
  std::vector<sco::AffExpr> exprs;
  for (size_t j = 0; j < pieces.size(); ++j) {
    if (pieces[j].coefficient != values[j].coefficient) {
      list(fmt::format("  piece {}: coefficient {} but the value's is {}\n", j,
                       pieces[j].coefficient, values[j].coefficient));
    }
    const double v = values[j].value;
    const double c = pieces[j].expr.constant;
    if (!(std::abs(c - v) <= kConstantTolerance * (1 + std::abs(v)))) {
      list(fmt::format("  piece {}: constant {:.17g} but Value(x) = {:.17g}\n", j, c, v));
    }
    exprs.push_back(pieces[j].expr);
  }
  const Eigen::MatrixXd J = DenseJacobian(exprs, n, &errors);

  std::vector<sco::ConstraintValue> plus, minus;
  for (int i : variables) {
    Eigen::VectorXd xp = x, xm = x;
    xp(i) += step;
    xm(i) -= step;
    plus.clear();
    minus.clear();
    term.Value(xp, &plus);
    term.Value(xm, &minus);
    if (plus.size() != values.size() || minus.size() != values.size()) {
      list(
          fmt::format("  variable {}: {} values at x, {} at x + h, {} at x - h (not "
                      "differentiable here: choose another point)\n",
                      i, values.size(), plus.size(), minus.size()));
      continue;
    }
    for (size_t j = 0; j < values.size(); ++j) {
      const double fd = (plus[j].value - minus[j].value) / (xp(i) - xm(i));
      const double error = std::abs(fd - J(static_cast<int>(j), i));
      report.max_error = std::max(report.max_error, error);
      if (!(error <= tolerance * (1 + std::abs(fd)))) {
        list(
            fmt::format("  d value[{}] / d x[{}]: finite difference {:.10g}, linearization "
                        "{:.10g} (error {:.3g})\n",
                        j, i, fd, J(static_cast<int>(j), i), error));
      }
    }
  }
  if (listed > 0) {
    ADD_FAILURE() << "term '" << term.name() << "' at x = " << x.transpose() << ": " << listed
                  << " mismatches with step " << step << ", tolerance " << tolerance << "\n"
                  << errors << (listed > kMaxListed ? "  ...\n" : "");
  }
  return report;
}

// The same for a cost term: the convex model's value and gradient at
// delta = 0 against Value(x) and its central differences.
FdReport ExpectCostLinearizationMatchesFiniteDifferences(sco::CostTerm& term,
                                                         const Eigen::VectorXd& x, double step,
                                                         double tolerance,
                                                         std::vector<int> variables = {}) {
  const int n = static_cast<int>(x.size());
  if (variables.empty()) variables = AllVariables(n);
  FdReport report;
  std::string errors;
  int listed = 0;
  auto list = [&](const std::string& line) {
    if (listed++ < kMaxListed) errors += line;
  };

  const double value = term.Value(x);
  std::vector<sco::CostPiece> pieces;
  term.Convexify(x, &pieces);
  report.num_pieces = static_cast<int>(pieces.size());
  std::vector<sco::AffExpr> exprs;
  for (const sco::CostPiece& p : pieces) exprs.push_back(p.expr);
  const Eigen::MatrixXd J = DenseJacobian(exprs, n, &errors);

  double model = 0;
  Eigen::RowVectorXd gradient = Eigen::RowVectorXd::Zero(n);
  for (size_t j = 0; j < pieces.size(); ++j) {
    const sco::CostPiece& p = pieces[j];
    const double e0 = p.expr.constant;
    const Eigen::RowVectorXd de = J.row(static_cast<int>(j));
    // How far e moves within +-step: the kink must be out of reach.
    const double reach = 2 * step * de.cwiseAbs().sum();
    switch (p.kind) {
      case sco::PieceKind::kLinear:
        model += p.coefficient * e0;
        gradient += p.coefficient * de;
        break;
      case sco::PieceKind::kSquared:
        model += p.coefficient * e0 * e0;
        gradient += 2 * p.coefficient * e0 * de;
        break;
      case sco::PieceKind::kAbs:
      case sco::PieceKind::kHinge:
        if (std::abs(e0) <= reach) {
          list(
              fmt::format("  piece {} ({}): e = {:.3g} is within {:.3g} of its kink (not "
                          "differentiable here: choose another point)\n",
                          j, sco::ToString(p.kind), e0, reach));
        }
        if (p.kind == sco::PieceKind::kAbs) {
          model += p.coefficient * std::abs(e0);
          gradient += p.coefficient * (e0 > 0 ? 1.0 : -1.0) * de;
        } else if (e0 > 0) {
          model += p.coefficient * e0;
          gradient += p.coefficient * de;
        }
        break;
    }
  }
  if (!(std::abs(model - value) <= kConstantTolerance * (1 + std::abs(value)))) {
    list(fmt::format("  the model at delta = 0 is {:.17g} but Value(x) = {:.17g}\n", model, value));
  }
  for (int i : variables) {
    Eigen::VectorXd xp = x, xm = x;
    xp(i) += step;
    xm(i) -= step;
    const double fd = (term.Value(xp) - term.Value(xm)) / (xp(i) - xm(i));
    const double error = std::abs(fd - gradient(i));
    report.max_error = std::max(report.max_error, error);
    if (!(error <= tolerance * (1 + std::abs(fd)))) {
      list(
          fmt::format("  d cost / d x[{}]: finite difference {:.10g}, linearization {:.10g} "
                      "(error {:.3g})\n",
                      i, fd, gradient(i), error));
    }
  }
  if (listed > 0) {
    ADD_FAILURE() << "cost '" << term.name() << "' at x = " << x.transpose() << ": " << listed
                  << " mismatches with step " << step << ", tolerance " << tolerance << "\n"
                  << errors << (listed > kMaxListed ? "  ...\n" : "");
  }
  return report;
}

// ---------------------------------------------------------------------------
// The checkers check themselves: a term with a known, smooth value and a
// linearization that is right or wrong in one chosen way.

enum class Flaw { kNone, kWrongEntry, kWrongConstant, kMissingPiece, kWrongCoefficient };

// g(x) = [sin(x0) x1 - 0.3, x0^2 + exp(x1) x2, x2 - x0] with x1 appearing twice
// in the second piece (repeated indices are summed).
class AnalyticConstraint final : public sco::ConstraintTerm {
 public:
  explicit AnalyticConstraint(Flaw flaw) : flaw_(flaw) {}
  const std::string& name() const override { return name_; }
  sco::ConstraintType type() const override { return sco::ConstraintType::kInequality; }
  void Value(const Eigen::VectorXd& x, std::vector<sco::ConstraintValue>* values) override {
    for (double g : G(x)) values->push_back({2.0, g});
  }
  void Convexify(const Eigen::VectorXd& x, std::vector<sco::ConstraintPiece>* pieces) override {
    const std::vector<double> g = G(x);
    sco::AffExpr e0(g[0]), e1(g[1]), e2(g[2]);
    e0.AddTerm(0, std::cos(x(0)) * x(1));
    e0.AddTerm(1, std::sin(x(0)));
    e1.AddTerm(0, 2 * x(0));
    e1.AddTerm(1, 0.5 * std::exp(x(1)) * x(2));
    e1.AddTerm(2, std::exp(x(1)));
    e1.AddTerm(1, 0.5 * std::exp(x(1)) * x(2));
    e2.AddTerm(2, 1.0);
    e2.AddTerm(0, flaw_ == Flaw::kWrongEntry ? -1.001 : -1.0);
    if (flaw_ == Flaw::kWrongConstant) e2.constant += 1e-6;
    pieces->push_back({2.0, std::move(e0)});
    pieces->push_back({flaw_ == Flaw::kWrongCoefficient ? 1.0 : 2.0, std::move(e1)});
    if (flaw_ != Flaw::kMissingPiece) pieces->push_back({2.0, std::move(e2)});
  }

 private:
  static std::vector<double> G(const Eigen::VectorXd& x) {
    return {std::sin(x(0)) * x(1) - 0.3, x(0) * x(0) + std::exp(x(1)) * x(2), x(2) - x(0)};
  }
  const std::string name_ = "analytic";
  Flaw flaw_;
};

// cost(x) = 1.5 (x0 x1) + 0.5 |x1 - 1| + 2 max(x2^2 - 0.5, 0) + 3 (x0 + x2)^2,
// one piece of each kind; kWrongEntry drops the hinge's x2 gradient.
class AnalyticCost final : public sco::CostTerm {
 public:
  explicit AnalyticCost(Flaw flaw) : flaw_(flaw) {}
  const std::string& name() const override { return name_; }
  double Value(const Eigen::VectorXd& x) override {
    return 1.5 * x(0) * x(1) + 0.5 * std::abs(x(1) - 1) + 2 * std::max(x(2) * x(2) - 0.5, 0.0) +
           3 * std::pow(x(0) + x(2), 2);
  }
  void Convexify(const Eigen::VectorXd& x, std::vector<sco::CostPiece>* pieces) override {
    sco::AffExpr linear(x(0) * x(1)), abs(x(1) - 1), hinge(x(2) * x(2) - 0.5), squared(x(0) + x(2));
    linear.AddTerm(0, x(1));
    linear.AddTerm(1, x(0));
    abs.AddTerm(1, 1.0);
    if (flaw_ != Flaw::kWrongEntry) hinge.AddTerm(2, 2 * x(2));
    squared.AddTerm(0, 1.0);
    squared.AddTerm(2, 1.0);
    pieces->push_back({1.5, std::move(linear), sco::PieceKind::kLinear});
    pieces->push_back({0.5, std::move(abs), sco::PieceKind::kAbs});
    pieces->push_back({2.0, std::move(hinge), sco::PieceKind::kHinge});
    pieces->push_back({3.0, std::move(squared), sco::PieceKind::kSquared});
  }

 private:
  const std::string name_ = "analytic_cost";
  Flaw flaw_;
};

const Eigen::Vector3d kAnalyticX(0.7, -0.4, 1.3);

TEST(FiniteDifferenceChecker, PassesACorrectConstraintLinearization) {
  AnalyticConstraint term(Flaw::kNone);
  const FdReport report = ExpectLinearizationMatchesFiniteDifferences(term, kAnalyticX, 1e-6, 1e-7);
  EXPECT_EQ(report.num_pieces, 3);
  EXPECT_LT(report.max_error, 1e-8);
}

TEST(FiniteDifferenceChecker, DetectsAWrongJacobianEntry) {
  // -1.001 instead of -1: a 0.1% error in one entry.
  AnalyticConstraint term(Flaw::kWrongEntry);
  EXPECT_NONFATAL_FAILURE(ExpectLinearizationMatchesFiniteDifferences(term, kAnalyticX, 1e-6, 1e-7),
                          "d value[2] / d x[0]");
}

TEST(FiniteDifferenceChecker, DetectsAConstantThatIsNotTheValue) {
  AnalyticConstraint term(Flaw::kWrongConstant);
  EXPECT_NONFATAL_FAILURE(ExpectLinearizationMatchesFiniteDifferences(term, kAnalyticX, 1e-6, 1e-7),
                          "piece 2: constant");
}

TEST(FiniteDifferenceChecker, DetectsAMissingPieceAndAWrongCoefficient) {
  AnalyticConstraint missing(Flaw::kMissingPiece);
  EXPECT_NONFATAL_FAILURE(
      ExpectLinearizationMatchesFiniteDifferences(missing, kAnalyticX, 1e-6, 1e-7),
      "2 pieces for 3 values");
  AnalyticConstraint coefficient(Flaw::kWrongCoefficient);
  EXPECT_NONFATAL_FAILURE(
      ExpectLinearizationMatchesFiniteDifferences(coefficient, kAnalyticX, 1e-6, 1e-7),
      "piece 1: coefficient 1");
}

TEST(FiniteDifferenceChecker, PassesACorrectCostModelOfEveryPieceKind) {
  AnalyticCost term(Flaw::kNone);
  const FdReport report =
      ExpectCostLinearizationMatchesFiniteDifferences(term, kAnalyticX, 1e-6, 1e-7);
  EXPECT_EQ(report.num_pieces, 4);
  EXPECT_LT(report.max_error, 1e-8);
}

TEST(FiniteDifferenceChecker, DetectsAWrongCostGradientAndRefusesAKink) {
  AnalyticCost wrong(Flaw::kWrongEntry);
  EXPECT_NONFATAL_FAILURE(
      ExpectCostLinearizationMatchesFiniteDifferences(wrong, kAnalyticX, 1e-6, 1e-7),
      "d cost / d x[2]");
  // |x1 - 1| at x1 = 1: the abs piece has no gradient there.
  AnalyticCost kinked(Flaw::kNone);
  EXPECT_NONFATAL_FAILURE(ExpectCostLinearizationMatchesFiniteDifferences(
                              kinked, Eigen::Vector3d(0.7, 1.0, 1.3), 1e-6, 1e-7),
                          "of its kink");
}

// ---------------------------------------------------------------------------
// Robots, trajectories, scenes.

std::shared_ptr<const RobotModel> LoadRobot(const std::string& urdf, const std::string& srdf) {
  auto source = kinematics::RobotSourceFromFiles(urdf, srdf);
  EXPECT_TRUE(source.ok()) << source.status();
  if (!source.ok()) return nullptr;
  auto model = RobotModel::Load(*source);
  EXPECT_TRUE(model.ok()) << model.status();
  return model.ok() ? *model : nullptr;
}

// A robot and one of its planning groups, loaded once per test binary (the
// Panda's meshes take a while under the sanitizers).
struct Arm {
  std::shared_ptr<const RobotModel> model;
  std::shared_ptr<const RobotCollisionModel> collision;
  const kinematics::Group* group = nullptr;
  int tip = -1;  // the link the kinematic terms constrain

  TrajectoryLayout Layout(int num_steps) const {
    return TrajectoryLayout(num_steps, group->dofs, model->default_configuration());
  }
};

Arm MakeArm(std::shared_ptr<const RobotModel> model, const std::string& group,
            const std::string& tip) {
  Arm arm;
  if (model == nullptr) return arm;
  auto collision = RobotCollisionModel::Build(model);
  EXPECT_TRUE(collision.ok()) << collision.status();
  if (!collision.ok()) return arm;
  arm.collision = *collision;
  arm.group = model->FindGroup(group);
  EXPECT_NE(arm.group, nullptr) << group;
  auto link = model->FindLink(tip);
  EXPECT_TRUE(link.has_value()) << tip;
  arm.tip = link.value_or(-1);
  arm.model = std::move(model);
  return arm;
}

const Arm& DemoArm() {
  static const Arm arm = [] {
    const std::string dir = testing::SourceDir() + "/models/demo_arm";
    return MakeArm(LoadRobot(dir + "/demo_arm.urdf", dir + "/demo_arm.srdf"), "arm", "tool_tip");
  }();
  return arm;
}

const Arm& Panda(const std::string& dir) {
  static const Arm arm =
      MakeArm(LoadRobot(dir + "/panda.urdf", dir + "/panda.srdf"), "panda_arm", "panda_hand");
  return arm;
}

#define TRAJOPT_REQUIRE_ARM(arm)   \
  ASSERT_NE((arm).model, nullptr); \
  ASSERT_NE((arm).group, nullptr); \
  ASSERT_GE((arm).tip, 0)

// A check that fails because of a known engine bug (named in the test's
// comment) is skipped, unless TRAJOPT_RUN_KNOWN_BUGS is set: then it runs and
// shows the bug's numbers.
#define TRAJOPT_SKIP_KNOWN_BUG(message) \
  if (std::getenv("TRAJOPT_RUN_KNOWN_BUGS") == nullptr) GTEST_SKIP() << (message)

// A trajectory whose first waypoint is uniform in the middle 80% of the
// group's limits and whose later ones each move every DOF by up to
// max_step (rad), kept inside the limits.
Eigen::VectorXd RandomTrajectory(const Arm& arm, const TrajectoryLayout& layout, unsigned seed,
                                 double max_step) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  const int K = layout.num_group_dofs();
  Eigen::VectorXd x(layout.num_variables());
  for (int k = 0; k < K; ++k) {
    const int dof = layout.group_dofs()[k];
    const double lo = arm.model->lower_limits()(dof), hi = arm.model->upper_limits()(dof);
    x(layout.var(0, k)) = lo + (0.1 + 0.8 * unit(rng)) * (hi - lo);
    for (int t = 1; t < layout.num_steps(); ++t) {
      const double q = x(layout.var(t - 1, k)) + max_step * (2 * unit(rng) - 1);
      x(layout.var(t, k)) = std::clamp(q, lo, hi);
    }
  }
  return x;
}

KinematicsState StateAt(const Arm& arm, const TrajectoryLayout& layout, const Eigen::VectorXd& x,
                        int t) {
  Eigen::VectorXd q;
  layout.FullConfiguration(x, t, &q);
  KinematicsState state(*arm.model);
  ForwardKinematics(*arm.model, q, &state);
  return state;
}

// Every variable but the first waypoint's. The collision term leaves the
// start's columns out on purpose: the planner fixes the start with equal
// bounds, so they carry no information (collision_term.cc AddPointGradient).
std::vector<int> AllButStart(const TrajectoryLayout& layout) {
  std::vector<int> v(layout.num_variables() - layout.num_group_dofs());
  std::iota(v.begin(), v.end(), layout.num_group_dofs());
  return v;
}

Eigen::Vector3d RandomUnit(std::mt19937& rng) {
  std::normal_distribution<double> normal;
  return Eigen::Vector3d(normal(rng), normal(rng), normal(rng)).normalized();
}

// ---------------------------------------------------------------------------
// Kinematic terms. Forward kinematics is exact to rounding, so with h = 1e-6
// the central difference's errors are the truncation h^2/6 |f'''| (~1e-13 for
// link motions of a metre per radian) and the rounding eps |f| / h (~1e-10);
// the worst error measured over these tests is 2.4e-9 (the Panda's pose
// goal). 1e-7 is forty times that, and a millionth of a real mistake (a
// dropped frame rotation or Jacobian term is O(0.1)).
constexpr double kKinematicStep = 1e-6;
constexpr double kKinematicTolerance = 1e-7;

Eigen::Isometry3d LinkPose(const Arm& arm, const TrajectoryLayout& layout, const Eigen::VectorXd& x,
                           int t) {
  return StateAt(arm, layout, x, t).X_WL(arm.tip);
}

PoseGoal GoalFor(const Arm& arm, const Eigen::Isometry3d& X_WT) {
  PoseGoal goal;
  goal.link = arm.model->links()[arm.tip].name;
  goal.X_WT = X_WT;
  // Unequal weights, so a row mixed up with another shows; one zero weight
  // (its row is left out of both values and pieces).
  goal.position_weights = Eigen::Vector3d(1.0, 2.0, 0.5);
  goal.rotation_weights = Eigen::Vector3d(0.3, 1.0, 2.0);
  return goal;
}

void CheckPoseConstraintAtRandomConfigurations(const Arm& arm) {
  const TrajectoryLayout layout = arm.Layout(3);
  for (unsigned seed : {1u, 2u, 3u}) {
    SCOPED_TRACE(fmt::format("seed {}", seed));
    const Eigen::VectorXd x = RandomTrajectory(arm, layout, seed, 0.5);
    // The target: where the tip is in another random trajectory.
    const Eigen::VectorXd other = RandomTrajectory(arm, layout, seed + 100, 0.5);
    for (int step : {1, 2}) {
      PoseGoal goal = GoalFor(arm, LinkPose(arm, layout, other, step));
      if (step == 1) goal.position_weights(1) = 0.0;
      auto term = MakePoseConstraint(*arm.model, layout, arm.tip, goal, step);
      const FdReport r = ExpectLinearizationMatchesFiniteDifferences(*term, x, kKinematicStep,
                                                                     kKinematicTolerance);
      EXPECT_EQ(r.num_pieces, step == 1 ? 5 : 6);
    }
  }
}

TEST(PoseConstraint, MatchesFiniteDifferencesAtRandomDemoArmConfigurations) {
  const Arm& arm = DemoArm();
  TRAJOPT_REQUIRE_ARM(arm);
  CheckPoseConstraintAtRandomConfigurations(arm);
}

// The rotation error log(R_TW R_WL) near an angle of pi, where So3Log changes
// formula (at pi - 1e-3) and the log map's axis is about to flip: both sides
// of the switch, with steps too small to cross it or pi.
TEST(PoseConstraint, MatchesFiniteDifferencesNearARotationErrorOfPi) {
  const Arm& arm = DemoArm();
  TRAJOPT_REQUIRE_ARM(arm);
  const TrajectoryLayout layout = arm.Layout(2);
  std::mt19937 rng(7);
  for (double angle : {M_PI - 0.05, M_PI - 2e-3, M_PI - 5e-4, M_PI - 1e-5}) {
    SCOPED_TRACE(fmt::format("rotation error pi - {:g}", M_PI - angle));
    const Eigen::VectorXd x = RandomTrajectory(arm, layout, 11, 0.5);
    const Eigen::Isometry3d X_WL = LinkPose(arm, layout, x, 1);
    const Eigen::Vector3d axis = RandomUnit(rng);
    // R_TW R_WL = exp(angle axis): the target is the link turned back by it.
    Eigen::Isometry3d X_WT = X_WL;
    X_WT.linear() = X_WL.linear() * Eigen::AngleAxisd(-angle, axis).toRotationMatrix();
    X_WT.translation() += Eigen::Vector3d(0.05, -0.02, 0.03);
    PoseGoal goal = GoalFor(arm, X_WT);
    goal.rotation_weights = Eigen::Vector3d::Ones();  // so the values are the rotation vector
    auto term = MakePoseConstraint(*arm.model, layout, arm.tip, goal, 1);
    std::vector<sco::ConstraintValue> values;
    term->Value(x, &values);
    ASSERT_EQ(values.size(), 6u);
    const Eigen::Vector3d e_r(values[3].value, values[4].value, values[5].value);
    ASSERT_NEAR(e_r.norm(), angle, 1e-9);
    ASSERT_NEAR(e_r.normalized().dot(axis), 1.0, 1e-9);
    // Eq. 31 divides by sin(theta), so the values' rounding grows as
    // eps pi / (pi - theta): 2e-13 at pi - 2e-3, which h = 1e-6 would turn
    // into 2e-7. A step of (pi - theta) / 10, at most 1e-5, keeps the
    // rounding below 2e-8 and the perturbed rotations short of pi.
    const double step = std::min(1e-5, (M_PI - angle) / 10);
    ExpectLinearizationMatchesFiniteDifferences(*term, x, step, kKinematicTolerance);
  }
}

TEST(PoseConstraint, MatchesFiniteDifferencesAtZeroError) {
  const Arm& arm = DemoArm();
  TRAJOPT_REQUIRE_ARM(arm);
  const TrajectoryLayout layout = arm.Layout(2);
  for (unsigned seed : {21u, 22u}) {
    const Eigen::VectorXd x = RandomTrajectory(arm, layout, seed, 0.5);
    auto term = MakePoseConstraint(*arm.model, layout, arm.tip,
                                   GoalFor(arm, LinkPose(arm, layout, x, 1)), 1);
    std::vector<sco::ConstraintValue> values;
    term->Value(x, &values);
    for (const sco::ConstraintValue& v : values) EXPECT_NEAR(v.value, 0.0, 1e-12);
    ExpectLinearizationMatchesFiniteDifferences(*term, x, kKinematicStep, kKinematicTolerance);
  }
}

void CheckOrientationConstraintAtRandomConfigurations(const Arm& arm) {
  const TrajectoryLayout layout = arm.Layout(3);
  OrientationConstraint c;
  c.link = arm.model->links()[arm.tip].name;
  c.axis_L = Eigen::Vector3d(0.3, -0.2, 1.0);  // not unit: the term normalizes
  c.direction_W = Eigen::Vector3d(0.1, 0.2, -1.0);
  c.tolerance_rad = 0.3;
  for (unsigned seed : {31u, 32u, 33u}) {
    SCOPED_TRACE(fmt::format("seed {}", seed));
    auto term = MakeOrientationConstraint(*arm.model, layout, arm.tip, c);
    const FdReport r = ExpectLinearizationMatchesFiniteDifferences(
        *term, RandomTrajectory(arm, layout, seed, 0.5), kKinematicStep, kKinematicTolerance);
    EXPECT_EQ(r.num_pieces, 2);  // every waypoint after the start
  }
}

TEST(OrientationConstraint, MatchesFiniteDifferencesAtRandomDemoArmConfigurations) {
  const Arm& arm = DemoArm();
  TRAJOPT_REQUIRE_ARM(arm);
  CheckOrientationConstraintAtRandomConfigurations(arm);
}

void CheckCartesianVelocityLimitAtRandomConfigurations(const Arm& arm) {
  const TrajectoryLayout layout = arm.Layout(4);
  CartesianVelocityLimit limit{arm.model->links()[arm.tip].name, 0.05};
  for (unsigned seed : {41u, 42u, 43u}) {
    SCOPED_TRACE(fmt::format("seed {}", seed));
    auto term = MakeCartesianVelocityLimit(*arm.model, layout, arm.tip, limit);
    const FdReport r = ExpectLinearizationMatchesFiniteDifferences(
        *term, RandomTrajectory(arm, layout, seed, 0.3), kKinematicStep, kKinematicTolerance);
    EXPECT_EQ(r.num_pieces, 3 * 3 * 2);  // segments x axes x signs
  }
}

TEST(CartesianVelocityLimit, MatchesFiniteDifferencesAtRandomDemoArmConfigurations) {
  const Arm& arm = DemoArm();
  TRAJOPT_REQUIRE_ARM(arm);
  CheckCartesianVelocityLimitAtRandomConfigurations(arm);
}

TEST(KinematicTerms, MatchFiniteDifferencesOnThePanda) {
  TRAJOPT_REQUIRE_SHARED(panda, "robots/panda");
  const Arm& arm = Panda(panda);
  TRAJOPT_REQUIRE_ARM(arm);
  CheckPoseConstraintAtRandomConfigurations(arm);
  CheckOrientationConstraintAtRandomConfigurations(arm);
  CheckCartesianVelocityLimitAtRandomConfigurations(arm);
}

// ---------------------------------------------------------------------------
// Collision terms.
//
// A signed distance is differentiable only where the pair's closest
// features stay the same within +-h, and the collision term's values only
// where no pair enters or leaves d_check within +-h (the checker fails
// otherwise). So every obstacle here is placed against one chosen feature of
// one chosen link geometry (the outer side of a sphere, a corner of a box, a
// hull vertex), at a chosen signed distance `gap`, and the check distance is
// small (d_safe + 5 mm) so that few other pairs are in range; each test
// asserts that the pair it built is among the values, so it cannot pass on
// an empty term.
//
// Step and tolerance. Spheres (a point core plus margin), boxes and convex
// hulls are polytopes to Bullet's double-precision GJK, which stops when its
// upper and lower distance bounds agree to a relative 1e-12, and overlaps
// are re-measured exactly along the obstacle's face normal (narrowphase.cc).
// The values are then exact to ~1e-13 m, so with h = 1e-6 the central
// difference's rounding error is ~1e-7 and its truncation error h^2/6 |f'''|
// (curvature ~ |J|^2 / d, d >= 4 mm) ~1e-9; the worst error measured over
// the passing tests below is 1e-10. The tolerance 1e-6 leaves room for other
// Bullet builds and is still a hundred times below the smallest real error
// met while writing them (1e-4 to 1.2 m/rad, in the skipped tests).
//
// Cylinders are kept out of range on purpose (CylinderPairsInRange): Bullet's
// GJK is not exact on them (DiscreteCollisionTerm.
// MatchesFiniteDifferencesForCylinderLinks has the numbers), and a tolerance
// loose enough for them would hide the errors this file is for.
constexpr double kCollisionStep = 1e-6;
constexpr double kCollisionTolerance = 1e-6;

// A world of obstacles and the optimizer's checker over it for the arm's
// group (neither movable: the checker points at the world).
struct CollisionSetup {
  CollisionSetup(const Arm& arm, CollisionWorld w)
      : world(std::move(w)), checker(arm.collision, &world) {
    checker.SetActiveLinks(collision::LinksMovedBy(*arm.model, arm.group->dofs));
  }
  CollisionWorld world;
  RobotCollisionChecker checker;
};

std::unique_ptr<CollisionSetup> MakeSetup(const Arm& arm,
                                          std::vector<collision::SceneObject> objects) {
  auto world = CollisionWorld::FromScene(collision::Scene{std::move(objects)});
  EXPECT_TRUE(world.ok()) << world.status();
  if (!world.ok()) return nullptr;
  return std::make_unique<CollisionSetup>(arm, std::move(*world));
}

const RobotCollisionModel::Geometry& GeometryOf(const Arm& arm, const std::string& link,
                                                int index) {
  const int l = arm.model->FindLink(link).value_or(-1);
  for (const auto& g : arm.collision->geometries()) {
    if (g.link == l && g.index == index) return g;
  }
  ADD_FAILURE() << "no collision geometry " << link << "#" << index;
  return arm.collision->geometries().front();
}

Eigen::Isometry3d PoseOf(const KinematicsState& state, const RobotCollisionModel::Geometry& g) {
  return state.X_WL(g.link) * g.X_LG;
}

std::string GeometryName(const Arm& arm, int link, int index) {
  return fmt::format("{}#{}", arm.model->links()[link].name, index);
}

bool IsCylinder(const Arm& arm, int link, int index) {
  return std::holds_alternative<Cylinder>(arm.model->links()[link].collision[index].shape);
}

// A cube of side `size` whose face is normal to the unit u and `gap` beyond
// geometry g's support point along u: their signed distance is `gap` (also
// for a shallow overlap: the support point is unique and the face wider
// than the overlap).
collision::SceneObject CubeFacing(std::string id, const RobotCollisionModel::Geometry& g,
                                  const Eigen::Isometry3d& X_WG, const Eigen::Vector3d& u,
                                  double gap, double size, double spin_rad) {
  const Eigen::Vector3d p = collision::SupportPoint(*g.shape, X_WG, u);
  collision::SceneObject box;
  box.id = std::move(id);
  box.shape = Box{Eigen::Vector3d::Constant(size)};
  box.X_WO.linear() = (Eigen::Quaterniond::FromTwoVectors(Eigen::Vector3d::UnitZ(), u) *
                       Eigen::AngleAxisd(spin_rad, Eigen::Vector3d::UnitZ()))
                          .toRotationMatrix();
  box.X_WO.translation() = p + (gap + size / 2) * u;
  return box;
}

// A cube of side `size` with a corner at `corner` and its main diagonal
// along the unit u (pointing away from the corner): from any point
// corner - s u (s > 0) the corner is the cube's closest point.
collision::SceneObject CubeCornerAt(std::string id, const Eigen::Vector3d& corner,
                                    const Eigen::Vector3d& u, double size, double spin_rad) {
  const Eigen::Vector3d diagonal = Eigen::Vector3d::Ones().normalized();
  collision::SceneObject box;
  box.id = std::move(id);
  box.shape = Box{Eigen::Vector3d::Constant(size)};
  box.X_WO.linear() =
      (Eigen::Quaterniond::FromTwoVectors(diagonal, u) * Eigen::AngleAxisd(spin_rad, diagonal))
          .toRotationMatrix();
  box.X_WO.translation() = corner + (std::sqrt(3.0) * size / 2) * u;
  return box;
}

// The collision options of these tests: pairs within d_safe + 5 mm.
CollisionOptions NarrowCollisionOptions(bool continuous, bool self_collision) {
  CollisionOptions options;
  options.continuous = continuous;
  options.self_collision = self_collision;
  options.safety_margin_m = 0.01;
  options.check_distance_m = 0.005;
  return options;
}

std::vector<double> Margins(const Arm& arm, const CollisionOptions& options) {
  return std::vector<double>(arm.model->links().size(), options.safety_margin_m);
}

// The query the collision term makes (collision_term.cc), to list what it sees.
collision::ContactQuery TermQuery(const CollisionOptions& options) {
  collision::ContactQuery query;
  query.check_distance_m = options.safety_margin_m + options.check_distance_m;
  query.self = options.self_collision;
  return query;
}

// Every pair the term sees at x that involves a cylinder, as names: discrete
// contacts at waypoints 1.., or swept contacts of every whole segment.
std::vector<std::string> CylinderPairsInRange(const Arm& arm, const CollisionSetup& setup,
                                              const TrajectoryLayout& layout,
                                              const Eigen::VectorXd& x,
                                              const CollisionOptions& options) {
  RobotCollisionChecker checker(arm.collision, &setup.world);
  checker.SetActiveLinks(collision::LinksMovedBy(*arm.model, arm.group->dofs));
  const collision::ContactQuery query = TermQuery(options);
  std::vector<std::string> found;
  int t = 0;
  auto note = [&](int link, int geometry, int other_link, int other_geometry) {
    if (IsCylinder(arm, link, geometry) ||
        (other_link >= 0 && IsCylinder(arm, other_link, other_geometry))) {
      found.push_back(fmt::format("t{}: ", t) + GeometryName(arm, link, geometry) +
                      (other_link >= 0 ? " - " + GeometryName(arm, other_link, other_geometry)
                                       : std::string(" - obstacle")));
    }
  };
  for (t = 1; t < layout.num_steps(); ++t) {
    const KinematicsState s = StateAt(arm, layout, x, t);
    if (options.continuous) {
      std::vector<collision::SweptContact> contacts;
      checker.SweptContacts(StateAt(arm, layout, x, t - 1), s, query, &contacts);
      for (const auto& c : contacts) note(c.link, c.geometry, c.other_link, c.other_geometry);
    } else {
      std::vector<collision::Contact> contacts;
      checker.DiscreteContacts(s, query, &contacts);
      for (const auto& c : contacts) note(c.link, c.geometry, c.other_link, c.other_geometry);
    }
  }
  return found;
}

std::vector<sco::ConstraintValue> ValuesAt(sco::ConstraintTerm& term, const Eigen::VectorXd& x) {
  std::vector<sco::ConstraintValue> values;
  term.Value(x, &values);
  return values;
}

std::unique_ptr<sco::ConstraintTerm> CollisionTerm(const Arm& arm, const TrajectoryLayout& layout,
                                                   CollisionSetup& setup,
                                                   const CollisionOptions& options,
                                                   double max_substep) {
  return MakeCollisionConstraint(*arm.model, layout, &setup.checker, options, Margins(arm, options),
                                 max_substep);
}

constexpr double kNoSubsteps = std::numeric_limits<double>::infinity();

// The outer side of the sphere at a joint between two links (away from
// both): the bisector of the two links' directions, reversed.
Eigen::Vector3d OuterSide(const KinematicsState& s, int link_before, int link_after) {
  return (s.X_WL(link_before).linear().col(2) - s.X_WL(link_after).linear().col(2)).normalized();
}

// A random demo-arm trajectory of 3 or 4 waypoints that points the arm in
// directions 2 rad apart (joint_1) with the elbow off the base axis
// (joint_2), so that an obstacle placed beside one waypoint's arm is far
// from the others'; waypoint 1 has the wrist (joint_6) and waypoint 2 the
// elbow (joint_4) bent far, so that the sphere at that joint has an outer
// side with no cylinder near it, and waypoint 3 has both nearly straight,
// so that nothing is near the tool's fingers.
Eigen::VectorXd BentTrajectory(const Arm& arm, const TrajectoryLayout& layout, unsigned seed) {
  Eigen::VectorXd x = RandomTrajectory(arm, layout, seed, 0.5);
  std::mt19937 rng(seed + 1000);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  auto sign = [&] { return unit(rng) < 0.5 ? -1.0 : 1.0; };
  const double heading = 1.6 * unit(rng) - 0.8;
  const double headings[] = {heading, heading + 2.0, heading - 2.0};
  for (int t = 1; t < layout.num_steps(); ++t) {
    x(layout.var(t, 0)) = headings[t - 1];
    x(layout.var(t, 1)) = sign() * (0.5 + 0.6 * unit(rng));
  }
  x(layout.var(1, 5)) = sign() * (1.6 + 0.3 * unit(rng));
  x(layout.var(2, 3)) = sign() * (1.9 + 0.3 * unit(rng));
  if (layout.num_steps() > 3) {
    x(layout.var(3, 3)) = sign() * (0.3 + 0.3 * unit(rng));
    x(layout.var(3, 5)) = sign() * (0.2 + 0.3 * unit(rng));
  }
  return x;
}

size_t CountValuesNear(const std::vector<sco::ConstraintValue>& values, double v,
                       double tolerance) {
  return std::count_if(values.begin(), values.end(), [&](const sco::ConstraintValue& c) {
    return std::abs(c.value - v) <= tolerance;
  });
}

// The obstacles of the discrete demo-arm tests, each `gap` from one
// geometry of one waypoint of a BentTrajectory: the outer sides of the wrist
// sphere (waypoint 1) and the elbow sphere (waypoint 2) when `spheres`, the
// outer top corner of a finger of the tool (waypoint 3) when `finger`.
std::vector<collision::SceneObject> DiscreteObstacles(const Arm& arm,
                                                      const TrajectoryLayout& layout,
                                                      const Eigen::VectorXd& x, double gap,
                                                      bool spheres, bool finger) {
  const auto& wrist = GeometryOf(arm, "link_6", 0);
  const auto& elbow = GeometryOf(arm, "link_4", 0);
  const auto& tool = GeometryOf(arm, "tool", 1);
  const int link_3 = *arm.model->FindLink("link_3"), link_5 = *arm.model->FindLink("link_5");
  std::vector<collision::SceneObject> objects;
  if (spheres) {
    const KinematicsState s1 = StateAt(arm, layout, x, 1), s2 = StateAt(arm, layout, x, 2);
    objects.push_back(CubeFacing("wrist", wrist, PoseOf(s1, wrist),
                                 OuterSide(s1, link_5, wrist.link), gap, 0.02, 0.1));
    objects.push_back(CubeFacing("elbow", elbow, PoseOf(s2, elbow),
                                 OuterSide(s2, link_3, elbow.link), gap, 0.02, 0.7));
  }
  if (finger) {
    const KinematicsState s3 = StateAt(arm, layout, x, 3);
    const Eigen::Vector3d u =
        (s3.X_WL(tool.link).linear() * Eigen::Vector3d(0.2, 1.0, 0.3)).normalized();
    objects.push_back(CubeFacing("finger", tool, PoseOf(s3, tool), u, gap, 0.02, 1.3));
  }
  return objects;
}

TEST(DiscreteCollisionTerm, MatchesFiniteDifferencesNearInsideTheMarginAndOverlapping) {
  const Arm& arm = DemoArm();
  TRAJOPT_REQUIRE_ARM(arm);
  const TrajectoryLayout layout = arm.Layout(4);
  const CollisionOptions options = NarrowCollisionOptions(/*continuous=*/false, /*self=*/false);
  for (unsigned seed : {51u, 52u, 53u, 54u}) {
    const Eigen::VectorXd x = BentTrajectory(arm, layout, seed);
    // Beyond d_safe (a negative violation, still linearized), inside it,
    // overlapping (sphere: GJK on its centre; finger box: EPA, re-measured).
    for (double gap : {0.012, 0.004, -0.004}) {
      SCOPED_TRACE(fmt::format("seed {}, gap {}", seed, gap));
      auto setup = MakeSetup(arm, DiscreteObstacles(arm, layout, x, gap, true, true));
      ASSERT_NE(setup, nullptr);
      ASSERT_EQ(CylinderPairsInRange(arm, *setup, layout, x, options), std::vector<std::string>{});
      auto term = CollisionTerm(arm, layout, *setup, options, kNoSubsteps);
      // Exactly the three pairs built, each with violation d_safe - gap.
      const std::vector<sco::ConstraintValue> values = ValuesAt(*term, x);
      EXPECT_EQ(values.size(), 3u);
      EXPECT_EQ(CountValuesNear(values, options.safety_margin_m - gap, 1e-9), 3u);
      const FdReport r = ExpectLinearizationMatchesFiniteDifferences(
          *term, x, kCollisionStep, kCollisionTolerance, AllButStart(layout));
      EXPECT_EQ(r.num_pieces, 3);
    }
  }
}

TEST(DiscreteCollisionTerm, MatchesFiniteDifferencesWhenASphereTouches) {
  const Arm& arm = DemoArm();
  TRAJOPT_REQUIRE_ARM(arm);
  const TrajectoryLayout layout = arm.Layout(4);
  const CollisionOptions options = NarrowCollisionOptions(/*continuous=*/false, /*self=*/false);
  for (unsigned seed : {51u, 52u}) {
    SCOPED_TRACE(fmt::format("seed {}", seed));
    const Eigen::VectorXd x = BentTrajectory(arm, layout, seed);
    auto setup = MakeSetup(arm, DiscreteObstacles(arm, layout, x, 0.0, true, false));
    ASSERT_NE(setup, nullptr);
    ASSERT_EQ(CylinderPairsInRange(arm, *setup, layout, x, options), std::vector<std::string>{});
    auto term = CollisionTerm(arm, layout, *setup, options, kNoSubsteps);
    EXPECT_EQ(CountValuesNear(ValuesAt(*term, x), options.safety_margin_m, 1e-9), 2u);
    const FdReport r = ExpectLinearizationMatchesFiniteDifferences(
        *term, x, kCollisionStep, kCollisionTolerance, AllButStart(layout));
    EXPECT_EQ(r.num_pieces, 2);
  }
}

TEST(DiscreteCollisionTerm, MatchesFiniteDifferencesWhenABoxTouches) {
  // The finger box's corner touching a cube face (sd = 0), where Bullet's
  // GJK alone returned a normal 1.48 rad off the face's (and 0.375 rad off
  // at sd = 8e-7 m): SignedDistance re-measures that band (narrowphase.cc,
  // kTouchBandM). Spheres never had the problem (their GJK core is a point
  // a radius away): MatchesFiniteDifferencesWhenASphereTouches.
  const Arm& arm = DemoArm();
  TRAJOPT_REQUIRE_ARM(arm);
  const TrajectoryLayout layout = arm.Layout(4);
  const CollisionOptions options = NarrowCollisionOptions(/*continuous=*/false, /*self=*/false);
  for (unsigned seed : {51u, 52u, 53u, 54u}) {
    SCOPED_TRACE(fmt::format("seed {}", seed));
    const Eigen::VectorXd x = BentTrajectory(arm, layout, seed);
    auto setup = MakeSetup(arm, DiscreteObstacles(arm, layout, x, 0.0, false, true));
    ASSERT_NE(setup, nullptr);
    ASSERT_EQ(CylinderPairsInRange(arm, *setup, layout, x, options), std::vector<std::string>{});
    auto term = CollisionTerm(arm, layout, *setup, options, kNoSubsteps);
    const FdReport r = ExpectLinearizationMatchesFiniteDifferences(
        *term, x, kCollisionStep, kCollisionTolerance, AllButStart(layout));
    EXPECT_EQ(r.num_pieces, 1);
  }
}

TEST(DiscreteCollisionTerm, MatchesFiniteDifferencesForCylinderLinks) {
  // BUG (engine/collision/narrowphase.cc, SignedDistance on btCylinderShape):
  // Bullet's GJK does not converge on cylinders, and the distances it
  // returns as exact are not. Measured on the demo arm: link_6's cylinder
  // 2.5 cm from a box is reported at 25.2470 mm where the best separating
  // plane (a lower bound, and the distance) gives 25.2374 mm (9.6 um too
  // far), and one microradian away at 25.2714 mm (the value jumps by 24 um);
  // its normal is off by up to 7e-3 rad; and the self distance of link_5 and
  // link_7 changes at -3.5e-4 m/rad under joint_1, which moves both rigidly.
  // The term's linearization then misses its finite differences by 1e-4 to
  // 6e-2 m/rad: below, the bent-wrist self pairs (link_5 with link_7 and
  // the tool) d value[0] / d x[7] -3.5e-4 vs 0, and link_3's rim facing a
  // box at 12 mm d value[2] / d x[10] 0.0619 vs 0.0000 (unchanged by the
  // touching-band re-measurement). The cause, measured on 20 random tilted
  // cylinders (r 4 cm) 2.5 cm from a box face: GJK's tetrahedron test in
  // btVoronoiSimplexSolver calls a tetrahedron degenerate below an absolute
  // 6 x volume of 1e-8 m^3 (CATCH_DEGENERATE_TETRAHEDRON), and the nearly
  // flat millimetre simplices a curved rim converges through fall below it:
  // 12 of the 20 queries stopped there (m_degenerateSimplex 3), with
  // distances up to 3.6e-9 m off; a cylinder's own support mapping is exact.
  // A fix needs a GJK whose termination is relative (Bullet's simplex
  // solver is not replaceable: btSimplexSolverInterface is a #define of it).
  // Every other test here keeps cylinders out of range for this reason
  // (CylinderPairsInRange).
  TRAJOPT_SKIP_KNOWN_BUG(
      "BUG: Bullet GJK distances and normals on cylinders are inexact "
      "(narrowphase.cc SignedDistance)");
  const Arm& arm = DemoArm();
  TRAJOPT_REQUIRE_ARM(arm);
  const TrajectoryLayout layout = arm.Layout(3);
  {
    SCOPED_TRACE("a bent wrist's self pairs: link_5 with link_7 and the tool");
    CollisionOptions options = NarrowCollisionOptions(/*continuous=*/false, /*self=*/true);
    options.check_distance_m = 0.05;
    auto setup = MakeSetup(arm, {});
    ASSERT_NE(setup, nullptr);
    Eigen::VectorXd x = RandomTrajectory(arm, layout, 2, 0.3);
    x(layout.var(1, 5)) = 1.9;
    x(layout.var(2, 5)) = -1.85;
    auto term = CollisionTerm(arm, layout, *setup, options, kNoSubsteps);
    const FdReport r = ExpectLinearizationMatchesFiniteDifferences(
        *term, x, kCollisionStep, kCollisionTolerance, AllButStart(layout));
    EXPECT_GE(r.num_pieces, 2);
  }
  {
    SCOPED_TRACE("the upper arm's (link_3) upper rim facing a box");
    const CollisionOptions options = NarrowCollisionOptions(/*continuous=*/false, /*self=*/false);
    const auto& upper = GeometryOf(arm, "link_3", 0);
    const Eigen::VectorXd x = BentTrajectory(arm, layout, 51);
    const KinematicsState s1 = StateAt(arm, layout, x, 1);
    const Eigen::Matrix3d R = s1.X_WL(upper.link).linear();
    const Eigen::Vector3d u = (R.col(0) + 0.4 * R.col(2)).normalized();
    for (double gap : {0.012, 0.004}) {
      SCOPED_TRACE(fmt::format("gap {}", gap));
      auto setup =
          MakeSetup(arm, {CubeFacing("upper", upper, PoseOf(s1, upper), u, gap, 0.02, 0.3)});
      ASSERT_NE(setup, nullptr);
      auto term = CollisionTerm(arm, layout, *setup, options, kNoSubsteps);
      const FdReport r = ExpectLinearizationMatchesFiniteDifferences(
          *term, x, kCollisionStep, kCollisionTolerance, AllButStart(layout));
      EXPECT_GE(r.num_pieces, 1);
    }
  }
}

// The Panda's links are the convex hulls of its meshes (polytopes, exact for
// GJK): an obstacle facing a hull vertex of a random link at waypoints 1 and
// 2; its self pairs (discrete mode); and its self pairs at the waypoints in
// continuous mode (CollisionOptions::swept_self_collision off, the default).
TEST(DiscreteCollisionTerm, MatchesFiniteDifferencesOnThePanda) {
  TRAJOPT_REQUIRE_SHARED(panda, "robots/panda");
  const Arm& arm = Panda(panda);
  TRAJOPT_REQUIRE_ARM(arm);
  const TrajectoryLayout layout = arm.Layout(3);
  const std::vector<int> moving = collision::LinksMovedBy(*arm.model, arm.group->dofs);
  std::vector<const RobotCollisionModel::Geometry*> candidates;
  for (const auto& g : arm.collision->geometries()) {
    if (std::find(moving.begin(), moving.end(), g.link) != moving.end()) candidates.push_back(&g);
  }
  ASSERT_FALSE(candidates.empty());
  constexpr double kGaps[] = {0.004, -0.003};  // at waypoints 1 and 2
  for (unsigned seed : {71u, 72u, 73u, 74u}) {
    const Eigen::VectorXd x = RandomTrajectory(arm, layout, seed, 0.5);
    std::mt19937 rng(seed);
    std::vector<collision::SceneObject> objects;
    for (int t = 1; t < 3; ++t) {
      const KinematicsState s = StateAt(arm, layout, x, t);
      const auto& g = *candidates[rng() % candidates.size()];
      objects.push_back(CubeFacing(fmt::format("box{}", t), g, PoseOf(s, g), RandomUnit(rng),
                                   kGaps[t - 1], 0.02, 0.5));
    }
    auto setup = MakeSetup(arm, objects);
    auto empty = MakeSetup(arm, {});
    ASSERT_NE(setup, nullptr);
    ASSERT_NE(empty, nullptr);
    int world_pieces = 0;
    for (bool self : {false, true}) {
      SCOPED_TRACE(fmt::format("seed {}, discrete, self pairs {}", seed, self));
      CollisionOptions options = NarrowCollisionOptions(/*continuous=*/false, self);
      // Pairs within d_safe + 3 cm, so that self pairs are in range: every
      // Panda geometry is a hull, exact for GJK, so more pairs are harmless.
      options.check_distance_m = 0.03;
      auto term = CollisionTerm(arm, layout, *setup, options, kNoSubsteps);
      const std::vector<sco::ConstraintValue> values = ValuesAt(*term, x);
      for (double gap : kGaps) {
        EXPECT_EQ(CountValuesNear(values, options.safety_margin_m - gap, 1e-9), 1u) << gap;
      }
      const FdReport r = ExpectLinearizationMatchesFiniteDifferences(
          *term, x, kCollisionStep, kCollisionTolerance, AllButStart(layout));
      if (self) {
        EXPECT_GT(r.num_pieces, world_pieces) << "no self pair in range";
      } else {
        world_pieces = r.num_pieces;
      }
    }
    SCOPED_TRACE(fmt::format("seed {}, continuous, self pairs at the waypoints", seed));
    CollisionOptions options = NarrowCollisionOptions(/*continuous=*/true, /*self=*/true);
    options.check_distance_m = 0.03;
    auto term = CollisionTerm(arm, layout, *empty, options, kNoSubsteps);
    const FdReport r = ExpectLinearizationMatchesFiniteDifferences(
        *term, x, kCollisionStep, kCollisionTolerance, AllButStart(layout));
    EXPECT_GT(r.num_pieces, 0);
  }
}

// ---------------------------------------------------------------------------
// Swept collision.

// The collision term in continuous mode, with the swept contacts its values
// come from, for the tests to see where their witnesses are (the alpha split
// of Eq. 26). It re-runs the term's swept queries on its own checker, in the
// term's order (segments, sub-segments, pairs; world pairs only), and checks
// that every value and piece constant is exactly d_safe + d_arc - sd of the
// contact it pairs it with, so it cannot drift out of step with the term
// unnoticed.
class SweptTermWithContacts final : public sco::ConstraintTerm {
 public:
  // One swept contact and the sub-segment [f0, f1] of segment t it is for.
  struct Sample {
    int t = 0;
    double f0 = 0, f1 = 1;
    collision::SweptContact contact;
  };

  SweptTermWithContacts(const Arm& arm, const TrajectoryLayout& layout, CollisionSetup& setup,
                        const CollisionOptions& options, double max_substep)
      : term_(CollisionTerm(arm, layout, setup, options, max_substep)),
        arm_(arm),
        layout_(layout),
        checker_(arm.collision, &setup.world),
        query_(TermQuery(options)),
        margin_(options.safety_margin_m),
        max_substep_(max_substep) {
    EXPECT_TRUE(options.continuous && !options.self_collision);
    checker_.SetActiveLinks(collision::LinksMovedBy(*arm.model, arm.group->dofs));
  }

  const std::string& name() const override { return term_->name(); }
  sco::ConstraintType type() const override { return term_->type(); }
  void Value(const Eigen::VectorXd& x, std::vector<sco::ConstraintValue>* values) override {
    const size_t first = values->size();
    term_->Value(x, values);
    Query(x);
    if (!InStep(values->size() - first)) return;
    for (size_t k = 0; k < samples_.size(); ++k) {
      ExpectValueOf((*values)[first + k].value, samples_[k].contact);
    }
  }
  void Convexify(const Eigen::VectorXd& x, std::vector<sco::ConstraintPiece>* pieces) override {
    const size_t first = pieces->size();
    term_->Convexify(x, pieces);
    Query(x);
    if (!InStep(pieces->size() - first)) return;
    for (size_t k = 0; k < samples_.size(); ++k) {
      ExpectValueOf((*pieces)[first + k].expr.constant, samples_[k].contact);
    }
  }

  // The contacts at the last x.
  const std::vector<Sample>& samples() const { return samples_; }

 private:
  // collision_term.cc QuerySwept, sub-segments included.
  void Query(const Eigen::VectorXd& x) {
    samples_.clear();
    inner_.clear();
    std::vector<KinematicsState> states;
    for (int t = 0; t < layout_.num_steps(); ++t) states.push_back(StateAt(arm_, layout_, x, t));
    const int K = layout_.num_group_dofs();
    std::vector<collision::SweptContact> contacts;
    for (int t = 0; t + 1 < layout_.num_steps(); ++t) {
      double max_step = 0;
      for (int k = 0; k < K; ++k) {
        max_step = std::max(max_step, std::abs(x(layout_.var(t + 1, k)) - x(layout_.var(t, k))));
      }
      const int pieces = std::isfinite(max_substep_)
                             ? std::max(1, static_cast<int>(std::ceil(max_step / max_substep_)))
                             : 1;
      const KinematicsState* from = &states[t];
      double f0 = 0;
      for (int p = 1; p <= pieces; ++p) {
        const double f1 = static_cast<double>(p) / pieces;
        const KinematicsState* to = &states[t + 1];
        if (p < pieces) {
          Eigen::VectorXd q = states[t].q();
          for (int k = 0; k < K; ++k) {
            const double a = x(layout_.var(t, k)), b = x(layout_.var(t + 1, k));
            q(layout_.group_dofs()[k]) = a + f1 * (b - a);
          }
          inner_.emplace_back(*arm_.model);
          ForwardKinematics(*arm_.model, q, &inner_.back());
          to = &inner_.back();
        }
        checker_.SweptContacts(*from, *to, query_, &contacts);
        for (const auto& c : contacts) samples_.push_back({t, f0, f1, c});
        from = to;
        f0 = f1;
      }
    }
  }

  bool InStep(size_t num_values) const {
    EXPECT_EQ(num_values, samples_.size()) << "the mirror of the swept queries is out of step";
    return num_values == samples_.size();
  }
  void ExpectValueOf(double value, const collision::SweptContact& c) const {
    EXPECT_NEAR(value, margin_ + c.arc_correction_m - c.distance_m, 1e-12)
        << "the mirror of the swept queries is out of step at "
        << GeometryName(arm_, c.link, c.geometry);
  }

  std::unique_ptr<sco::ConstraintTerm> term_;
  const Arm& arm_;
  const TrajectoryLayout& layout_;
  RobotCollisionChecker checker_;
  collision::ContactQuery query_;
  double margin_;
  double max_substep_;
  std::vector<Sample> samples_;
  std::deque<KinematicsState> inner_;  // stable addresses as it grows
};

// A demo-arm trajectory of 3 waypoints in which the elbow (joint_4 bent
// far, as in BentTrajectory) swings sideways about the base between
// waypoints 1 and 2 (joint_1 moves 0.25-0.3 rad, the others up to 0.05),
// coming from the opposite side between waypoints 0 and 1.
Eigen::VectorXd SwingTrajectory(const TrajectoryLayout& layout, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  auto sign = [&] { return unit(rng) < 0.5 ? -1.0 : 1.0; };
  Eigen::VectorXd q1(7), step(7);
  q1 << 1.6 * unit(rng) - 0.8, sign() * (0.5 + 0.6 * unit(rng)), 0.6 * unit(rng) - 0.3,
      sign() * (1.9 + 0.3 * unit(rng)), unit(rng) - 0.5, unit(rng) - 0.5, unit(rng) - 0.5;
  for (int k = 0; k < 7; ++k) step(k) = k == 0 ? 0.25 + 0.05 * unit(rng) : 0.1 * unit(rng) - 0.05;
  Eigen::MatrixXd m(3, 7);
  m.row(0) = (q1 - step).transpose();
  m.row(1) = q1.transpose();
  m.row(2) = (q1 + step).transpose();
  return layout.FromMatrix(m);
}

// A cube whose corner is `gap` from the elbow sphere's swept hull between
// waypoints 1 and 2, beside the point at fraction `s` of its centres' path:
// the hull's closest point is then s of the way from the sphere's support
// point at waypoint 1 to the one at waypoint 2 (alpha = 1 - s).
collision::SceneObject CornerBesideTheElbowSweep(const Arm& arm, const TrajectoryLayout& layout,
                                                 const Eigen::VectorXd& x, double s, double gap) {
  const auto& elbow = GeometryOf(arm, "link_4", 0);
  const double r = std::get<Sphere>(arm.model->links()[elbow.link].collision[0].shape).radius_m;
  const KinematicsState s1 = StateAt(arm, layout, x, 1), s2 = StateAt(arm, layout, x, 2);
  const Eigen::Vector3d c1 = PoseOf(s1, elbow).translation(), c2 = PoseOf(s2, elbow).translation();
  const Eigen::Vector3d e = (c2 - c1).normalized();
  // The outer side of the bent elbow, made normal to the sweep.
  const Eigen::Vector3d outer = OuterSide(s1, *arm.model->FindLink("link_3"), elbow.link);
  const Eigen::Vector3d u = (outer - outer.dot(e) * e).normalized();
  return CubeCornerAt("corner", c1 + s * (c2 - c1) + (r + gap) * u, u, 0.02, 0.4);
}

TEST(SweptCollisionTerm, SignedDistancePartMatchesFiniteDifferencesWithInteriorAlpha) {
  const Arm& arm = DemoArm();
  TRAJOPT_REQUIRE_ARM(arm);
  const TrajectoryLayout layout = arm.Layout(3);
  const CollisionOptions options = NarrowCollisionOptions(/*continuous=*/true, /*self=*/false);
  const int elbow = *arm.model->FindLink("link_4");
  for (unsigned seed : {61u, 62u, 63u}) {
    const Eigen::VectorXd x = SwingTrajectory(layout, seed);
    for (double gap : {0.012, 0.004, -0.004}) {
      SCOPED_TRACE(fmt::format("seed {}, gap {}", seed, gap));
      auto setup = MakeSetup(arm, {CornerBesideTheElbowSweep(arm, layout, x, 0.4, gap)});
      ASSERT_NE(setup, nullptr);
      ASSERT_EQ(CylinderPairsInRange(arm, *setup, layout, x, options), std::vector<std::string>{});
      SweptTermWithContacts term(arm, layout, *setup, options, kNoSubsteps);
      const FdReport r = ExpectLinearizationMatchesFiniteDifferences(
          term, x, kCollisionStep, kCollisionTolerance, AllButStart(layout));
      EXPECT_GE(r.num_pieces, 1);
      // The contact built: the elbow's sweep from waypoint 1 to 2, at the
      // corner's distance, its witness split 0.6 / 0.4 between the two
      // waypoints' support points. (Within 4 mm the sphere's end at
      // waypoint 1 also reaches the corner in segment 0, with alpha 0.)
      ValuesAt(term, x);
      const auto& samples = term.samples();
      EXPECT_TRUE(std::any_of(samples.begin(), samples.end(), [&](const auto& sample) {
        const collision::SweptContact& c = sample.contact;
        return sample.t == 1 && c.link == elbow && c.geometry == 0 &&
               std::abs(c.distance_m - gap) < 1e-9 && std::abs(c.a.world.alpha - 0.6) < 0.01;
      }));
    }
  }
}

TEST(SweptCollisionTerm, SubSegmentsSplitTheGradientBetweenTheWaypoints) {
  const Arm& arm = DemoArm();
  TRAJOPT_REQUIRE_ARM(arm);
  const TrajectoryLayout layout = arm.Layout(3);
  const CollisionOptions options = NarrowCollisionOptions(/*continuous=*/true, /*self=*/false);
  const int elbow = *arm.model->FindLink("link_4");
  // Segments of 0.25-0.3 rad in sub-segments of at most 0.07 rad: four or
  // five, the corner beside an inner one (at 0.45), whose two end states are
  // both interpolated, their gradients split (1 - f, f) between the waypoints.
  constexpr double kSubstep = 0.07;
  for (unsigned seed : {61u, 62u}) {
    const Eigen::VectorXd x = SwingTrajectory(layout, seed);
    for (double gap : {0.004, -0.004}) {
      SCOPED_TRACE(fmt::format("seed {}, gap {}", seed, gap));
      auto setup = MakeSetup(arm, {CornerBesideTheElbowSweep(arm, layout, x, 0.45, gap)});
      ASSERT_NE(setup, nullptr);
      ASSERT_EQ(CylinderPairsInRange(arm, *setup, layout, x, options), std::vector<std::string>{});
      SweptTermWithContacts term(arm, layout, *setup, options, kSubstep);
      ExpectLinearizationMatchesFiniteDifferences(term, x, kCollisionStep, kCollisionTolerance,
                                                  AllButStart(layout));
      ValuesAt(term, x);
      const auto& samples = term.samples();
      EXPECT_TRUE(std::any_of(samples.begin(), samples.end(), [&](const auto& sample) {
        return sample.t == 1 && sample.f0 > 0 && sample.f1 < 1 && sample.contact.link == elbow;
      }));
    }
  }
}

TEST(SweptCollisionTerm, ArcCorrectionIsLinearizedToo) {
  // A swept contact's value is d_safe + d_arc - sd, with d_arc = r phi^2 / 8
  // (Eq. 27) a function of the two waypoints, so its piece carries the
  // gradient of d_arc, r phi / 4 d phi / dq, beside that of sd. Here (seed
  // 61, gap 4 mm: the elbow sphere, r = 0.065 m, turns phi = 0.33 rad per
  // segment, d_arc = 0.90 mm) that gradient is up to 5.4e-3 m/rad, which the
  // tolerance would see if it were missing.
  const Arm& arm = DemoArm();
  TRAJOPT_REQUIRE_ARM(arm);
  const TrajectoryLayout layout = arm.Layout(3);
  const CollisionOptions options = NarrowCollisionOptions(/*continuous=*/true, /*self=*/false);
  const Eigen::VectorXd x = SwingTrajectory(layout, 61);
  auto setup = MakeSetup(arm, {CornerBesideTheElbowSweep(arm, layout, x, 0.4, 0.004)});
  ASSERT_NE(setup, nullptr);
  ASSERT_EQ(CylinderPairsInRange(arm, *setup, layout, x, options), std::vector<std::string>{});
  auto term = CollisionTerm(arm, layout, *setup, options, kNoSubsteps);
  const FdReport r = ExpectLinearizationMatchesFiniteDifferences(
      *term, x, kCollisionStep, kCollisionTolerance, AllButStart(layout));
  EXPECT_GE(r.num_pieces, 1);
}

TEST(SweptCollisionTerm, AFaceContactPutsItsGradientOnTheWaypointOfTheFace) {
  // Eq. 23's alpha = |p1 - p| / (|p0 - p| + |p1 - p|), from the supporting
  // points p0, p1 of the two poses along the normal, is the witness's split
  // only when those points are unique. When the link meets the obstacle with
  // a face (a box, any facet of a mesh hull) the support is the whole face,
  // of which Bullet returns one vertex, so the split comes from GJK's
  // simplex instead (narrowphase.h, SweptWitness). Here the tool's end face
  // is 4 mm from a cube's corner at waypoint 1 and retreats towards both
  // neighbours, so sd depends on waypoint 1 alone: alpha is 0 for segment
  // 0 -> 1 and 1 for 1 -> 2, and the gradient is that of the face's point
  // facing the corner. (Eq. 23 gave alphas 0.29 / 0.71 for seed 81 and
  // 0.78 / 0.22 for seed 82, and errors up to 0.54 m/rad.)
  const Arm& arm = DemoArm();
  TRAJOPT_REQUIRE_ARM(arm);
  const TrajectoryLayout layout = arm.Layout(3);
  const CollisionOptions options = NarrowCollisionOptions(/*continuous=*/true, /*self=*/false);
  const auto& tool = GeometryOf(arm, "tool", 0);
  const TrajectoryLayout single = arm.Layout(1);
  // The centre and outward normal of the tool base's -y end face.
  auto end_face = [&](const Eigen::VectorXd& q, Eigen::Vector3d* n) {
    const Eigen::Isometry3d X_WG = PoseOf(StateAt(arm, single, q, 0), tool);
    *n = -X_WG.linear().col(1);
    return Eigen::Vector3d(X_WG * Eigen::Vector3d(0, -0.07, 0));
  };
  for (unsigned seed : {81u, 82u}) {
    SCOPED_TRACE(fmt::format("seed {}", seed));
    std::mt19937 rng(seed);
    std::uniform_real_distribution<double> unit(0.0, 1.0);
    Eigen::VectorXd q1(7), step(7);
    q1 << 1.6 * unit(rng) - 0.8, 0.5 + 0.6 * unit(rng), 0.6 * unit(rng) - 0.3,
        0.3 + 0.3 * unit(rng), unit(rng) - 0.5, 0.2 + 0.3 * unit(rng), unit(rng) - 0.5;
    for (int k = 0; k < 7; ++k) step(k) = 0.1 * unit(rng) - 0.05;
    Eigen::Vector3d n1, n2;
    const Eigen::Vector3d p1 = end_face(q1, &n1), p2 = end_face(q1 + step, &n2);
    if (n1.dot(p2 - p1) > 0) step = -step;  // the face retreats from the corner
    Eigen::MatrixXd m(3, 7);
    m.row(0) = (q1 + step).transpose();
    m.row(1) = q1.transpose();
    m.row(2) = (q1 + step).transpose();
    const Eigen::VectorXd x = layout.FromMatrix(m);
    auto setup = MakeSetup(arm, {CubeCornerAt("corner", p1 + 0.004 * n1, n1, 0.02, 0.3)});
    ASSERT_NE(setup, nullptr);
    ASSERT_EQ(CylinderPairsInRange(arm, *setup, layout, x, options), std::vector<std::string>{});
    SweptTermWithContacts term(arm, layout, *setup, options, kNoSubsteps);
    const FdReport r = ExpectLinearizationMatchesFiniteDifferences(
        term, x, kCollisionStep, kCollisionTolerance, AllButStart(layout));
    EXPECT_EQ(r.num_pieces, 2);
    ValuesAt(term, x);
    for (const auto& sample : term.samples()) {
      EXPECT_NEAR(sample.contact.a.world.alpha, sample.t == 0 ? 0.0 : 1.0, 1e-9)
          << "segment " << sample.t;
    }
  }
}

}  // namespace
}  // namespace trajopt::planning
