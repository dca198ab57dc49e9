#pragma once
// The abstract problem the SCO engine (optimizer.h) solves:
//
//   minimize    0.5 x'Px + q'x  +  sum_k cost_k(x)
//   subject to  linear constraints a'x + b = 0 / <= 0,  lower <= x <= upper,
//               nonlinear constraints h_j(x) = 0,  g_j(x) <= 0
//
// Quadratic cost, linear constraints and bounds are exact in every QP
// subproblem. Nonlinear cost and constraint terms are convexified at the
// current iterate into affine pieces; constraint terms enter as l1 penalties
// mu * c_j |h_j|, mu * c_j |g_j|+ (paper Sec. III, slack variables of Eq. 3-4).
// This layer knows nothing about robots.
//
// Call order the optimizer guarantees for every term (so a term may cache
// expensive queries, e.g. collision results, between Value and Convexify):
//   - Convexify(x) is always immediately preceded by Value(x) at the very same
//     x (bit-identical), with no other call to that term in between.
//   - Value(x) is also called at trial points that may be rejected.
//   - Calls come from one thread; Optimize uses a Problem from one thread at a
//     time. Terms may own mutable per-worker workspaces (methods are non-const).

#include <functional>
#include <memory>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <Eigen/SparseCore>

#include "engine/common/status.h"

namespace trajopt::sco {

// A sparse affine function  constant + sum_i coefficients[i] * v[indices[i]].
// Indices are variable indices of the Problem; repeats are summed.
struct AffExpr {
  double constant = 0.0;
  std::vector<int> indices;
  std::vector<double> coefficients;

  AffExpr() = default;
  explicit AffExpr(double c) : constant(c) {}
  void AddTerm(int index, double coefficient) {
    indices.push_back(index);
    coefficients.push_back(coefficient);
  }
  // The value at v (v indexed by variable index).
  double Value(const Eigen::VectorXd& v) const;
};

// How an affine piece e enters a convexified cost, with coefficient c >= 0
// (kLinear may have any sign):
enum class PieceKind {
  kLinear,   // c * e            (first-order model of a smooth cost)
  kAbs,      // c * |e|          (two slacks, Eq. 4)
  kHinge,    // c * max(e, 0)    (one slack, Eq. 3)
  kSquared,  // c * e^2          (exact in the QP objective)
};
const char* ToString(PieceKind kind);

// One piece of a convexified cost. `expr` is affine in the STEP delta, where
// the next iterate is x (+) delta (x + delta for Euclidean variables): at
// delta = 0 it is the term's linearization point, e.g. for |g(x)|+ at x0 the
// piece is {c, g(x0) + J(x0) delta, kHinge}.
struct CostPiece {
  double coefficient = 1.0;
  AffExpr expr;
  PieceKind kind = PieceKind::kLinear;
};

// A nonlinear cost. The number of pieces may change at every convexification.
class CostTerm {
 public:
  virtual ~CostTerm() = default;
  // Used in results and messages, e.g. "collision_cost".
  virtual const std::string& name() const = 0;
  // The exact cost at x (enters the merit).
  virtual double Value(const Eigen::VectorXd& x) = 0;
  // Appends the convex model at x to `pieces` (cleared by the caller). The
  // model at delta = 0 should equal Value(x).
  virtual void Convexify(const Eigen::VectorXd& x, std::vector<CostPiece>* pieces) = 0;
};

enum class ConstraintType {
  kEquality,    // h(x) = 0, penalized as |h|
  kInequality,  // g(x) <= 0, penalized as |g|+
};

// One scalar constraint function value with its penalty coefficient: the
// merit adds mu * coefficient * |value| (equality) or |value|+ (inequality).
struct ConstraintValue {
  double coefficient = 1.0;
  double value = 0.0;
};

// One linearized scalar constraint: coefficient and an affine expression in
// the step delta (see CostPiece), e.g. {c, g(x0) + J(x0) delta}.
struct ConstraintPiece {
  double coefficient = 1.0;
  AffExpr expr;
};

// A nonlinear constraint term: a set of scalar functions of one type whose
// number may change with x (a collision term returns one per contact pair).
class ConstraintTerm {
 public:
  virtual ~ConstraintTerm() = default;
  // Used for per-name violations in the result, e.g. "collision".
  virtual const std::string& name() const = 0;
  virtual ConstraintType type() const = 0;
  // Appends the exact values at x to `values` (cleared by the caller).
  virtual void Value(const Eigen::VectorXd& x, std::vector<ConstraintValue>* values) = 0;
  // Appends the linearizations at x to `pieces` (cleared by the caller).
  virtual void Convexify(const Eigen::VectorXd& x, std::vector<ConstraintPiece>* pieces) = 0;
};

// x_out = x (+) delta on one variable block (all three of the block's size).
// Must satisfy x (+) 0 = x and be smooth in delta with identity derivative at 0.
using Retraction = std::function<void(const Eigen::Ref<const Eigen::VectorXd>& x,
                                      const Eigen::Ref<const Eigen::VectorXd>& delta,
                                      Eigen::Ref<Eigen::VectorXd> x_out)>;

// A contiguous block of variables.
struct VariableBlock {
  std::string name;  // e.g. "q" or "pose[3]"
  int offset = 0;    // first variable index
  int size = 0;
  // Empty: x + delta. Otherwise the block is a manifold (e.g. an SE(3) pose
  // as translation + rotation vector, engine/common/se3.h RetractPose); such
  // blocks may not carry finite bounds, quadratic cost or linear constraints
  // (those are exact in x only for additive blocks): use terms instead.
  Retraction retraction;
};

// A linear constraint on x itself (not on the step): expr(x) = 0 or <= 0.
struct LinearConstraint {
  AffExpr expr;
  ConstraintType type = ConstraintType::kEquality;
};

class Problem {
 public:
  Problem() = default;
  Problem(Problem&&) = default;
  Problem& operator=(Problem&&) = default;

