#pragma once
// A convex quadratic program in the OSQP form
//
//   minimize    0.5 x'Px + q'x
//   subject to  l <= Ax <= u
//
// with P symmetric positive semidefinite and A sparse. Equality rows have
// l_i == u_i; variable bounds are rows of A (an identity block), exactly as in
// OSQP; a row with l_i = -inf and u_i = +inf is free. This header knows
// nothing about robots or about the SCO layer that builds these problems.

#include <Eigen/Core>
#include <Eigen/SparseCore>

#include "engine/common/status.h"

namespace trajopt::qp {

using SparseMatrix = Eigen::SparseMatrix<double, Eigen::ColMajor, int>;

struct QpProblem {
  // n x n, symmetric positive semidefinite. Only the upper triangle (with the
  // diagonal) is read, so passing either the full matrix or its upper part
  // gives the same problem.
  SparseMatrix P;
  Eigen::VectorXd q;  // n
  SparseMatrix A;     // m x n
  Eigen::VectorXd l;  // m, entries may be -infinity
  Eigen::VectorXd u;  // m, entries may be +infinity; l <= u element-wise

  int num_variables() const { return static_cast<int>(q.size()); }
  int num_constraints() const { return static_cast<int>(l.size()); }
};

// Checks sizes, finiteness of P, q, A, and l <= u with no NaN. Errors carry
// the reason "INVALID_QP" and name the field, e.g.
// "QpProblem.l[3] = 2 > QpProblem.u[3] = 1".
Status Validate(const QpProblem& problem);

// The objective 0.5 x'Px + q'x, reading P's upper triangle only.
double Objective(const QpProblem& problem, const Eigen::VectorXd& x);

}  // namespace trajopt::qp
