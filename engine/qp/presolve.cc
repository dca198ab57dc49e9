#include "engine/qp/presolve.h"

#include <limits>
#include <utility>

namespace trajopt::qp {
namespace {

using Eigen::VectorXd;
constexpr double kInf = std::numeric_limits<double>::infinity();

}  // namespace

void Presolve::Reset(const QpProblem& problem) {
  n_ = problem.num_variables();
  m_ = problem.num_constraints();
  // Full symmetric P from its upper triangle.
  const SparseMatrix upper = problem.P.triangularView<Eigen::Upper>();
  const SparseMatrix strict = problem.P.triangularView<Eigen::StrictlyUpper>();
  P_ = upper + SparseMatrix(strict.transpose());
  q_ = problem.q;
  A_ = problem.A;
  row_var_.assign(m_, -1);
  for (int i = 0; i < m_; ++i) {
    RowMajorMatrix::InnerIterator it(A_, i);
    if (!it || it.value() == 0) continue;
    const int var = static_cast<int>(it.col());
    if (!++it) row_var_[i] = var;
  }
  l_ = problem.l;
  u_ = problem.u;
  split_ready_ = false;  // a new A: the next Split rebuilds the split
}

void Presolve::SetBounds(const VectorXd& l, const VectorXd& u) {
  l_ = l;
  u_ = u;
}

bool Presolve::Split() {
  // Row kind bits: 1 equality, 2 finite upper side, 4 finite lower side.
  std::vector<char> new_kinds(m_);
  for (int i = 0; i < m_; ++i) {
    new_kinds[i] =
        l_[i] == u_[i] ? 1 : static_cast<char>((u_[i] < kInf ? 2 : 0) | (l_[i] > -kInf ? 4 : 0));
  }
  if (split_ready_ && new_kinds == kinds_) {
    SetRightHandSides();
    return true;
  }
  kinds_ = std::move(new_kinds);
  split_ready_ = true;
  std::vector<int> fixing_rows(n_, 0);
  for (int i = 0; i < m_; ++i) {
    if (kinds_[i] == 1 && row_var_[i] >= 0) ++fixing_rows[row_var_[i]];
  }
  // column[j]: the split index of a free variable j, or -1 - its fixed index.
  std::vector<int> column(n_);
  fixed_.clear();
  free_vars_.clear();
  for (int j = 0; j < n_; ++j) {
    if (fixing_rows[j] == 1) {
      column[j] = -1 - static_cast<int>(fixed_.size());
      fixed_.push_back(Fixed{j});
    } else {
      column[j] = static_cast<int>(free_vars_.size());
      free_vars_.push_back(j);
    }
  }
  const int nf = static_cast<int>(free_vars_.size());
  const int nfix = static_cast<int>(fixed_.size());
  // Each entry of a row goes to the free part (E, G, P) or the fixed one.
  using Triplets = std::vector<Eigen::Triplet<double>>;
  auto add = [&](Triplets* free_part, Triplets* fixed_part, int row, int var, double value) {
    if (column[var] >= 0) {
      free_part->emplace_back(row, column[var], value);
    } else {
      fixed_part->emplace_back(row, -1 - column[var], value);
    }
  };
  Triplets te, tef, tg, tgf, tp, tpf;
  eq_row_.clear();
  in_row_.clear();
  in_sign_.clear();
  for (int i = 0; i < m_; ++i) {
    auto add_row = [&](Triplets* t, Triplets* tf, int row, double sign) {
      for (RowMajorMatrix::InnerIterator it(A_, i); it; ++it) {
        add(t, tf, row, static_cast<int>(it.col()), sign * it.value());
      }
    };
    if (kinds_[i] == 1) {
      const int var = row_var_[i];
      if (var >= 0 && column[var] < 0) {
        Fixed& f = fixed_[-1 - column[var]];
        f.row = i;
        f.coef = A_.coeff(i, var);
        continue;
      }
      add_row(&te, &tef, static_cast<int>(eq_row_.size()), 1.0);
      eq_row_.push_back(i);
      continue;
    }
    if (u_[i] < kInf) {
      add_row(&tg, &tgf, static_cast<int>(in_row_.size()), 1.0);
      in_row_.push_back(i);
      in_sign_.push_back(1.0);
    }
    if (l_[i] > -kInf) {
      add_row(&tg, &tgf, static_cast<int>(in_row_.size()), -1.0);
      in_row_.push_back(i);
      in_sign_.push_back(-1.0);
    }
  }
  for (int j = 0; j < n_; ++j) {
    if (column[j] < 0) continue;
    for (SparseMatrix::InnerIterator it(P_, j); it; ++it) {
      add(&tp, &tpf, column[j], static_cast<int>(it.row()), it.value());
    }
  }
  auto build = [](SparseMatrix* M, int rows, int cols, const Triplets& t) {
    M->resize(rows, cols);
    M->setFromTriplets(t.begin(), t.end());
  };
  const int me = static_cast<int>(eq_row_.size());
  const int mi = static_cast<int>(in_row_.size());
  SplitQp& s = split_;
  s.num_free = nf;
  build(&s.E, me, nf, te);
  build(&EF_, me, nfix, tef);
  build(&s.G, mi, nf, tg);
  build(&GF_, mi, nfix, tgf);
  build(&s.P, nf, nf, tp);
  build(&PF_, nf, nfix, tpf);
  s.Er = s.E;
  s.Gr = s.G;
  SetRightHandSides();
  return false;
}

void Presolve::SetRightHandSides() {
  SplitQp& s = split_;
  fixed_value_.resize(static_cast<Eigen::Index>(fixed_.size()));
  VectorXd fixed_x = VectorXd::Zero(n_);
  for (size_t k = 0; k < fixed_.size(); ++k) {
    fixed_value_[k] = u_[fixed_[k].row] / fixed_[k].coef;
    fixed_x[fixed_[k].var] = fixed_value_[k];
  }
  s.objective_offset = 0.5 * fixed_x.dot(P_ * fixed_x) + q_.dot(fixed_x);
  s.q.resize(s.num_free);
  for (int k = 0; k < s.num_free; ++k) s.q[k] = q_[free_vars_[k]];
  s.q.noalias() += PF_ * fixed_value_;
  s.b.resize(static_cast<Eigen::Index>(eq_row_.size()));
  for (size_t k = 0; k < eq_row_.size(); ++k) s.b[k] = u_[eq_row_[k]];
  s.b.noalias() -= EF_ * fixed_value_;
  s.h.resize(static_cast<Eigen::Index>(in_row_.size()));
  for (size_t k = 0; k < in_row_.size(); ++k) {
    s.h[k] = in_sign_[k] > 0 ? u_[in_row_[k]] : -l_[in_row_[k]];
  }
  s.h.noalias() -= GF_ * fixed_value_;
}

void Presolve::Recover(const VectorXd& x, const VectorXd& y, const VectorXd& z,
                       QpSolution* solution) const {
  QpSolution& sol = *solution;
  const int nf = split_.num_free;
  sol.x = VectorXd::Zero(n_);
  sol.y = VectorXd::Zero(m_);
  if (sol.status == QpStatus::kDualInfeasible) {  // the ray, normalized; y = 0
    const double size = InfNorm(x);
    for (int k = 0; k < nf; ++k) sol.x[free_vars_[k]] = x[k] / size;
    return;
  }
  if (sol.status != QpStatus::kPrimalInfeasible) {  // else x = 0 and y is the ray
    for (int k = 0; k < nf; ++k) sol.x[free_vars_[k]] = x[k];
    for (size_t k = 0; k < fixed_.size(); ++k) sol.x[fixed_[k].var] = fixed_value_[k];
  }
  for (size_t i = 0; i < eq_row_.size(); ++i) sol.y[eq_row_[i]] += y[i];
  for (size_t i = 0; i < in_row_.size(); ++i) sol.y[in_row_[i]] += in_sign_[i] * z[i];
}

void Presolve::Postsolve(const VectorXd& x, const VectorXd& y, const VectorXd& z,
                         QpSolution* solution) const {
  QpSolution& sol = *solution;
  Recover(x, y, z, &sol);
  const VectorXd Ax = A_ * sol.x;
  const VectorXd Px = P_ * sol.x;
  VectorXd dual = A_.transpose() * sol.y;  // the fixing rows' duals are still 0
  dual += Px + q_;
  if (sol.status != QpStatus::kDualInfeasible) {
    // A fixing row's dual zeroes its variable's entry of Px + q + A'y (of
    // A'y for a primal ray, whose x = 0 and Px = 0).
    for (const Fixed& f : fixed_) {
      const double entry =
          sol.status == QpStatus::kPrimalInfeasible ? dual[f.var] - q_[f.var] : dual[f.var];
      sol.y[f.row] = -entry / f.coef;
      dual[f.var] += f.coef * sol.y[f.row];
    }
  }
  sol.primal_residual = InfNorm(Ax - Ax.cwiseMax(l_).cwiseMin(u_));
  sol.dual_residual = InfNorm(dual);
  sol.objective = sol.status == QpStatus::kSolved ? 0.5 * sol.x.dot(Px) + q_.dot(sol.x)
                                                  : std::numeric_limits<double>::quiet_NaN();
}

}  // namespace trajopt::qp
