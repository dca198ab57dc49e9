#include "engine/qp/interior_point_solver.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <vector>

#include <fmt/format.h>
#include <Eigen/OrderingMethods>
#include <Eigen/SparseCholesky>

#include "engine/qp/band_ldlt.h"

namespace trajopt::qp {
namespace {

using Clock = std::chrono::steady_clock;
using Eigen::VectorXd;
using RowMajorMatrix = Eigen::SparseMatrix<double, Eigen::RowMajor, int>;
constexpr double kInf = std::numeric_limits<double>::infinity();
// Duals (or primal) beyond this magnitude are tested as infeasibility rays.
constexpr double kRayMagnitude = 1e4;

double InfNorm(const VectorXd& v) { return v.size() == 0 ? 0.0 : v.lpNorm<Eigen::Infinity>(); }

// The largest step in (0, 1] keeping v + a dv >= 0, for v > 0 with its
// reciprocals `inv_v`: the smallest -dv_i / v_i, inverted, bounds it.
double MaxStep(const VectorXd& inv_v, const VectorXd& dv) {
  if (dv.size() == 0) return 1.0;
  const double rate = -(dv.cwiseProduct(inv_v).minCoeff());
  return rate > 1.0 ? 1.0 / rate : 1.0;
}

// sum + (outer vector k of M)'x, summed in order: a row of a row-major M,
// or a column of a column-major M. Plain loops; Eigen's sparse-dense
// product, which goes through its evaluators, made the bounds updates of
// the benchmark QPs 9% slower in K's assembly and the Newton step's
// products.
template <typename Matrix>
double OuterDot(const Matrix& M, Eigen::Index k, const VectorXd& x, double sum = 0.0) {
  const int* index = M.innerIndexPtr();
  const double* value = M.valuePtr();
  for (int p = M.outerIndexPtr()[k]; p < M.outerIndexPtr()[k + 1]; ++p) {
    sum += value[p] * x[index[p]];
  }
  return sum;
}

// y = base + M x (base = 0 when null) for a compressed M (every matrix
// here is), by its outer vectors: M'x for a column-major M.
template <typename Matrix>
void MultiplyOuter(const Matrix& M, const VectorXd& x, const double* base, double* y) {
  for (Eigen::Index k = 0; k < M.outerSize(); ++k) y[k] = OuterDot(M, k, x, base ? base[k] : 0.0);
}

}  // namespace

Status Validate(const InteriorPointSettings& s) {
  auto bad = [](const char* field, double value, const char* rule) {
    return InvalidArgument(
        "INVALID_QP_SETTINGS",
        fmt::format("InteriorPointSettings.{} = {}; must be {}", field, value, rule));
  };
  if (!(s.eps_abs >= 0)) return bad("eps_abs", s.eps_abs, ">= 0");
  if (!(s.eps_rel >= 0)) return bad("eps_rel", s.eps_rel, ">= 0");
  if (!(s.eps_abs > 0 || s.eps_rel > 0)) return bad("eps_abs", s.eps_abs, "> 0 when eps_rel = 0");
  if (s.max_iterations < 1) return bad("max_iterations", s.max_iterations, ">= 1");
  if (!(s.step_to_boundary > 0 && s.step_to_boundary < 1)) {
    return bad("step_to_boundary", s.step_to_boundary, "in (0, 1)");
  }
  if (!(s.primal_regularization >= 0)) {
    return bad("primal_regularization", s.primal_regularization, ">= 0");
  }
  if (!(s.dual_regularization > 0)) return bad("dual_regularization", s.dual_regularization, "> 0");
  if (!(s.eps_infeasible > 0)) return bad("eps_infeasible", s.eps_infeasible, "> 0");
  if (!(s.restart_mu_fraction >= 0 && s.restart_mu_fraction < 1)) {
    return bad("restart_mu_fraction", s.restart_mu_fraction, "in [0, 1)");
  }
  if (!(s.max_band_fill >= 0)) return bad("max_band_fill", s.max_band_fill, ">= 0");
  if (s.max_kkt_terms < 1)
    return bad("max_kkt_terms", static_cast<double>(s.max_kkt_terms), ">= 1");
  return absl::OkStatus();
}

int64_t KktTermsOfRow(int64_t nonzeros, double l, double u) {
  if (nonzeros < 2 || l == u) return 0;
  return ((u < kInf ? 1 : 0) + (l > -kInf ? 1 : 0)) * nonzeros * (nonzeros + 1) / 2;
}

Status CheckKktTerms(int64_t terms, const InteriorPointSettings& settings) {
  if (terms <= settings.max_kkt_terms) return absl::OkStatus();
  return WithReason(absl::ResourceExhaustedError(fmt::format(
                        "the QP's KKT matrix would be assembled from {} terms; at most {} "
                        "(InteriorPointSettings.max_kkt_terms)",
                        terms, settings.max_kkt_terms)),
                    "QP_TOO_LARGE");
}

const char* ToString(QpStatus status) {
  switch (status) {
    case QpStatus::kSolved:
      return "solved";
    case QpStatus::kPrimalInfeasible:
      return "primal infeasible";
    case QpStatus::kDualInfeasible:
      return "dual infeasible";
    case QpStatus::kIterationLimit:
      return "iteration limit";
  }
  return "unknown";
}

struct InteriorPointSolver::Impl {
  InteriorPointSettings settings;
  bool ready = false;
  int n = 0, m = 0;
  SparseMatrix P;  // full symmetric
  VectorXd q;
  RowMajorMatrix A;  // row access for splitting
  VectorXd l, u;
  std::vector<int> row_var;  // the one variable of a single-variable row of A, or -1
  QpSolution solution;

