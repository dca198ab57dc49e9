#include "engine/sco/problem.h"

#include <cmath>
#include <limits>

#include <fmt/format.h>

namespace trajopt::sco {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

Status Invalid(const std::string& message) {
  return InvalidArgument("INVALID_SCO_PROBLEM", message);
}

}  // namespace

double AffExpr::Value(const Eigen::VectorXd& v) const {
  double value = constant;
  for (size_t k = 0; k < indices.size(); ++k) value += coefficients[k] * v[indices[k]];
  return value;
}

const char* ToString(PieceKind kind) {
  switch (kind) {
    case PieceKind::kLinear:
      return "linear";
    case PieceKind::kAbs:
      return "abs";
    case PieceKind::kHinge:
      return "hinge";
    case PieceKind::kSquared:
      return "squared";
  }
  return "unknown";
}

void Problem::Grow(int size) {
  const int old = num_variables_;
  num_variables_ += size;
  lower_.conservativeResize(num_variables_);
  upper_.conservativeResize(num_variables_);
  q_.conservativeResize(num_variables_);
  trust_scale_.conservativeResize(num_variables_);
  lower_.tail(size).setConstant(-kInf);
  upper_.tail(size).setConstant(kInf);
  q_.tail(size).setZero();
  trust_scale_.tail(size).setOnes();
  (void)old;
}

int Problem::AddVariables(std::string name, int size, const Eigen::VectorXd& lower,
                          const Eigen::VectorXd& upper, Retraction retraction) {
  const int offset = num_variables_;
  if (size < 0 || lower.size() != size || upper.size() != size) {
    if (first_error_.empty()) {
      first_error_ = fmt::format(
          "variable block '{}': size {} with {} lower and {} upper bounds; sizes must agree", name,
          size, lower.size(), upper.size());
    }
    return offset;
  }
  Grow(size);
  lower_.tail(size) = lower;
  upper_.tail(size) = upper;
  blocks_.push_back({std::move(name), offset, size, std::move(retraction)});
  return offset;
}

int Problem::AddVariables(std::string name, int size, Retraction retraction) {
  const Eigen::VectorXd inf = Eigen::VectorXd::Constant(std::max(size, 0), kInf);
  return AddVariables(std::move(name), size, -inf, inf, std::move(retraction));
}

void Problem::SetBounds(int index, double lower, double upper) {
  if (index < 0 || index >= num_variables_) {
    if (first_error_.empty()) {
      first_error_ =
          fmt::format("SetBounds: variable index {} out of range [0, {})", index, num_variables_);
    }
    return;
  }
  lower_[index] = lower;
  upper_[index] = upper;
}

void Problem::SetTrustRegionScale(int index, double scale) {
  if (index < 0 || index >= num_variables_) {
    if (first_error_.empty()) {
      first_error_ = fmt::format("SetTrustRegionScale: variable index {} out of range [0, {})",
                                 index, num_variables_);
    }
    return;
  }
  trust_scale_[index] = scale;
}

void Problem::AddQuadraticCost(const Eigen::SparseMatrix<double>& P, const Eigen::VectorXd& q) {
  if (P.rows() != P.cols() || P.rows() > num_variables_ || q.size() != P.rows()) {
    if (first_error_.empty()) {
      first_error_ = fmt::format(
          "AddQuadraticCost: P is {}x{} and q has size {}; need square P, size(q) = rows(P) <= {} "
          "variables",
          P.rows(), P.cols(), q.size(), num_variables_);
    }
    return;
  }
  for (int j = 0; j < P.outerSize(); ++j) {
    for (Eigen::SparseMatrix<double>::InnerIterator it(P, j); it; ++it) {
      p_triplets_.emplace_back(static_cast<int>(it.row()), static_cast<int>(it.col()), it.value());
    }
  }
  q_.head(q.size()) += q;
}

void Problem::AddSquaredCost(double weight, const AffExpr& expr) {
  // weight (a'x + b)^2 = 0.5 x'(2 weight a a')x + 2 weight b a'x + weight b^2.
  for (size_t i = 0; i < expr.indices.size(); ++i) {
    for (size_t j = 0; j < expr.indices.size(); ++j) {
      p_triplets_.emplace_back(expr.indices[i], expr.indices[j],
                               2.0 * weight * expr.coefficients[i] * expr.coefficients[j]);
    }
  }
  squared_costs_.push_back({weight, expr});
  for (size_t i = 0; i < expr.indices.size(); ++i) {
    const int index = expr.indices[i];
    if (index >= 0 && index < num_variables_) {
      q_[index] += 2.0 * weight * expr.constant * expr.coefficients[i];
    }
  }
  cost_constant_ += weight * expr.constant * expr.constant;
}

void Problem::AddLinearCost(const AffExpr& expr) {
  linear_costs_.push_back(expr);
  for (size_t i = 0; i < expr.indices.size(); ++i) {
    const int index = expr.indices[i];
    if (index >= 0 && index < num_variables_) q_[index] += expr.coefficients[i];
  }
  cost_constant_ += expr.constant;
}

void Problem::AddLinearConstraint(AffExpr expr, ConstraintType type) {
  linear_constraints_.push_back({std::move(expr), type});
}

