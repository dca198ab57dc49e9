#pragma once
// LDL' without pivoting of a symmetric band matrix, in place: the
// interior-point solver's factorization of KKT matrices whose natural order
// is already banded (a trajectory QP's K is block tridiagonal over its time
// steps). Eigen's SimplicialLDLT, made for any pattern, follows the
// elimination tree entry by entry; the band needs no index at all. Under
// perf, on the bounds updates of the T = 11 benchmark QP (63 x 63,
// half-bandwidth 7), it factorizes in half of SimplicialLDLT's time.
//
// Without pivoting, it is for matrices that LDL' factorizes in any order:
// positive definite or quasi-definite ones, as the solver's K is.
//
// Why not LAPACK (liblapack-dev): its band factorizations are Cholesky for
// positive definite bands (dpbtrf), which K with equality rows is not, and
// LU with row pivoting (dgbtrf), twice the work. On a 63 x 63 band of
// half-bandwidth 7 (the T = 11 benchmark's K), Debian's dpbtrf took 1.8 us
// and this LDL' 1.14 us, in one process (best of 7 rounds each).
//
// Storage: the lower band by columns, entry (i, j) with j <= i <= j + b at
// values()[j * (b + 1) + i - j], b the half-bandwidth; positions of the band
// outside the matrix (i >= size) are unused.

#include <cstdint>
#include <vector>

namespace trajopt::qp {

class BandLdlt {
 public:
  // A size x size matrix of half-bandwidth `half_bandwidth`, all zero.
  void Resize(int size, int half_bandwidth);

  // Where entry (i, j), j <= i <= j + half_bandwidth, is in values().
  int64_t Position(int i, int j) const {
    return static_cast<int64_t>(j) * (half_bandwidth_ + 1) + (i - j);
  }
  double* values() { return values_.data(); }
  int64_t num_values() const { return static_cast<int64_t>(values_.size()); }

  // Replaces the matrix in values() by its factors (L below the diagonal,
  // 1 / D on it). False when a pivot is zero or not finite; values() is
  // then meaningless until it is filled again.
  bool Factorize();
  // x <- K^-1 x, with the factors of the last successful Factorize.
  void Solve(double* x) const;

 private:
  int size_ = 0;
  int half_bandwidth_ = 0;
  std::vector<double> values_;
};

}  // namespace trajopt::qp
