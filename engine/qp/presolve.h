#pragma once
// The first phase of the interior-point solver (interior_point_solver.h):
// the QP of Setup, rows l <= Ax <= u, split by kind for the current bounds
// into the form the Newton loop solves,
//
//   minimize 0.5 x'Px + q'x + objective_offset
//   s.t.     E x = b                (rows with l == u)
//            G x + s = h, s >= 0    (each finite side of the other rows),
//
// over the free variables, and the way back from its solution (postsolve).
// A variable with exactly one single-variable equality row (SCO's start and
// goal waypoints) is fixed: it is substituted out, so it has no column in
// the KKT system and its row no equality dual in it (28 of K's 91 rows on
// the T = 11 benchmark QP), and its row's dual is recovered after the solve.

#include <vector>

#include <Eigen/Core>

#include "engine/qp/qp_problem.h"
#include "engine/qp/qp_solver.h"
#include "engine/qp/sparse_products.h"

namespace trajopt::qp {

// The split problem of the current bounds.
struct SplitQp {
  int num_free = 0;  // free variables: the columns of P, E and G
  // Products with a matrix run over its rows (a dot product per entry of the
  // result, no scatter): E x and G x with the row-major copies Er and Gr,
  // E'y and G'z as the transposes of the column-major ones, P x as P'x
  // (symmetric).
  SparseMatrix P, E, G;
  RowMajorMatrix Er, Gr;
  Eigen::VectorXd q, b, h;      // with the fixed variables' terms moved into them
  double objective_offset = 0;  // the objective's part in the fixed variables alone
};

class Presolve {
 public:
  // Takes `problem` (validated); the next Split splits its rows anew.
  void Reset(const QpProblem& problem);
  // New bounds of the same rows (validated).
  void SetBounds(const Eigen::VectorXd& l, const Eigen::VectorXd& u);

  // Splits the rows for the current bounds into split(); rebuilds its
  // matrices only when the row kinds changed. True when they did not (the
  // rows are those of the last Split).
  bool Split();
  const SplitQp& split() const { return split_; }

  // Fills solution->x, y, the residuals and the objective of the problem of
  // Reset from the split problem's x, y (equality duals) and z (inequality
  // duals), for solution->status as the solve left it: a ray for
  // kDualInfeasible (x, normalized) and kPrimalInfeasible (y, with x = 0).
  void Postsolve(const Eigen::VectorXd& x, const Eigen::VectorXd& y, const Eigen::VectorXd& z,
                 QpSolution* solution) const;

 private:
  // b, h, q and the fixed values for the current bounds.
  void SetRightHandSides();
  // x and y of the problem of Reset, but for the fixing rows' duals.
  void Recover(const Eigen::VectorXd& x, const Eigen::VectorXd& y, const Eigen::VectorXd& z,
               QpSolution* solution) const;

  int n_ = 0, m_ = 0;
  SparseMatrix P_;  // full symmetric
  Eigen::VectorXd q_;
  RowMajorMatrix A_;  // row access for splitting
  Eigen::VectorXd l_, u_;
  std::vector<int> row_var_;  // the one variable of a single-variable row of A, or -1

  struct Fixed {
    int var = 0;
    int row = -1;     // its fixing row, set when the rows are split
    double coef = 0;  // A(row, var)
  };
  std::vector<Fixed> fixed_;
  std::vector<int> free_vars_;  // split variable -> variable of the problem
  SparseMatrix PF_, EF_, GF_;   // the columns of the fixed variables in P, E and G
  Eigen::VectorXd fixed_value_;
  std::vector<int> eq_row_, in_row_;  // source row of each E / G row
  std::vector<double> in_sign_;       // +1: upper side (a'x <= u), -1: lower side
  std::vector<char> kinds_;           // row kinds of the current split (see Split)
  bool split_ready_ = false;
  SplitQp split_;
};

}  // namespace trajopt::qp