void Problem::AddCost(std::unique_ptr<CostTerm> term) { costs_.push_back(std::move(term)); }

void Problem::AddConstraint(std::unique_ptr<ConstraintTerm> term) {
  constraints_.push_back(std::move(term));
}

Eigen::SparseMatrix<double> Problem::quadratic_cost() const {
  Eigen::SparseMatrix<double> P(num_variables_, num_variables_);
  P.setFromTriplets(p_triplets_.begin(), p_triplets_.end());
  return P;
}

Status Problem::Validate() const {
  if (!first_error_.empty()) return Invalid(first_error_);
  const int n = num_variables_;
  // Which variables belong to a retraction (manifold) block.
  std::vector<const VariableBlock*> manifold(n, nullptr);
  for (const VariableBlock& block : blocks_) {
    if (!block.retraction) continue;
    for (int k = 0; k < block.size; ++k) manifold[block.offset + k] = &block;
  }
  auto block_name = [&](int index) {
    for (const VariableBlock& block : blocks_) {
      if (index >= block.offset && index < block.offset + block.size) {
        return fmt::format("{}[{}]", block.name, index - block.offset);
      }
    }
    return fmt::format("#{}", index);
  };
  for (int i = 0; i < n; ++i) {
    if (std::isnan(lower_[i]) || std::isnan(upper_[i]) || lower_[i] > upper_[i] ||
        lower_[i] == kInf || upper_[i] == -kInf) {
      return Invalid(fmt::format("variable {}: bounds [{}, {}] are not an interval", block_name(i),
                                 lower_[i], upper_[i]));
    }
    if (manifold[i] != nullptr && (std::isfinite(lower_[i]) || std::isfinite(upper_[i]))) {
      return Invalid(fmt::format(
          "variable {}: a retraction block may not have finite bounds (use a constraint term)",
          block_name(i)));
    }
    if (!(std::isfinite(trust_scale_[i]) && trust_scale_[i] > 0)) {
      return Invalid(fmt::format("variable {}: trust region scale {} must be finite and > 0",
                                 block_name(i), trust_scale_[i]));
    }
    if (!std::isfinite(q_[i])) {
      return Invalid(fmt::format("linear cost of variable {} is not finite", block_name(i)));
    }
    if (manifold[i] != nullptr && q_[i] != 0.0) {
      return Invalid(fmt::format(
          "variable {}: a retraction block may not have an exact linear cost (use a cost term)",
          block_name(i)));
    }
  }
  auto check_expr = [&](const AffExpr& expr, const std::string& what) -> Status {
    if (expr.indices.size() != expr.coefficients.size()) {
      return Invalid(fmt::format("{}: {} indices but {} coefficients", what, expr.indices.size(),
                                 expr.coefficients.size()));
    }
    if (!std::isfinite(expr.constant)) return Invalid(fmt::format("{}: constant not finite", what));
    for (size_t k = 0; k < expr.indices.size(); ++k) {
      const int index = expr.indices[k];
      if (index < 0 || index >= n) {
        return Invalid(fmt::format("{}: variable index {} out of range [0, {})", what, index, n));
      }
      if (!std::isfinite(expr.coefficients[k])) {
        return Invalid(fmt::format("{}: coefficient of {} not finite", what, block_name(index)));
      }
      if (manifold[index] != nullptr) {
        return Invalid(fmt::format("{}: uses {} of a retraction block (use a term instead)", what,
                                   block_name(index)));
      }
    }
    return absl::OkStatus();
  };
  for (size_t k = 0; k < linear_constraints_.size(); ++k) {
    TRAJOPT_RETURN_IF_ERROR(
        check_expr(linear_constraints_[k].expr, fmt::format("linear constraint {}", k)));
  }
  for (size_t k = 0; k < squared_costs_.size(); ++k) {
    TRAJOPT_RETURN_IF_ERROR(check_expr(squared_costs_[k].expr, fmt::format("squared cost {}", k)));
    if (!(squared_costs_[k].weight >= 0)) {
      return Invalid(
          fmt::format("squared cost {}: weight {} must be >= 0", k, squared_costs_[k].weight));
    }
  }
  for (size_t k = 0; k < linear_costs_.size(); ++k) {
    TRAJOPT_RETURN_IF_ERROR(check_expr(linear_costs_[k], fmt::format("linear cost {}", k)));
  }
  for (const Eigen::Triplet<double>& t : p_triplets_) {
    if (!std::isfinite(t.value())) {
      return Invalid(fmt::format("quadratic cost entry ({}, {}) is not finite", t.row(), t.col()));
    }
    if (manifold[t.row()] != nullptr || manifold[t.col()] != nullptr) {
      return Invalid(
          fmt::format("quadratic cost entry ({}, {}) uses a retraction block (use a cost term)",
                      block_name(t.row()), block_name(t.col())));
    }
  }
  for (size_t k = 0; k < costs_.size(); ++k) {
    if (costs_[k] == nullptr) return Invalid(fmt::format("cost term {} is null", k));
  }
  for (size_t k = 0; k < constraints_.size(); ++k) {
    if (constraints_[k] == nullptr) return Invalid(fmt::format("constraint term {} is null", k));
  }
  return absl::OkStatus();
}

}  // namespace trajopt::sco
