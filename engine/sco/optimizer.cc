#include "engine/sco/optimizer.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>
#include <numeric>
#include <utility>

#include <fmt/format.h>

namespace trajopt::sco {
namespace {

using Clock = std::chrono::steady_clock;
using Eigen::VectorXd;
using Triplet = Eigen::Triplet<double>;

constexpr double kInf = std::numeric_limits<double>::infinity();

double Violation(ConstraintType type, double value) {
  return type == ConstraintType::kEquality ? std::abs(value) : std::max(value, 0.0);
}

double PieceValue(PieceKind kind, double e) {
  switch (kind) {
    case PieceKind::kLinear:
      return e;
    case PieceKind::kAbs:
      return std::abs(e);
    case PieceKind::kHinge:
      return std::max(e, 0.0);
    case PieceKind::kSquared:
      return e * e;
  }
  return 0.0;
}

// The exact merit ingredients at one point.
struct Evaluation {
  double cost = 0.0;           // quadratic part + cost terms
  double weighted_viol = 0.0;  // sum_j c_j viol_j (the merit adds mu times this)
  double max_violation = 0.0;
  std::vector<double> term_max_violation;  // per constraint term
};

// An l1-penalized convex piece of the QP model with its slack columns.
struct ModelPiece {
  double coefficient;  // mu * c for constraints
  const AffExpr* expr;
  PieceKind kind;
};

// One Optimize call: Algorithm 1 with its buffers, so that nothing that
// does not change is rebuilt (the problem's exact parts are assembled once).
class Sco {
 public:
  Sco(Problem& problem, const ScoOptions& options, const IterationCallback& callback)
      : problem_(problem),
        options_(options),
        callback_(callback),
        n_(problem.num_variables()),
        start_(Clock::now()),
        solver_(qp::MakeQpSolver(options.qp_backend)) {}

  ScoResult Run(const VectorXd& x0);

 private:
  std::chrono::nanoseconds Elapsed() const { return Clock::now() - start_; }
  bool TimeUp() const { return Elapsed() >= options_.time_limit; }
  Evaluation Evaluate(const VectorXd& x);
  double Merit(const Evaluation& e) const { return e.cost + mu_ * e.weighted_viol; }
  // Fails when the QP would exceed options.qp.max_kkt_terms.
  Status Convexify(const VectorXd& x);
  Status BuildQp(const VectorXd& x);
  void TrustRegionBounds(const VectorXd& x, double s);
  double ModelMerit(const VectorXd& delta) const;
  VectorXd Step(const VectorXd& x, const VectorXd& delta) const;
  void Finish(ScoResult* result, Termination termination, std::string message);

  Problem& problem_;
  const ScoOptions& options_;
  const IterationCallback& callback_;
  const int n_;
  const Clock::time_point start_;
  PhaseTimes times_;

  // Exact parts, assembled once.
  Eigen::SparseMatrix<double> P_;  // full symmetric
  VectorXd q_;
  std::vector<Triplet> p_triplets_;  // upper triangle of P_