  // Adds `size` variables with bounds (size `size`, -inf/+inf allowed);
  // returns the index of the first one.
  int AddVariables(std::string name, int size, const Eigen::VectorXd& lower,
                   const Eigen::VectorXd& upper, Retraction retraction = {});
  // Unbounded variables.
  int AddVariables(std::string name, int size, Retraction retraction = {});
  // Tightens or replaces the bounds of variable `index`.
  void SetBounds(int index, double lower, double upper);
  // The trust region's box is s * scale wide on either side of variable
  // `index` (1 unless set; finite and > 0): variables in different units
  // (rad and m) share one s in the units the costs weigh them in.
  void SetTrustRegionScale(int index, double scale);

  // Adds 0.5 x'Px + q'x (P n x n symmetric PSD, full matrix; q size n). Sums.
  void AddQuadraticCost(const Eigen::SparseMatrix<double>& P, const Eigen::VectorXd& q);
  // Adds weight * expr(x)^2 exactly (weight >= 0), e.g. a joint velocity.
  void AddSquaredCost(double weight, const AffExpr& expr);
  // Adds expr(x) as an exact linear cost (the constant enters the merit).
  void AddLinearCost(const AffExpr& expr);

  void AddLinearConstraint(AffExpr expr, ConstraintType type);
  void AddCost(std::unique_ptr<CostTerm> term);
  void AddConstraint(std::unique_ptr<ConstraintTerm> term);

  // Checks the problem: bounds ordered, indices in range, manifold rules,
  // finite data. Reason "INVALID_SCO_PROBLEM", message names the element.
  Status Validate() const;

  int num_variables() const { return num_variables_; }
  const std::vector<VariableBlock>& blocks() const { return blocks_; }
  const Eigen::VectorXd& lower() const { return lower_; }
  const Eigen::VectorXd& upper() const { return upper_; }
  const Eigen::VectorXd& trust_region_scale() const { return trust_scale_; }
  // The exact quadratic cost: 0.5 x'Px + q'x + constant.
  Eigen::SparseMatrix<double> quadratic_cost() const;
  const Eigen::VectorXd& linear_cost() const { return q_; }
  double cost_constant() const { return cost_constant_; }
  const std::vector<LinearConstraint>& linear_constraints() const { return linear_constraints_; }
  const std::vector<std::unique_ptr<CostTerm>>& costs() const { return costs_; }
  const std::vector<std::unique_ptr<ConstraintTerm>>& constraints() const { return constraints_; }

 private:
  void Grow(int size);

  struct SquaredCost {
    double weight;
    AffExpr expr;
  };

  // The first misuse of a builder method, reported by Validate().
  std::string first_error_;
  int num_variables_ = 0;
  std::vector<VariableBlock> blocks_;
  Eigen::VectorXd lower_, upper_, q_, trust_scale_;
  double cost_constant_ = 0.0;
  // Quadratic cost as triplets in insertion order (deterministic summation).
  std::vector<Eigen::Triplet<double>> p_triplets_;
  std::vector<SquaredCost> squared_costs_;  // kept for Validate
  std::vector<AffExpr> linear_costs_;       // kept for Validate
  std::vector<LinearConstraint> linear_constraints_;
  std::vector<std::unique_ptr<CostTerm>> costs_;
  std::vector<std::unique_ptr<ConstraintTerm>> constraints_;
};

}  // namespace trajopt::sco
