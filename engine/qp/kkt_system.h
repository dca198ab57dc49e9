#pragma once
// The second phase of the interior-point solver (interior_point_solver.h):
// the Newton system of the split problem (presolve.h), reduced to x and the
// equality duals, for the row weights W = Z / S of the current iterate:
//
//   K = [P + G' W G + dx I    E'  ]
//       [E                  -de I ]
//
// Analyze computes its pattern and the order it is factorized in when the
// row kinds change; every Newton step factorizes it anew for its weights.

#include <vector>

#include <Eigen/Core>
#include <Eigen/OrderingMethods>
#include <Eigen/SparseCholesky>

#include "engine/qp/band_ldlt.h"
#include "engine/qp/interior_point_solver.h"
#include "engine/qp/presolve.h"

namespace trajopt::qp {

// Every call takes the split problem of the last Analyze, which must not have
// changed its rows since (its right-hand sides may).
class KktSystem {
 public:
  // The pattern of K, the variables eliminated from it and the order it is
  // stored in, for the rows of `qp`, with the regularizations dx, de and
  // the choice of LDL' (max_band_fill) of `settings`.
  void Analyze(const SplitQp& qp, const InteriorPointSettings& settings);
  // Factorizes K for the weights w = z / s; false when LDL' fails.
  bool Factorize(const SplitQp& qp, const Eigen::VectorXd& w);
  // Solves the Newton system for the right-hand side base - [G'y; 0] (base
  // over the free variables, then the equality rows; y over the G rows)
  // into v, and forms G v (over the free variables of v) into Gv.
  void Solve(const SplitQp& qp, const Eigen::VectorXd& base, const Eigen::VectorXd& y,
             Eigen::VectorXd* v, Eigen::VectorXd* Gv);

 private:
  void ChooseEliminated(const SplitQp& qp);
  // Where each row of K (kept variables, then E rows) is in K's natural
  // order: kept variables in order, each E row after the last one it names.
  std::vector<int> NaturalOrder(const SplitQp& qp) const;

  double primal_regularization_ = 0;  // dx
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
  std::vector<Eliminated> eliminated_;
  std::vector<int> kept_of_;    // split variable -> index among the kept ones, or -1
  std::vector<int> kept_vars_;  // kept index -> variable
  Eigen::VectorXd row_weight_;  // w with the eliminations folded in

  // K over the kept variables keeps one sparsity pattern while the row kinds
  // do not change (every trust-region step). It is stored already permuted,
  // in the order it is factorized in, chosen once per pattern (see
  // max_band_fill): as a band matrix in its natural order (kept variables in
  // order, each E row after the last variable it names), or as
  // Kp = perm K perm' (upper triangle) in AMD order, which Eigen's LDL'
  // factorizes in place instead of permuting a copy of K at every Newton
  // step. Its values are base + sum_r w_r * (g_ri g_rj): one sparse product
  // of the weights with the terms g_ri g_rj, gathered by the entry of the
  // stored matrix they land in.
  bool use_band_ = false;
  BandLdlt band_;
  Eigen::SimplicialLDLT<SparseMatrix, Eigen::Upper, Eigen::NaturalOrdering<int>> ldlt_;
  // Where row k of K (kept variables, then E rows) is in the stored order.
  std::vector<int> kkt_position_;
  // 1 / d_j and c_j / d_j, c_j = w_r g_rj, of the current weights.
  Eigen::VectorXd elim_inv_d_, elim_ratio_;
  // Solve's work: the right-hand side in the stored order, the eliminated
  // variables' right-hand sides, and y with their couplings.
  Eigen::VectorXd kkt_work_, elim_rhs_, kkt_y_;
  SparseMatrix Kp_;
  // By stored value (band_.values() or Kp_'s): P, the regularizations and E,
  // and the terms g_ri g_rj summed into it, by G row.
  Eigen::VectorXd kp_base_;
  RowMajorMatrix kkt_terms_;
};

}  // namespace trajopt::qp