  double mu_ = 0.0;
  // The convexification at the current x.
  std::vector<std::vector<CostPiece>> cost_pieces_;
  std::vector<std::vector<ConstraintPiece>> constraint_pieces_;
  std::vector<ConstraintValue> value_buffer_;
  std::vector<ModelPiece> model_pieces_;
  VectorXd q_delta_;                      // exact linear cost in delta: q + P x
  double model_at_zero_quadratic_ = 0.0;  // exact quadratic cost at x
  int num_linear_rows_ = 0;
  std::vector<double> linear_rhs_;  // -(a'x + b) per linear constraint
  // The QP: columns [delta (n), slacks]; rows [identity over all columns,
  // linear constraints, one row per hinge/abs piece].
  qp::QpProblem qp_;
  std::unique_ptr<qp::QpSolver> solver_;
};

Evaluation Sco::Evaluate(const VectorXd& x) {
  const auto t0 = Clock::now();
  Evaluation e;
  const VectorXd Px = P_ * x;
  e.cost = 0.5 * x.dot(Px) + q_.dot(x) + problem_.cost_constant();
  for (const auto& term : problem_.costs()) e.cost += term->Value(x);
  const auto& constraints = problem_.constraints();
  e.term_max_violation.assign(constraints.size(), 0.0);
  for (size_t k = 0; k < constraints.size(); ++k) {
    value_buffer_.clear();
    constraints[k]->Value(x, &value_buffer_);
    const ConstraintType type = constraints[k]->type();
    for (const ConstraintValue& v : value_buffer_) {
      const double viol = Violation(type, v.value);
      e.weighted_viol += v.coefficient * viol;
      e.term_max_violation[k] = std::max(e.term_max_violation[k], viol);
    }
    e.max_violation = std::max(e.max_violation, e.term_max_violation[k]);
  }
  times_.evaluation += Clock::now() - t0;
  return e;
}

Status Sco::Convexify(const VectorXd& x) {
  const auto t0 = Clock::now();
  const auto& costs = problem_.costs();
  const auto& constraints = problem_.constraints();
  cost_pieces_.resize(costs.size());
  constraint_pieces_.resize(constraints.size());
  for (size_t k = 0; k < costs.size(); ++k) {
    cost_pieces_[k].clear();
    costs[k]->Convexify(x, &cost_pieces_[k]);
  }
  for (size_t k = 0; k < constraints.size(); ++k) {
    constraint_pieces_[k].clear();
    constraints[k]->Convexify(x, &constraint_pieces_[k]);
  }
  const Status status = BuildQp(x);
  times_.convexify += Clock::now() - t0;
  return status;
}

Status Sco::BuildQp(const VectorXd& x) {
  // Exact quadratic cost in delta: 0.5 (x+d)'P(x+d) + q'(x+d).
  const VectorXd Px = P_ * x;
  q_delta_ = q_ + Px;
  model_at_zero_quadratic_ = 0.5 * x.dot(Px) + q_.dot(x) + problem_.cost_constant();

  // Penalized pieces, in problem order (deterministic).
  model_pieces_.clear();
  std::vector<Triplet> p_extra;
  VectorXd q_extra = VectorXd::Zero(n_);
  for (const auto& pieces : cost_pieces_) {
    for (const CostPiece& piece : pieces) {
      const AffExpr& e = piece.expr;
      switch (piece.kind) {
        case PieceKind::kLinear:
          for (size_t i = 0; i < e.indices.size(); ++i) {
            q_extra[e.indices[i]] += piece.coefficient * e.coefficients[i];
          }
          break;
        case PieceKind::kSquared:
          // c (a'd + b)^2 = 0.5 d'(2c aa')d + 2cb a'd + const.
          for (size_t i = 0; i < e.indices.size(); ++i) {
            q_extra[e.indices[i]] += 2.0 * piece.coefficient * e.constant * e.coefficients[i];
            for (size_t j = 0; j < e.indices.size(); ++j) {
              p_extra.emplace_back(e.indices[i], e.indices[j],
                                   2.0 * piece.coefficient * e.coefficients[i] * e.coefficients[j]);
            }
          }
          break;
        case PieceKind::kAbs:
        case PieceKind::kHinge:
          model_pieces_.push_back({piece.coefficient, &piece.expr, piece.kind});
          break;
      }
    }
  }
  const auto& constraints = problem_.constraints();
  for (size_t k = 0; k < constraints.size(); ++k) {
    const PieceKind kind =
        constraints[k]->type() == ConstraintType::kEquality ? PieceKind::kAbs : PieceKind::kHinge;
    for (const ConstraintPiece& piece : constraint_pieces_[k]) {
      model_pieces_.push_back({mu_ * piece.coefficient, &piece.expr, kind});
    }
  }

  // Columns: delta, then one slack per hinge piece and two per abs piece.
  int num_slacks = 0;
  for (const ModelPiece& p : model_pieces_) num_slacks += p.kind == PieceKind::kAbs ? 2 : 1;
  const int nq = n_ + num_slacks;
  const auto& linear = problem_.linear_constraints();
  num_linear_rows_ = static_cast<int>(linear.size());
  const int m = nq + num_linear_rows_ + static_cast<int>(model_pieces_.size());

  // P (upper triangle suffices) and q.
  std::vector<Triplet> p_upper;
  p_upper.reserve(p_triplets_.size() + p_extra.size());
  p_upper.insert(p_upper.end(), p_triplets_.begin(), p_triplets_.end());
  for (const Triplet& t : p_extra) {
    if (t.row() <= t.col()) p_upper.push_back(t);
  }
  qp_.P.resize(nq, nq);
  qp_.P.setFromTriplets(p_upper.begin(), p_upper.end());
  qp_.q.setZero(nq);
  qp_.q.head(n_) = q_delta_ + q_extra;

  // l and u; each model row's slack columns and their costs.
  qp_.l.resize(m);
  qp_.u.resize(m);
  qp_.l.tail(m - n_).setZero();  // slacks >= 0 (overwritten below for other rows)
  qp_.u.tail(m - n_).setConstant(kInf);
  linear_rhs_.resize(num_linear_rows_);
  for (int k = 0; k < num_linear_rows_; ++k) {
    // a'(x + d) + b {=, <=} 0  <=>  a'd {=, <=} -(a'x + b).
    const double rhs = -linear[k].expr.Value(x);
    const int row = nq + k;
    linear_rhs_[k] = rhs;
    qp_.l[row] = linear[k].type == ConstraintType::kEquality ? rhs : -kInf;
    qp_.u[row] = rhs;
  }
  std::vector<int> first_slack(model_pieces_.size());
  int slack = n_;
  for (size_t i = 0; i < model_pieces_.size(); ++i) {
    const ModelPiece& p = model_pieces_[i];
    const int row = nq + num_linear_rows_ + static_cast<int>(i);
    first_slack[i] = slack;
    qp_.q[slack] = p.coefficient;
    if (p.kind == PieceKind::kHinge) {
      // Eq. 3: 0 <= t, a'd + b <= t  <=>  a'd - t <= -b; cost c t.
      qp_.l[row] = -kInf;
      slack += 1;
    } else {
      // Eq. 4: 0 <= s, 0 <= t, s - t = a'd + b  <=>  a'd - s + t = -b; cost c (s + t).
      qp_.q[slack + 1] = p.coefficient;
      qp_.l[row] = -p.expr->constant;
      slack += 2;
    }
    qp_.u[row] = -p.expr->constant;
  }

  // A's entries row by row: the identity on delta and the slacks, the
  // linear constraints' a', then each model piece's a' and its slacks.
  auto for_each_entry = [&](int row, auto&& entry) {
    if (row < nq) {
      entry(row, 1.0);
      return;
    }
    const AffExpr& e = row < nq + num_linear_rows_
                           ? linear[row - nq].expr
                           : *model_pieces_[row - nq - num_linear_rows_].expr;
    for (size_t i = 0; i < e.indices.size(); ++i) entry(e.indices[i], e.coefficients[i]);
    if (row < nq + num_linear_rows_) return;
    const int piece = row - nq - num_linear_rows_;
    entry(first_slack[piece], -1.0);
    if (model_pieces_[piece].kind == PieceKind::kAbs) entry(first_slack[piece] + 1, 1.0);
  };
  // A row may name a variable twice (a self-collision's two links): it is
  // one entry of A, their sum. A first pass counts the entries of each row
  // and column, so that the QP's size limit refuses a QP before its A is
  // allocated; the second fills A's columns, row by row, in order.
  std::vector<int> last_row(nq, -1), column_begin(nq + 1, 0);
  int64_t kkt_terms = 0;  // delta's rows (bounds set later) have one entry each
  for (int r = 0; r < m; ++r) {
    int count = 0;
    for_each_entry(r, [&](int col, double) {
      if (last_row[col] == r) return;
      last_row[col] = r;
      ++column_begin[col + 1];
      ++count;
    });
    if (r >= n_) kkt_terms += qp::KktTermsOfRow(count, qp_.l[r], qp_.u[r]);
  }
  TRAJOPT_RETURN_IF_ERROR(qp::CheckKktTerms(kkt_terms, options_.qp));
  std::partial_sum(column_begin.begin(), column_begin.end(), column_begin.begin());
  qp_.A = qp::SparseMatrix(m, nq);  // frees the last convexification's A
  std::copy(column_begin.begin(), column_begin.end(), qp_.A.outerIndexPtr());
  qp_.A.resizeNonZeros(column_begin[nq]);
  std::vector<int> next(column_begin.begin(), column_begin.end() - 1);  // each column's next entry
  std::vector<int> slot(nq);  // where a column's entry of the current row is in A
  std::fill(last_row.begin(), last_row.end(), -1);
  for (int r = 0; r < m; ++r) {
    for_each_entry(r, [&](int col, double value) {
      if (last_row[col] == r) {
        qp_.A.valuePtr()[slot[col]] += value;
        return;
      }
      last_row[col] = r;
      slot[col] = next[col]++;
      qp_.A.innerIndexPtr()[slot[col]] = r;
      qp_.A.valuePtr()[slot[col]] = value;
    });
  }
  return absl::OkStatus();
}

void Sco::TrustRegionBounds(const VectorXd& x, double s) {
  const VectorXd& lower = problem_.lower();
  const VectorXd& upper = problem_.upper();
  const VectorXd& scale = problem_.trust_region_scale();
  for (int j = 0; j < n_; ++j) {
    const double half_width = s * scale[j];
    qp_.l[j] = std::min(std::max(lower[j] - x[j], -half_width), 0.0);
    qp_.u[j] = std::max(std::min(upper[j] - x[j], half_width), 0.0);
  }
}

double Sco::ModelMerit(const VectorXd& delta) const {
  // The convex model evaluated exactly from its pieces (not from the QP's
  // slacks, so QP tolerances do not leak into the ratio test).
  const VectorXd Pd = P_ * delta;
  double value = model_at_zero_quadratic_ + q_delta_.dot(delta) + 0.5 * delta.dot(Pd);
  for (const auto& pieces : cost_pieces_) {
    for (const CostPiece& piece : pieces) {
      value += piece.coefficient * PieceValue(piece.kind, piece.expr.Value(delta));
    }
  }
  const auto& constraints = problem_.constraints();
  for (size_t k = 0; k < constraints.size(); ++k) {
    const ConstraintType type = constraints[k]->type();
    for (const ConstraintPiece& piece : constraint_pieces_[k]) {
      value += mu_ * piece.coefficient * Violation(type, piece.expr.Value(delta));
    }
  }
  return value;
}

VectorXd Sco::Step(const VectorXd& x, const VectorXd& delta) const {
  VectorXd next = (x + delta).cwiseMax(problem_.lower()).cwiseMin(problem_.upper());
  for (const VariableBlock& block : problem_.blocks()) {
    if (!block.retraction) continue;
    block.retraction(x.segment(block.offset, block.size), delta.segment(block.offset, block.size),
                     next.segment(block.offset, block.size));
  }
  return next;
}

ScoResult Sco::Run(const VectorXd& x0) {
  ScoResult result;
  P_ = problem_.quadratic_cost();
  p_triplets_.clear();
  for (int j = 0; j < P_.outerSize(); ++j) {
    for (Eigen::SparseMatrix<double>::InnerIterator it(P_, j); it; ++it) {
      if (it.row() <= it.col()) p_triplets_.emplace_back(it.row(), it.col(), it.value());
    }
  }
  q_ = problem_.linear_cost();
  mu_ = options_.initial_penalty;

  VectorXd x = x0.cwiseMax(problem_.lower()).cwiseMin(problem_.upper());
  Evaluation eval = Evaluate(x);
  double merit = Merit(eval);
  double s = options_.initial_trust_region;
  int iteration = 0;
  // True when the terms' last Value calls were at x (Convexify's contract).
  bool values_at_x = true;

  auto finish = [&](Termination termination, std::string message) {
    result.x = x;
    result.merit = merit;
    result.cost = eval.cost;
    result.max_violation = eval.max_violation;
    result.penalty = mu_;
    const auto& constraints = problem_.constraints();
    for (size_t k = 0; k < constraints.size(); ++k) {
      const std::string& name = constraints[k]->name();
      auto it = std::find_if(result.violations.begin(), result.violations.end(),
                             [&](const TermViolation& v) { return v.name == name; });
      if (it == result.violations.end()) {
        result.violations.push_back({name, eval.term_max_violation[k]});
      } else {
        it->max_violation = std::max(it->max_violation, eval.term_max_violation[k]);
      }
    }
    Finish(&result, termination, std::move(message));
    return result;
  };
  auto qp_setup_failed = [&](const Status& status) {
    return finish(Termination::kQpFailure,
                  fmt::format("QP setup failed: {}", std::string(status.message())));
  };

  for (;;) {  // PenaltyIteration
    std::string converged_reason;
    for (;;) {  // ConvexifyIteration
      if (iteration >= options_.max_iterations) {
        return finish(Termination::kIterationLimit,
                      fmt::format("iteration limit: {} convexify iterations", iteration));
      }
      if (TimeUp()) {
        return finish(Termination::kTimeLimit,
                      fmt::format("time limit of {} ms reached", options_.time_limit.count()));
      }
      ++iteration;
      if (!values_at_x) {
        eval = Evaluate(x);
        values_at_x = true;
      }
      if (const Status built = Convexify(x); !built.ok()) return qp_setup_failed(built);
      IterationSummary summary;
      summary.iteration = iteration;
      summary.penalty_round = result.penalty_increases;
      summary.penalty = mu_;
      bool qp_ready = false;
      bool step_converged = false;
      for (;;) {  // TrustRegionIteration
        if (TimeUp()) {
          return finish(Termination::kTimeLimit,
                        fmt::format("time limit of {} ms reached", options_.time_limit.count()));
        }
        const auto tq = Clock::now();
        TrustRegionBounds(x, s);
        Status status;
        if (!qp_ready) {
          status = solver_->Setup(qp_, options_.qp);
          qp_ready = status.ok();
        } else {
          status = solver_->UpdateBounds(qp_.l, qp_.u);
        }
        if (!status.ok()) {
          times_.qp += Clock::now() - tq;
          return qp_setup_failed(status);
        }
        const qp::QpSolution& sol = solver_->Solve();
        times_.qp += Clock::now() - tq;
        ++result.qp_solves;
        ++summary.qp_solves;
        result.qp_iterations += sol.iterations;
        // A QP iteration limit still gives a usable (inexact) step: the
        // ratio test below evaluates the model exactly, so a poor step is
        // rejected rather than trusted. Infeasible or unbounded is fatal.
        if (sol.status == qp::QpStatus::kIterationLimit) ++result.qp_inaccurate_solves;
        if (sol.status == qp::QpStatus::kPrimalInfeasible ||
            sol.status == qp::QpStatus::kDualInfeasible) {
          return finish(Termination::kQpFailure,
                        fmt::format("QP subproblem {} after {} QP iterations (iteration {})",
                                    qp::ToString(sol.status), sol.iterations, iteration));
        }
        // A solve that overflowed (cost weights near the largest double)
        // ends in non-finite numbers; stepping there would evaluate the
        // terms, and their collision queries, at NaN.
        if (!sol.x.allFinite()) {
          return finish(Termination::kQpFailure,
                        fmt::format("QP subproblem gave a non-finite step ({}, {} QP iterations, "
                                    "iteration {})",
                                    qp::ToString(sol.status), sol.iterations, iteration));
        }
        const VectorXd delta = sol.x.head(n_);
        const double model_improve = merit - ModelMerit(delta);
        const VectorXd x_new = Step(x, delta);
        Evaluation eval_new = Evaluate(x_new);
        values_at_x = false;
        const double new_merit = Merit(eval_new);
        const double true_improve = merit - new_merit;
        summary.model_improve = model_improve;
        summary.true_improve = true_improve;
        // Only an exact solve that does not make the model worse shows that
        // the model cannot improve. A step cut short by the QP's iteration
        // limit, or one whose model merit is above the merit it starts from
        // by more than the solver's rounding (1e-6 relative), is no optimum:
        // the ratio test rejects it and the smaller box is solved again.
        const bool exact = sol.status != qp::QpStatus::kIterationLimit &&
                           model_improve >= -1e-6 * std::abs(merit);
        if (exact && (model_improve < options_.min_model_improve ||
                      model_improve < options_.ftol * std::abs(merit))) {
          converged_reason =
              fmt::format("model improvement {:.3g} below ftol {:.3g} x |merit| {:.6g}",
                          model_improve, options_.ftol, std::abs(merit));
          step_converged = true;
          break;
        }
        if (model_improve > 0 && true_improve / model_improve > options_.improve_ratio_threshold) {
          x = x_new;
          eval = std::move(eval_new);
          merit = new_merit;
          values_at_x = true;
          s *= options_.trust_expand;
          summary.accepted = true;
          // In the trust region's units, as s is.
          const double step =
              delta.size() == 0
                  ? 0.0
                  : delta.cwiseQuotient(problem_.trust_region_scale()).lpNorm<Eigen::Infinity>();
          if (step < options_.xtol) {
            converged_reason = fmt::format("step {:.3g} below xtol {:.3g}", step, options_.xtol);
            step_converged = true;
          }
          break;
        }
        s *= options_.trust_shrink;
        if (s < options_.min_trust_region) {
          converged_reason =
              fmt::format("trust region {:.3g} below {:.3g}", s, options_.min_trust_region);
          step_converged = true;
          break;
        }
      }
      summary.merit = merit;
      summary.trust_region = s;
      summary.max_violation = eval.max_violation;
      summary.elapsed = Elapsed();
      result.iterations.push_back(summary);
      if (callback_ && !callback_(summary)) {
        return finish(
            Termination::kCancelled,
            fmt::format("stopped by the iteration callback after iteration {}", iteration));
      }
      if (step_converged) break;
    }
    // Line 15: constraints satisfied to ctol?
    if (eval.max_violation <= options_.constraint_tolerance) {
      return finish(Termination::kConverged,
                    fmt::format("converged ({}); max violation {:.3g} <= {:.3g}", converged_reason,
                                eval.max_violation, options_.constraint_tolerance));
    }
    if (result.penalty_increases >= options_.max_penalty_increases) {
      return finish(Termination::kPenaltyLimit,
                    fmt::format("constraints violated by {:.3g} > {:.3g} after {} penalty "
                                "increases (mu = {:.3g})",
                                eval.max_violation, options_.constraint_tolerance,
                                result.penalty_increases, mu_));
    }
    if (options_.penalty_dominance_stop > 0 &&
        mu_ * eval.weighted_viol > options_.penalty_dominance_stop * std::abs(eval.cost)) {
      return finish(
          Termination::kPenaltyLimit,
          fmt::format("constraints violated by {:.3g} > {:.3g} at a local minimum of the "
                      "violation (penalty {:.3g} > {:.3g} x |cost| {:.3g}; mu = {:.3g})",
                      eval.max_violation, options_.constraint_tolerance, mu_ * eval.weighted_viol,
                      options_.penalty_dominance_stop, std::abs(eval.cost), mu_));
    }
    mu_ *= options_.penalty_increase_factor;
    ++result.penalty_increases;
    merit = Merit(eval);
    s = std::max(s, 1.5 * options_.min_trust_region / options_.trust_shrink);
  }
}

void Sco::Finish(ScoResult* result, Termination termination, std::string message) {
  result->termination = termination;
  result->message = std::move(message);
  times_.total = Elapsed();
  result->times = times_;
}

}  // namespace

const char* ToString(Termination termination) {
  switch (termination) {
    case Termination::kConverged:
      return "converged";
    case Termination::kIterationLimit:
      return "iteration limit";
    case Termination::kPenaltyLimit:
      return "penalty limit";
    case Termination::kTimeLimit:
      return "time limit";
    case Termination::kQpFailure:
      return "QP failure";
    case Termination::kCancelled:
      return "cancelled";
  }
  return "unknown";
}

Status Validate(const ScoOptions& o) {
  auto bad = [](std::string_view field, auto value, std::string_view rule) {
    return InvalidField(fmt::format("sco.{}", field), "INVALID_SCO_OPTIONS",
                        fmt::format("ScoOptions.{} = {}; must be {}", field, value, rule));
  };
  if (o.max_iterations < 0) return bad("max_iterations", o.max_iterations, ">= 0");
  if (o.max_penalty_increases < 0) {
    return bad("max_penalty_increases", o.max_penalty_increases, ">= 0");
  }
  if (!(o.initial_penalty > 0)) return bad("initial_penalty", o.initial_penalty, "> 0");
  if (!(o.penalty_increase_factor > 1)) {
    return bad("penalty_increase_factor", o.penalty_increase_factor, "> 1");
  }
  const double largest_penalty =
      o.initial_penalty * std::pow(o.penalty_increase_factor, o.max_penalty_increases);
  if (!(largest_penalty <= kMaxPenalty)) {
    return bad("initial_penalty * penalty_increase_factor^max_penalty_increases", largest_penalty,
               fmt::format("<= {:g}", kMaxPenalty));
  }
  if (!(o.initial_trust_region > 0)) {
    return bad("initial_trust_region", o.initial_trust_region, "> 0");
  }
  if (!(o.trust_expand >= 1)) return bad("trust_expand", o.trust_expand, ">= 1");
  if (!(o.trust_shrink > 0 && o.trust_shrink < 1)) {
    return bad("trust_shrink", o.trust_shrink, "in (0, 1)");
  }
  if (!(o.improve_ratio_threshold > 0 && o.improve_ratio_threshold < 1)) {
    return bad("improve_ratio_threshold", o.improve_ratio_threshold, "in (0, 1)");
  }
  if (!(o.min_trust_region > 0 && o.min_trust_region <= o.initial_trust_region)) {
    return bad("min_trust_region", o.min_trust_region,
               fmt::format("in (0, initial_trust_region = {}]", o.initial_trust_region));
  }
  if (!(o.ftol >= 0)) return bad("ftol", o.ftol, ">= 0");
  if (!(o.min_model_improve >= 0)) return bad("min_model_improve", o.min_model_improve, ">= 0");
  if (!(o.xtol >= 0)) return bad("xtol", o.xtol, ">= 0");
  if (!(o.constraint_tolerance >= 0)) {
    return bad("constraint_tolerance", o.constraint_tolerance, ">= 0");
  }
  if (!(o.penalty_dominance_stop >= 0)) {
    return bad("penalty_dominance_stop", o.penalty_dominance_stop, ">= 0");
  }
  if (o.time_limit.count() < 0) return bad("time_limit", o.time_limit.count(), ">= 0 ms");
  return qp::Validate(o.qp);
}

StatusOr<ScoResult> Optimize(Problem& problem, const Eigen::VectorXd& x0, const ScoOptions& options,
                             const IterationCallback& callback) {
  TRAJOPT_RETURN_IF_ERROR(Validate(options));
  TRAJOPT_RETURN_IF_ERROR(problem.Validate());
  if (x0.size() != problem.num_variables()) {
    return InvalidArgument("INVALID_SCO_PROBLEM",
                           fmt::format("x0 has size {}; the problem has {} variables", x0.size(),
                                       problem.num_variables()));
  }
  if (!x0.allFinite()) {
    return InvalidArgument("INVALID_SCO_PROBLEM", "x0 has a non-finite entry");
  }
  Sco sco(problem, options, callback);
  return sco.Run(x0);
}

}  // namespace trajopt::sco