  // The split problem of the current bounds, over the free variables. A
  // variable with exactly one single-variable equality row (SCO's start and
  // goal waypoints) is fixed: it is substituted out, so it has no column in
  // the KKT system and its row no equality dual in it (28 of K's 91 rows on
  // the T = 11 benchmark QP), and its row's dual is recovered after the solve.
  struct Fixed {
    int var = 0;
    int row = -1;     // its fixing row, set when the rows are split
    double coef = 0;  // A(row, var)
  };
  std::vector<Fixed> fixed;
  std::vector<int> free_vars;  // split variable -> variable of the problem
  int nf = 0;                  // free variables
  // Products with a matrix run over its rows (a dot product per entry of the
  // result, no scatter): A x with the row-major copy, A'y as the transpose
  // of the column-major one, P x as P'x (symmetric).
  SparseMatrix Pf, E, G;
  RowMajorMatrix Er, Gr;
  SparseMatrix PF, EF, GF;  // the columns of the fixed variables in P, E and G
  VectorXd qf, b, h;        // with the fixed variables' terms moved into them
  VectorXd fixed_value;
  double objective_offset = 0;      // the objective's part in the fixed variables alone
  std::vector<int> eq_row, in_row;  // source row of each E / G row
  std::vector<double> in_sign;      // +1: upper side (a'x <= u), -1: lower side
  std::vector<char> kinds;          // row kinds of the current split (see Split)
  bool split_ready = false;

  // A point of the Newton iteration, over the split problem.
  struct Point {
    VectorXd x, y, s, z;
  };
  Point restart;  // see InteriorPointSettings::restart_mu_fraction
  bool have_restart = false;

  // Variables eliminated from the KKT system before factorizing: those with
  // no P entry and no equality row that share at most one multi-variable G
  // row, and no such row with another eliminated variable (the l1 slacks of
  // SCO: t >= 0, t >= a'x + b). Each one's K column is its diagonal d_j plus
  // c_j g_r,kept for its row r, so it folds into the kept system as a row
  // weight w_r - c_j^2 / d_j (a Schur complement, exact), and is recovered
  // after the solve. On trajectory QPs this halves the KKT dimension.
  struct Eliminated {
    int var = 0;
    int row = -1;  // its multi-variable G row, or -1 (bounds only)
    double g = 0;  // G(row, var)
  };
  std::vector<Eliminated> eliminated;
  std::vector<int> kept_of;    // split variable -> index among the kept ones, or -1
  std::vector<int> kept_vars;  // kept index -> variable
  VectorXd row_weight;         // w with the eliminations folded in

  // K = [P + G'WG + dx I, E'; E, -de I] over the kept variables keeps one
  // sparsity pattern while the row kinds do not change (every trust-region
  // step). It is stored already permuted, in the order it is factorized in,
  // chosen once per pattern (see max_band_fill): as a band matrix in its
  // natural order (kept variables in order, each E row after the last
  // variable it names), or as Kp = perm K perm' (upper triangle) in AMD
  // order, which Eigen's LDL' factorizes in place instead of permuting a copy
  // of K at every Newton step. Its values are base + sum_r w_r * (g_ri g_rj):
  // one sparse product of the weights with the terms g_ri g_rj, gathered by
  // the entry of the stored matrix they land in.
  bool use_band = false;
  BandLdlt band;
  Eigen::SimplicialLDLT<SparseMatrix, Eigen::Upper, Eigen::NaturalOrdering<int>> ldlt;
  // Where row k of K (kept variables, then E rows) is in the stored order.
  std::vector<int> kkt_position;
  VectorXd elim_inv_d, elim_ratio;  // 1 / d_j and c_j / d_j, c_j = w_r g_rj, of the current weights
  // KktSolve's work: the right-hand side in the stored order, the
  // eliminated variables' right-hand sides, and y with their couplings.
  VectorXd kkt_work, elim_rhs, kkt_y;
  SparseMatrix Kp;
  // By stored value (band.values() or Kp's): P, the regularizations and E,
  // and the terms g_ri g_rj summed into it, by G row.
  VectorXd kp_base;
  RowMajorMatrix kkt_terms;

