#include "engine/qp/kkt_system.h"

#include <algorithm>
#include <cstdlib>
#include <numeric>

namespace trajopt::qp {
namespace {

using Eigen::VectorXd;

}  // namespace

void KktSystem::ChooseEliminated(const SplitQp& qp) {
  eliminated_.clear();
  kept_of_.assign(qp.num_free, -1);
  kept_vars_.clear();
  std::vector<char> row_taken(qp.G.rows(), 0);
  for (int j = 0; j < qp.num_free; ++j) {
    bool eliminate = qp.P.col(j).nonZeros() == 0 && qp.E.col(j).nonZeros() == 0;
    Eliminated e{j, -1, 0.0};
    for (SparseMatrix::InnerIterator g(qp.G, j); g && eliminate; ++g) {
      if (qp.Gr.row(g.row()).nonZeros() == 1) continue;  // a bound of x_j
      eliminate = e.row < 0 && !row_taken[g.row()];
      e.row = static_cast<int>(g.row());
      e.g = g.value();
    }
    if (eliminate) {
      if (e.row >= 0) row_taken[e.row] = 1;
      eliminated_.push_back(e);
    } else {
      kept_of_[j] = static_cast<int>(kept_vars_.size());
      kept_vars_.push_back(j);
    }
  }
}

void KktSystem::Analyze(const SplitQp& qp, const InteriorPointSettings& settings) {
  primal_regularization_ = settings.primal_regularization;
  ChooseEliminated(qp);
  const int me = static_cast<int>(qp.E.rows());
  const int nk = static_cast<int>(kept_vars_.size());
  const int size = nk + me;
  const double dx = settings.primal_regularization, de = settings.dual_regularization;
  // K's lower triangle column by column, each column's rows collected with a
  // marker and sorted: rows i >= j where the diagonal, P, G'G or E put an
  // entry. Rows and columns are kept indices. The G'G terms of column j,
  // in the order of their G rows, are counted per entry of K here and
  // stored once Kp's order is known, below.
  std::vector<int> outer(size + 1, 0), inner;
  std::vector<double> base;
  std::vector<int> mark(size, -1), position(size), terms_of_entry;
  auto for_each_term = [&](int j, auto&& term) {  // (kept row i, G row, g_ri g_rj)
    const int var = kept_vars_[j];
    for (SparseMatrix::InnerIterator g(qp.G, var); g; ++g) {
      for (RowMajorMatrix::InnerIterator c(qp.Gr, g.row()); c; ++c) {
        if (c.col() >= var && kept_of_[c.col()] >= 0) {
          term(kept_of_[c.col()], static_cast<int>(g.row()), g.value() * c.value());
        }
      }
    }
  };
  for (int j = 0; j < nk; ++j) {
    const int var = kept_vars_[j];
    const int begin = static_cast<int>(inner.size());
    auto add = [&](int i) {
      if (mark[i] == j) return;
      mark[i] = j;
      inner.push_back(i);
    };
    add(j);
    for (SparseMatrix::InnerIterator it(qp.P, var); it; ++it) {
      if (it.row() >= var) add(kept_of_[it.row()]);
    }
    for_each_term(j, [&](int i, int, double) { add(i); });
    for (SparseMatrix::InnerIterator it(qp.E, var); it; ++it) add(nk + static_cast<int>(it.row()));
    std::sort(inner.begin() + begin, inner.end());
    for (int k = begin; k < static_cast<int>(inner.size()); ++k) position[inner[k]] = k;
    base.resize(inner.size(), 0.0);
    terms_of_entry.resize(inner.size(), 0);
    base[position[j]] += dx;
    for (SparseMatrix::InnerIterator it(qp.P, var); it; ++it) {
      if (it.row() >= var) base[position[kept_of_[it.row()]]] += it.value();
    }
    for (SparseMatrix::InnerIterator it(qp.E, var); it; ++it) {
      base[position[nk + it.row()]] += it.value();
    }
    for_each_term(j, [&](int i, int, double) { ++terms_of_entry[position[i]]; });
    outer[j + 1] = static_cast<int>(inner.size());
  }
  for (int j = nk; j < size; ++j) {  // the equality duals: -de on the diagonal
    inner.push_back(j);
    base.push_back(-de);
    terms_of_entry.push_back(0);
    outer[j + 1] = static_cast<int>(inner.size());
  }
  const Eigen::Map<const SparseMatrix> K(size, size, static_cast<int>(inner.size()), outer.data(),
                                         inner.data(), base.data());

  // The stored order, and where each entry of K lands in it (to_kp).
  const std::vector<int> natural = NaturalOrder(qp);
  int half_bandwidth = 0;
  for (int j = 0; j < size; ++j) {
    for (int k = outer[j]; k < outer[j + 1]; ++k) {
      half_bandwidth = std::max(half_bandwidth, std::abs(natural[inner[k]] - natural[j]));
    }
  }
  use_band_ = static_cast<double>(half_bandwidth + 1) * size <=
              settings.max_band_fill * static_cast<double>(K.nonZeros());
  std::vector<int> to_kp(K.nonZeros());
  if (use_band_) {
    kkt_position_ = natural;
    band_.Resize(size, half_bandwidth);
    for (int j = 0; j < size; ++j) {
      for (int k = outer[j]; k < outer[j + 1]; ++k) {
        const int row = natural[inner[k]], column = natural[j];
        to_kp[k] = static_cast<int>(band_.Position(std::max(row, column), std::min(row, column)));
      }
    }
    Kp_.resize(0, 0);
  } else {
    // The AMD ordering, and where each entry of K lands in Kp: permute a
    // copy of K whose values are the entries' own indices (exact in a double).
    const SparseMatrix full = K.selfadjointView<Eigen::Lower>();
    Eigen::PermutationMatrix<Eigen::Dynamic, Eigen::Dynamic, int> inverse;
    Eigen::AMDOrdering<int>()(full, inverse);
    const Eigen::PermutationMatrix<Eigen::Dynamic, Eigen::Dynamic, int> perm = inverse.inverse();
    kkt_position_.assign(perm.indices().data(), perm.indices().data() + size);
    SparseMatrix tags = K;
    for (int k = 0; k < tags.nonZeros(); ++k) tags.valuePtr()[k] = k;
    SparseMatrix permuted(size, size);
    permuted.selfadjointView<Eigen::Upper>() = tags.selfadjointView<Eigen::Lower>().twistedBy(perm);
    // The permutation leaves each column's entries unsorted; transposing
    // twice sorts them, as Eigen's sparse products expect.
    Kp_ = SparseMatrix(permuted.transpose()).transpose();
    for (int k = 0; k < Kp_.nonZeros(); ++k) to_kp[static_cast<int>(Kp_.valuePtr()[k])] = k;
    ldlt_.analyzePattern(Kp_);
  }
  const int num_values = static_cast<int>(use_band_ ? band_.num_values() : Kp_.nonZeros());
  kkt_work_.resize(size);
  kp_base_ = VectorXd::Zero(num_values);
  for (int k = 0; k < K.nonZeros(); ++k) kp_base_[to_kp[k]] = base[k];
  // The terms, each in the row of kkt_terms of its stored entry. They are
  // generated again column by column; an entry's terms keep the order of
  // their G rows, as a compressed row requires.
  kkt_terms_.resize(num_values, qp.G.rows());
  int* term_begin = kkt_terms_.outerIndexPtr();
  std::fill(term_begin, term_begin + num_values + 1, 0);
  for (int k = 0; k < K.nonZeros(); ++k) term_begin[to_kp[k] + 1] = terms_of_entry[k];
  std::partial_sum(term_begin, term_begin + num_values + 1, term_begin);
  kkt_terms_.resizeNonZeros(term_begin[num_values]);
  std::vector<int> next(term_begin, term_begin + num_values);
  for (int j = 0; j < nk; ++j) {
    for (int k = outer[j]; k < outer[j + 1]; ++k) position[inner[k]] = k;
    for_each_term(j, [&](int i, int g_row, double coef) {
      const int slot = next[to_kp[position[i]]]++;
      kkt_terms_.innerIndexPtr()[slot] = g_row;
      kkt_terms_.valuePtr()[slot] = coef;
    });
  }
}

std::vector<int> KktSystem::NaturalOrder(const SplitQp& qp) const {
  const int nk = static_cast<int>(kept_vars_.size());
  const int me = static_cast<int>(qp.E.rows());
  // Sort keys: 2 j for kept variable j, 2 j + 1 for an E row whose last
  // kept variable is j (-1 for one that names none).
  std::vector<int> key(nk + me);
  for (int j = 0; j < nk; ++j) key[j] = 2 * j;
  for (int r = 0; r < me; ++r) {
    int last = -1;
    for (RowMajorMatrix::InnerIterator it(qp.Er, r); it; ++it) {
      last = std::max(last, kept_of_[it.col()]);
    }
    key[nk + r] = 2 * last + 1;
  }
  std::vector<int> by_key(nk + me);
  std::iota(by_key.begin(), by_key.end(), 0);
  std::stable_sort(by_key.begin(), by_key.end(), [&](int a, int b) { return key[a] < key[b]; });
  std::vector<int> position(nk + me);
  for (int k = 0; k < nk + me; ++k) position[by_key[k]] = k;
  return position;
}

bool KktSystem::Factorize(const SplitQp& qp, const VectorXd& w) {
  row_weight_ = w;
  elim_inv_d_.resize(static_cast<Eigen::Index>(eliminated_.size()));
  elim_ratio_.resize(elim_inv_d_.size());
  for (size_t i = 0; i < eliminated_.size(); ++i) {
    const Eliminated& e = eliminated_[i];
    double d = primal_regularization_;
    for (SparseMatrix::InnerIterator g(qp.G, e.var); g; ++g)
      d += w[g.row()] * g.value() * g.value();
    const double c = e.row < 0 ? 0.0 : w[e.row] * e.g;
    elim_inv_d_[i] = 1.0 / d;
    elim_ratio_[i] = c / d;
    if (e.row >= 0) row_weight_[e.row] -= c * elim_ratio_[i];
  }
  MultiplyOuter(kkt_terms_, row_weight_, kp_base_.data(),
                use_band_ ? band_.values() : Kp_.valuePtr());
  if (use_band_) return band_.Factorize();
  ldlt_.factorize(Kp_);
  return ldlt_.info() == Eigen::Success;
}

void KktSystem::Solve(const SplitQp& qp, const VectorXd& base, const VectorXd& y, VectorXd* v,
                      VectorXd* Gv) {
  const int nk = static_cast<int>(kept_vars_.size());
  const int size = static_cast<int>(kkt_position_.size());
  // An eliminated variable j's right-hand side is r_j = base_j - g_j'y. Its
  // Schur complement takes c_j / d_j r_j times its row's kept coefficients
  // from the kept right-hand side: as if y's entry of its row grew by
  // c_j / d_j r_j. So the kept variables' right-hand side is one product
  // with G's columns, base_k - g_k'(y + those couplings).
  kkt_y_ = y;
  elim_rhs_.resize(static_cast<Eigen::Index>(eliminated_.size()));
  for (size_t i = 0; i < eliminated_.size(); ++i) {
    const Eliminated& e = eliminated_[i];
    elim_rhs_[i] = base[e.var] - OuterDot(qp.G, e.var, y);
    if (e.row >= 0) kkt_y_[e.row] += elim_ratio_[i] * elim_rhs_[i];
  }
  VectorXd& work = kkt_work_;
  for (int k = 0; k < nk; ++k) {
    work[kkt_position_[k]] = base[kept_vars_[k]] - OuterDot(qp.G, kept_vars_[k], kkt_y_);
  }
  for (int k = nk; k < size; ++k) work[kkt_position_[k]] = base[qp.num_free + k - nk];
  if (use_band_) {
    band_.Solve(work.data());
  } else {
    ldlt_.matrixL().solveInPlace(work);
    work.array() /= ldlt_.vectorD().array();
    ldlt_.matrixU().solveInPlace(work);
  }
  v->setZero(base.size());
  for (int k = 0; k < nk; ++k) (*v)[kept_vars_[k]] = work[kkt_position_[k]];
  for (int k = nk; k < size; ++k) (*v)[qp.num_free + k - nk] = work[kkt_position_[k]];
  // G v over the kept variables holds each eliminated variable's coupling
  // (its row's entry); its own column is added once it is known. No other
  // eliminated variable has an entry in its rows, so no coupling read later
  // has been added to.
  Gv->resize(qp.Gr.rows());
  MultiplyOuter(qp.Gr, *v, nullptr, Gv->data());
  for (size_t i = 0; i < eliminated_.size(); ++i) {
    const Eliminated& e = eliminated_[i];
    const double coupling = e.row >= 0 ? (*Gv)[e.row] : 0.0;
    const double v_e = elim_rhs_[i] * elim_inv_d_[i] - elim_ratio_[i] * coupling;
    (*v)[e.var] = v_e;
    for (SparseMatrix::InnerIterator g(qp.G, e.var); g; ++g) (*Gv)[g.row()] += g.value() * v_e;
  }
}

}  // namespace trajopt::qp