  // Splits the rows of l <= Ax <= u into E and G for the current bounds;
  // rebuilds E, G and the KKT pattern only when the row kinds changed.
  // True when they did not (the rows are those of the last Solve).
  bool Split();
  // b, h, qf and the fixed values for the current bounds.
  void SetRightHandSides();
  // x and y of the problem of Setup from the split problem's point `p`, but
  // for the fixing rows' duals (Run sets them).
  void Recover(const Point& p);
  void ChooseEliminated();
  void BuildKktPattern();
  // Where each row of K (kept variables, then E rows) is in K's natural
  // order: kept variables in order, each E row after the last one it names.
  std::vector<int> NaturalOrder() const;
  // Factorizes K for the weights w = z / s; false when LDL' fails.
  bool Factorize(const VectorXd& w);
  // Solves the Newton system for the right-hand side base - [G'y; 0] (base
  // over the free variables, then the equality rows; y over the G rows)
  // into v, and forms G v (over the free variables of v) into Gv.
  void KktSolve(const VectorXd& base, const VectorXd& y, VectorXd* v, VectorXd* Gv);
  // CVXOPT's starting point; false when its factorization fails.
  bool ColdStart(Point* p);
  // Newton steps from `p` to the tolerances (or a certificate, or the
  // iteration limit, a failed factorization or an iterate that is not
  // finite: kIterationLimit), adding
  // them to `iterations`; with `store_restart`, records the restart point.
  QpStatus Newton(Point* p, bool store_restart, int* iterations);
  void Run();
};

bool InteriorPointSolver::Impl::Split() {
  // Row kind bits: 1 equality, 2 finite upper side, 4 finite lower side.
  std::vector<char> new_kinds(m);
  for (int i = 0; i < m; ++i) {
    new_kinds[i] =
        l[i] == u[i] ? 1 : static_cast<char>((u[i] < kInf ? 2 : 0) | (l[i] > -kInf ? 4 : 0));
  }
  if (split_ready && new_kinds == kinds) {
    SetRightHandSides();
    return true;
  }
  kinds = std::move(new_kinds);
  split_ready = true;
  std::vector<int> fixing_rows(n, 0);
  for (int i = 0; i < m; ++i) {
    if (kinds[i] == 1 && row_var[i] >= 0) ++fixing_rows[row_var[i]];
  }
  // column[j]: the split index of a free variable j, or -1 - its fixed index.
  std::vector<int> column(n);
  fixed.clear();
  free_vars.clear();
  for (int j = 0; j < n; ++j) {
    if (fixing_rows[j] == 1) {
      column[j] = -1 - static_cast<int>(fixed.size());
      fixed.push_back(Fixed{j});
    } else {
      column[j] = static_cast<int>(free_vars.size());
      free_vars.push_back(j);
    }
  }
  nf = static_cast<int>(free_vars.size());
  const int nfix = static_cast<int>(fixed.size());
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
  eq_row.clear();
  in_row.clear();
  in_sign.clear();
  for (int i = 0; i < m; ++i) {
    auto add_row = [&](Triplets* t, Triplets* tf, int row, double sign) {
      for (RowMajorMatrix::InnerIterator it(A, i); it; ++it) {
        add(t, tf, row, static_cast<int>(it.col()), sign * it.value());
      }
    };
    if (kinds[i] == 1) {
      const int var = row_var[i];
      if (var >= 0 && column[var] < 0) {
        Fixed& f = fixed[-1 - column[var]];
        f.row = i;
        f.coef = A.coeff(i, var);
        continue;
      }
      add_row(&te, &tef, static_cast<int>(eq_row.size()), 1.0);
      eq_row.push_back(i);
      continue;
    }
    if (u[i] < kInf) {
      add_row(&tg, &tgf, static_cast<int>(in_row.size()), 1.0);
      in_row.push_back(i);
      in_sign.push_back(1.0);
    }
    if (l[i] > -kInf) {
      add_row(&tg, &tgf, static_cast<int>(in_row.size()), -1.0);
      in_row.push_back(i);
      in_sign.push_back(-1.0);
    }
  }
  for (int j = 0; j < n; ++j) {
    if (column[j] < 0) continue;
    for (SparseMatrix::InnerIterator it(P, j); it; ++it) {
      add(&tp, &tpf, column[j], static_cast<int>(it.row()), it.value());
    }
  }
  auto build = [](SparseMatrix* M, int rows, int cols, const Triplets& t) {
    M->resize(rows, cols);
    M->setFromTriplets(t.begin(), t.end());
  };
  const int me = static_cast<int>(eq_row.size());
  const int mi = static_cast<int>(in_row.size());
  build(&E, me, nf, te);
  build(&EF, me, nfix, tef);
  build(&G, mi, nf, tg);
  build(&GF, mi, nfix, tgf);
  build(&Pf, nf, nf, tp);
  build(&PF, nf, nfix, tpf);
  Er = E;
  Gr = G;
  SetRightHandSides();
  BuildKktPattern();
  return false;
}

void InteriorPointSolver::Impl::SetRightHandSides() {
  fixed_value.resize(static_cast<Eigen::Index>(fixed.size()));
  VectorXd fixed_x = VectorXd::Zero(n);
  for (size_t k = 0; k < fixed.size(); ++k) {
    fixed_value[k] = u[fixed[k].row] / fixed[k].coef;
    fixed_x[fixed[k].var] = fixed_value[k];
  }
  objective_offset = 0.5 * fixed_x.dot(P * fixed_x) + q.dot(fixed_x);
  qf.resize(nf);
  for (int k = 0; k < nf; ++k) qf[k] = q[free_vars[k]];
  qf.noalias() += PF * fixed_value;
  b.resize(static_cast<Eigen::Index>(eq_row.size()));
  for (size_t k = 0; k < eq_row.size(); ++k) b[k] = u[eq_row[k]];
  b.noalias() -= EF * fixed_value;
  h.resize(static_cast<Eigen::Index>(in_row.size()));
  for (size_t k = 0; k < in_row.size(); ++k) {
    h[k] = in_sign[k] > 0 ? u[in_row[k]] : -l[in_row[k]];
  }
  h.noalias() -= GF * fixed_value;
}

void InteriorPointSolver::Impl::ChooseEliminated() {
  eliminated.clear();
  kept_of.assign(nf, -1);
  kept_vars.clear();
  std::vector<char> row_taken(G.rows(), 0);
  for (int j = 0; j < nf; ++j) {
    bool eliminate = Pf.col(j).nonZeros() == 0 && E.col(j).nonZeros() == 0;
    Eliminated e{j, -1, 0.0};
    for (SparseMatrix::InnerIterator g(G, j); g && eliminate; ++g) {
      if (Gr.row(g.row()).nonZeros() == 1) continue;  // a bound of x_j
      eliminate = e.row < 0 && !row_taken[g.row()];
      e.row = static_cast<int>(g.row());
      e.g = g.value();
    }
    if (eliminate) {
      if (e.row >= 0) row_taken[e.row] = 1;
      eliminated.push_back(e);
    } else {
      kept_of[j] = static_cast<int>(kept_vars.size());
      kept_vars.push_back(j);
    }
  }
}

void InteriorPointSolver::Impl::BuildKktPattern() {
  ChooseEliminated();
  const int me = static_cast<int>(E.rows());
  const int nk = static_cast<int>(kept_vars.size());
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
    const int var = kept_vars[j];
    for (SparseMatrix::InnerIterator g(G, var); g; ++g) {
      for (RowMajorMatrix::InnerIterator c(Gr, g.row()); c; ++c) {
        if (c.col() >= var && kept_of[c.col()] >= 0) {
          term(kept_of[c.col()], static_cast<int>(g.row()), g.value() * c.value());
        }
      }
    }
  };
  for (int j = 0; j < nk; ++j) {
    const int var = kept_vars[j];
    const int begin = static_cast<int>(inner.size());
    auto add = [&](int i) {
      if (mark[i] == j) return;
      mark[i] = j;
      inner.push_back(i);
    };
    add(j);
    for (SparseMatrix::InnerIterator it(Pf, var); it; ++it) {
      if (it.row() >= var) add(kept_of[it.row()]);
    }
    for_each_term(j, [&](int i, int, double) { add(i); });
    for (SparseMatrix::InnerIterator it(E, var); it; ++it) add(nk + static_cast<int>(it.row()));
    std::sort(inner.begin() + begin, inner.end());
    for (int k = begin; k < static_cast<int>(inner.size()); ++k) position[inner[k]] = k;
    base.resize(inner.size(), 0.0);
    terms_of_entry.resize(inner.size(), 0);
    base[position[j]] += dx;
    for (SparseMatrix::InnerIterator it(Pf, var); it; ++it) {
      if (it.row() >= var) base[position[kept_of[it.row()]]] += it.value();
    }
    for (SparseMatrix::InnerIterator it(E, var); it; ++it) {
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
  const std::vector<int> natural = NaturalOrder();
  int half_bandwidth = 0;
  for (int j = 0; j < size; ++j) {
    for (int k = outer[j]; k < outer[j + 1]; ++k) {
      half_bandwidth = std::max(half_bandwidth, std::abs(natural[inner[k]] - natural[j]));
    }
  }
  use_band = static_cast<double>(half_bandwidth + 1) * size <=
             settings.max_band_fill * static_cast<double>(K.nonZeros());
  std::vector<int> to_kp(K.nonZeros());
  if (use_band) {
    kkt_position = natural;
    band.Resize(size, half_bandwidth);
    for (int j = 0; j < size; ++j) {
      for (int k = outer[j]; k < outer[j + 1]; ++k) {
        const int row = natural[inner[k]], column = natural[j];
        to_kp[k] = static_cast<int>(band.Position(std::max(row, column), std::min(row, column)));
      }
    }
    Kp.resize(0, 0);
  } else {
    // The AMD ordering, and where each entry of K lands in Kp: permute a
    // copy of K whose values are the entries' own indices (exact in a double).
    const SparseMatrix full = K.selfadjointView<Eigen::Lower>();
    Eigen::PermutationMatrix<Eigen::Dynamic, Eigen::Dynamic, int> inverse;
    Eigen::AMDOrdering<int>()(full, inverse);
    const Eigen::PermutationMatrix<Eigen::Dynamic, Eigen::Dynamic, int> perm = inverse.inverse();
    kkt_position.assign(perm.indices().data(), perm.indices().data() + size);
    SparseMatrix tags = K;
    for (int k = 0; k < tags.nonZeros(); ++k) tags.valuePtr()[k] = k;
    SparseMatrix permuted(size, size);
    permuted.selfadjointView<Eigen::Upper>() = tags.selfadjointView<Eigen::Lower>().twistedBy(perm);
    // The permutation leaves each column's entries unsorted; transposing
    // twice sorts them, as Eigen's sparse products expect.
    Kp = SparseMatrix(permuted.transpose()).transpose();
    for (int k = 0; k < Kp.nonZeros(); ++k) to_kp[static_cast<int>(Kp.valuePtr()[k])] = k;
    ldlt.analyzePattern(Kp);
  }
  const int num_values = static_cast<int>(use_band ? band.num_values() : Kp.nonZeros());
  kkt_work.resize(size);
  kp_base = VectorXd::Zero(num_values);
  for (int k = 0; k < K.nonZeros(); ++k) kp_base[to_kp[k]] = base[k];
  // The terms, each in the row of kkt_terms of its stored entry. They are
  // generated again column by column; an entry's terms keep the order of
  // their G rows, as a compressed row requires.
  kkt_terms.resize(num_values, G.rows());
  int* term_begin = kkt_terms.outerIndexPtr();
  std::fill(term_begin, term_begin + num_values + 1, 0);
  for (int k = 0; k < K.nonZeros(); ++k) term_begin[to_kp[k] + 1] = terms_of_entry[k];
  std::partial_sum(term_begin, term_begin + num_values + 1, term_begin);
  kkt_terms.resizeNonZeros(term_begin[num_values]);
  std::vector<int> next(term_begin, term_begin + num_values);
  for (int j = 0; j < nk; ++j) {
    for (int k = outer[j]; k < outer[j + 1]; ++k) position[inner[k]] = k;
    for_each_term(j, [&](int i, int g_row, double coef) {
      const int slot = next[to_kp[position[i]]]++;
      kkt_terms.innerIndexPtr()[slot] = g_row;
      kkt_terms.valuePtr()[slot] = coef;
    });
  }
}

std::vector<int> InteriorPointSolver::Impl::NaturalOrder() const {
  const int nk = static_cast<int>(kept_vars.size());
  const int me = static_cast<int>(E.rows());
  // Sort keys: 2 j for kept variable j, 2 j + 1 for an E row whose last
  // kept variable is j (-1 for one that names none).
  std::vector<int> key(nk + me);
  for (int j = 0; j < nk; ++j) key[j] = 2 * j;
  for (int r = 0; r < me; ++r) {
    int last = -1;
    for (RowMajorMatrix::InnerIterator it(Er, r); it; ++it) {
      last = std::max(last, kept_of[it.col()]);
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

bool InteriorPointSolver::Impl::Factorize(const VectorXd& w) {
  row_weight = w;
  elim_inv_d.resize(static_cast<Eigen::Index>(eliminated.size()));
  elim_ratio.resize(elim_inv_d.size());
  for (size_t i = 0; i < eliminated.size(); ++i) {
    const Eliminated& e = eliminated[i];
    double d = settings.primal_regularization;
    for (SparseMatrix::InnerIterator g(G, e.var); g; ++g) d += w[g.row()] * g.value() * g.value();
    const double c = e.row < 0 ? 0.0 : w[e.row] * e.g;
    elim_inv_d[i] = 1.0 / d;
    elim_ratio[i] = c / d;
    if (e.row >= 0) row_weight[e.row] -= c * elim_ratio[i];
  }
  MultiplyOuter(kkt_terms, row_weight, kp_base.data(), use_band ? band.values() : Kp.valuePtr());
  if (use_band) return band.Factorize();
  ldlt.factorize(Kp);
  return ldlt.info() == Eigen::Success;
}

void InteriorPointSolver::Impl::KktSolve(const VectorXd& base, const VectorXd& y, VectorXd* v,
                                         VectorXd* Gv) {
  const int nk = static_cast<int>(kept_vars.size());
  const int size = static_cast<int>(kkt_position.size());
  // An eliminated variable j's right-hand side is r_j = base_j - g_j'y. Its
  // Schur complement takes c_j / d_j r_j times its row's kept coefficients
  // from the kept right-hand side: as if y's entry of its row grew by
  // c_j / d_j r_j. So the kept variables' right-hand side is one product
  // with G's columns, base_k - g_k'(y + those couplings).
  kkt_y = y;
  elim_rhs.resize(static_cast<Eigen::Index>(eliminated.size()));
  for (size_t i = 0; i < eliminated.size(); ++i) {
    const Eliminated& e = eliminated[i];
    elim_rhs[i] = base[e.var] - OuterDot(G, e.var, y);
    if (e.row >= 0) kkt_y[e.row] += elim_ratio[i] * elim_rhs[i];
  }
  VectorXd& work = kkt_work;
  for (int k = 0; k < nk; ++k) {
    work[kkt_position[k]] = base[kept_vars[k]] - OuterDot(G, kept_vars[k], kkt_y);
  }
  for (int k = nk; k < size; ++k) work[kkt_position[k]] = base[nf + k - nk];
  if (use_band) {
    band.Solve(work.data());
  } else {
    ldlt.matrixL().solveInPlace(work);
    work.array() /= ldlt.vectorD().array();
    ldlt.matrixU().solveInPlace(work);
  }
  v->setZero(base.size());
  for (int k = 0; k < nk; ++k) (*v)[kept_vars[k]] = work[kkt_position[k]];
  for (int k = nk; k < size; ++k) (*v)[nf + k - nk] = work[kkt_position[k]];
  // G v over the kept variables holds each eliminated variable's coupling
  // (its row's entry); its own column is added once it is known. No other
  // eliminated variable has an entry in its rows, so no coupling read later
  // has been added to.
  Gv->resize(Gr.rows());
  MultiplyOuter(Gr, *v, nullptr, Gv->data());
  for (size_t i = 0; i < eliminated.size(); ++i) {
    const Eliminated& e = eliminated[i];
    const double coupling = e.row >= 0 ? (*Gv)[e.row] : 0.0;
    const double v_e = elim_rhs[i] * elim_inv_d[i] - elim_ratio[i] * coupling;
    (*v)[e.var] = v_e;
    for (SparseMatrix::InnerIterator g(G, e.var); g; ++g) (*Gv)[g.row()] += g.value() * v_e;
  }
}

bool InteriorPointSolver::Impl::ColdStart(Point* p) {
  // As CVXOPT's coneqp: the solution of the W = I system minimizes
  // 0.5 x'Px + q'x + 0.5 |Gx - h|^2 subject to Ex = b, and z = Gx - h then
  // balances the cost gradient (Px + q + E'y + G'z = 0), so the duals start
  // at the scale of the costs (the l1 penalties of SCO reach 1e5) instead of
  // climbing there over many Newton steps. s = -z; each is shifted into the
  // positive orthant when it is not strictly inside.
  const int me = static_cast<int>(E.rows());
  if (!Factorize(VectorXd::Ones(G.rows()))) return false;
  VectorXd base(nf + me);
  base.head(nf) = -qf;
  base.tail(me) = b;
  VectorXd v, Gx;
  KktSolve(base, -h, &v, &Gx);
  p->x = v.head(nf);
  p->y = v.tail(me);
  p->z = Gx - h;
  p->s = -p->z;
  auto shift_inside = [](VectorXd* v) {
    if (v->size() == 0) return;
    const double t = -v->minCoeff();
    if (t >= -1e-8 * std::max(1.0, InfNorm(*v))) v->array() += 1.0 + t;
  };
  shift_inside(&p->s);
  shift_inside(&p->z);
  return true;
}

QpStatus InteriorPointSolver::Impl::Newton(Point* p, bool store_restart, int* iterations) {
  const int me = static_cast<int>(E.rows());
  const int mi = static_cast<int>(G.rows());
  const InteriorPointSettings& st = settings;
  VectorXd &x = p->x, &y = p->y, &s = p->s, &z = p->z;
  const double q_norm = InfNorm(qf);
  const double h_norm = std::max(InfNorm(h), InfNorm(b));
  double restart_mu = 0;  // store_restart: the first iterate below it is the restart point
  // The step's vectors, allocated once per call.
  VectorXd Px(nf), Gx(mi), Gtz(nf), Ety(nf), r_d(nf), r_e(me), r_i(mi), w(mi), inv_s(mi), inv_z(mi);
  VectorXd base(nf + me), c_over_s(mi), wr(mi), scratch(mi), v(nf + me), dz(mi), ds(mi), Gdx(mi);
  // G x is carried along with x (G x + a G dx, G dx from the direction);
  // the rounding this adds is ~1e-16 of |G x| per step.
  MultiplyOuter(Gr, x, nullptr, Gx.data());
  for (int k = 0;; ++k) {
    MultiplyOuter(Pf, x, nullptr, Px.data());
    MultiplyOuter(E, y, nullptr, Ety.data());
    MultiplyOuter(Er, x, nullptr, r_e.data());
    r_e -= b;
    r_i = Gx + s - h;
    const double sz_sum = s.dot(z);
    const double mu = mi > 0 ? sz_sum / mi : 0.0;
    if (store_restart) {
      if (k == 0) {
        restart_mu = st.restart_mu_fraction * mu;
      } else if (!have_restart && mu < restart_mu) {
        restart = *p;
        have_restart = true;
      }
    }
    const double max_complementarity = mi > 0 ? s.cwiseProduct(z).maxCoeff() : 0.0;
    const double objective = 0.5 * x.dot(Px) + qf.dot(x) + objective_offset;
    // A step that overflowed (data near 1e300) leaves no iterate to go on from.
    if (!std::isfinite(objective) || !std::isfinite(sz_sum)) return QpStatus::kIterationLimit;
    // The residuals' norms are taken only once the gap is met, which on the
    // benchmark QPs is the last test to pass: eight passes over the vectors
    // saved in most steps, and the dual residual's product G'z (the
    // direction does not need it).
    auto dual_ok = [&] {
      MultiplyOuter(G, z, nullptr, Gtz.data());
      r_d = Px + qf + Ety + Gtz;
      const double scale = std::max({q_norm, InfNorm(Px), InfNorm(Gtz), InfNorm(Ety)});
      return InfNorm(r_d) <= st.eps_abs + st.eps_rel * scale;
    };
    auto primal_ok = [&] {
      const double scale = std::max({h_norm, InfNorm(Gx), InfNorm(s)});
      return std::max(InfNorm(r_e), InfNorm(r_i)) <= st.eps_abs + st.eps_rel * scale;
    };
    const bool gap_ok =
        max_complementarity <= st.eps_abs + st.eps_rel * std::max(1.0, std::abs(objective));
    if (gap_ok && dual_ok() && primal_ok()) return QpStatus::kSolved;
    // Infeasibility rays: growing duals with G'z + E'y ~ 0 and h'z + b'y < 0
    // (primal), or a growing x with Px ~ 0, q'x < 0, Ex ~ 0, Gx <= 0 (dual).
    const double dual_size = std::max(InfNorm(z), InfNorm(y));
    if (dual_size > kRayMagnitude) {
      const double tol = st.eps_infeasible * dual_size;
      MultiplyOuter(G, z, nullptr, Gtz.data());
      if (InfNorm(Gtz + Ety) <= tol && h.dot(z) + b.dot(y) < -tol) {
        return QpStatus::kPrimalInfeasible;
      }
    }
    const double x_size = InfNorm(x);
    if (x_size > kRayMagnitude) {
      const double tol = st.eps_infeasible * x_size;
      if (InfNorm(Px) <= tol && qf.dot(x) < -tol && InfNorm(r_e + b) <= tol &&
          (mi == 0 || Gx.maxCoeff() <= tol)) {
        return QpStatus::kDualInfeasible;
      }
    }
    if (k == st.max_iterations) return QpStatus::kIterationLimit;

    inv_s = s.cwiseInverse();
    inv_z = z.cwiseInverse();
    w = z.cwiseProduct(inv_s);
    if (!Factorize(w)) return QpStatus::kIterationLimit;
    // The direction for the complementarity target s z + c: dx, dy in v,
    // ds = -(r_i + G dx) and dz = W (r_i + G dx) - z - c / s. The
    // right-hand side -r_d - G'(W r_i - z - c / s) is
    // base - G'(W r_i - c / s), where base = G'z - r_d = -(P x + q + E'y)
    // (and -r_e for the equality rows) is the same for the predictor (c = 0)
    // and the corrector.
    base.head(nf) = -(Px + qf + Ety);
    base.tail(me) = -r_e;
    wr = w.cwiseProduct(r_i);
    auto direction = [&](bool corrector) {
      if (corrector) scratch = wr - c_over_s;
      KktSolve(base, corrector ? scratch : wr, &v, &Gdx);
      ds = -(r_i + Gdx);
      dz = -w.cwiseProduct(ds) - z;
      if (corrector) dz -= c_over_s;
    };
    // Predictor (affine scaling), then Mehrotra's centring corrector with
    // c = ds dz - sigma mu.
    direction(false);
    double a_aff = std::min(MaxStep(inv_s, ds), MaxStep(inv_z, dz));
    double sigma = 0.0;
    if (mi > 0) {
      const double mu_aff = (s + a_aff * ds).dot(z + a_aff * dz) / mi;
      sigma = std::pow(mu_aff / mu, 3);
      c_over_s = (ds.cwiseProduct(dz).array() - sigma * mu) * inv_s.array();
      direction(true);
    }
    const double a =
        std::min(1.0, st.step_to_boundary * std::min(MaxStep(inv_s, ds), MaxStep(inv_z, dz)));
    x += a * v.head(nf);
    Gx += a * Gdx;
    y += a * v.tail(me);
    z += a * dz;
    s += a * ds;
    ++*iterations;
  }
}

void InteriorPointSolver::Impl::Run() {
  const auto t0 = Clock::now();
  QpSolution& sol = solution;
  sol = QpSolution{};
  const bool same_rows = Split();
  Point p;
  if (same_rows && have_restart) {
    p = restart;
    sol.status = Newton(&p, /*store_restart=*/false, &sol.iterations);
  }
  if (sol.status != QpStatus::kSolved) {
    have_restart = false;
    if (ColdStart(&p)) {
      sol.status = Newton(&p, settings.restart_mu_fraction > 0, &sol.iterations);
    } else {  // no Newton step was possible: report x = 0 at the iteration limit
      const Eigen::Index mi = G.rows();
      p = Point{VectorXd::Zero(nf), VectorXd::Zero(E.rows()), VectorXd::Zero(mi),
                VectorXd::Zero(mi)};
    }
  }
  Recover(p);
  const VectorXd Ax = A * sol.x;
  const VectorXd Px = P * sol.x;
  VectorXd dual = A.transpose() * sol.y;  // the fixing rows' duals are still 0
  dual += Px + q;
  if (sol.status != QpStatus::kDualInfeasible) {
    // A fixing row's dual zeroes its variable's entry of Px + q + A'y (of
    // A'y for a primal ray, whose x = 0 and Px = 0).
    for (const Fixed& f : fixed) {
      const double entry =
          sol.status == QpStatus::kPrimalInfeasible ? dual[f.var] - q[f.var] : dual[f.var];
      sol.y[f.row] = -entry / f.coef;
      dual[f.var] += f.coef * sol.y[f.row];
    }
  }
  sol.primal_residual = InfNorm(Ax - Ax.cwiseMax(l).cwiseMin(u));
  sol.dual_residual = InfNorm(dual);
  sol.objective = sol.status == QpStatus::kSolved ? 0.5 * sol.x.dot(Px) + q.dot(sol.x)
                                                  : std::numeric_limits<double>::quiet_NaN();
  sol.solve_time = Clock::now() - t0;
}

void InteriorPointSolver::Impl::Recover(const Point& p) {
  QpSolution& sol = solution;
  sol.x = VectorXd::Zero(n);
  sol.y = VectorXd::Zero(m);
  if (sol.status == QpStatus::kDualInfeasible) {  // the ray, normalized; y = 0
    const double size = InfNorm(p.x);
    for (int k = 0; k < nf; ++k) sol.x[free_vars[k]] = p.x[k] / size;
    return;
  }
  if (sol.status != QpStatus::kPrimalInfeasible) {  // else x = 0 and y is the ray
    for (int k = 0; k < nf; ++k) sol.x[free_vars[k]] = p.x[k];
    for (size_t k = 0; k < fixed.size(); ++k) sol.x[fixed[k].var] = fixed_value[k];
  }
  for (size_t i = 0; i < eq_row.size(); ++i) sol.y[eq_row[i]] += p.y[i];
  for (size_t i = 0; i < in_row.size(); ++i) sol.y[in_row[i]] += in_sign[i] * p.z[i];
}

InteriorPointSolver::InteriorPointSolver() : impl_(std::make_unique<Impl>()) {}
InteriorPointSolver::~InteriorPointSolver() = default;
InteriorPointSolver::InteriorPointSolver(InteriorPointSolver&&) noexcept = default;
InteriorPointSolver& InteriorPointSolver::operator=(InteriorPointSolver&&) noexcept = default;

Status InteriorPointSolver::Setup(const QpProblem& problem, const InteriorPointSettings& settings) {
  impl_->ready = false;
  TRAJOPT_RETURN_IF_ERROR(Validate(problem));
  TRAJOPT_RETURN_IF_ERROR(Validate(settings));
  const int m = problem.num_constraints();
  std::vector<int64_t> row_nonzeros(m, 0);
  for (int j = 0; j < problem.A.outerSize(); ++j) {
    for (SparseMatrix::InnerIterator it(problem.A, j); it; ++it) ++row_nonzeros[it.row()];
  }
  int64_t kkt_terms = 0;
  for (int i = 0; i < m; ++i) {
    kkt_terms += KktTermsOfRow(row_nonzeros[i], problem.l[i], problem.u[i]);
  }
  TRAJOPT_RETURN_IF_ERROR(CheckKktTerms(kkt_terms, settings));
  Impl& s = *impl_;
  s.settings = settings;
  s.n = problem.num_variables();
  s.m = m;
  // Full symmetric P from its upper triangle.
  const SparseMatrix upper = problem.P.triangularView<Eigen::Upper>();
  const SparseMatrix strict = problem.P.triangularView<Eigen::StrictlyUpper>();
  s.P = upper + SparseMatrix(strict.transpose());
  s.q = problem.q;
  s.A = problem.A;
  s.row_var.assign(s.m, -1);
  for (int i = 0; i < s.m; ++i) {
    RowMajorMatrix::InnerIterator it(s.A, i);
    if (!it || it.value() == 0) continue;
    const int var = static_cast<int>(it.col());
    if (!++it) s.row_var[i] = var;
  }
  s.l = problem.l;
  s.u = problem.u;
  s.split_ready = false;  // a new A: the next Solve rebuilds the split and the KKT pattern
  s.ready = true;
  return absl::OkStatus();
}

Status InteriorPointSolver::UpdateBounds(const VectorXd& l, const VectorXd& u) {
  Impl& s = *impl_;
  if (!s.ready) return FailedPrecondition("QP_NOT_SET_UP", "UpdateBounds before Setup");
  if (l.size() != s.m || u.size() != s.m) {
    return InvalidArgument("INVALID_QP",
                           fmt::format("UpdateBounds: l and u must have {} entries", s.m));
  }
  for (int i = 0; i < s.m; ++i) {
    if (std::isnan(l[i]) || std::isnan(u[i]) || l[i] > u[i]) {
      return InvalidArgument(
          "INVALID_QP", fmt::format("UpdateBounds: l[{0}] = {1} > u[{0}] = {2}", i, l[i], u[i]));
    }
  }
  s.l = l;
  s.u = u;
  return absl::OkStatus();
}

const QpSolution& InteriorPointSolver::Solve() {
  if (!impl_->ready) {
    impl_->solution = QpSolution{};
    return impl_->solution;
  }
  impl_->Run();
  return impl_->solution;
}

StatusOr<QpSolution> SolveQp(const QpProblem& problem, const InteriorPointSettings& settings) {
  InteriorPointSolver solver;
  TRAJOPT_RETURN_IF_ERROR(solver.Setup(problem, settings));
  return solver.Solve();
}

}  // namespace trajopt::qp
