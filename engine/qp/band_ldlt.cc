#include "engine/qp/band_ldlt.h"

#include <algorithm>
#include <cmath>

namespace trajopt::qp {

void BandLdlt::Resize(int size, int half_bandwidth) {
  size_ = size;
  half_bandwidth_ = half_bandwidth;
  values_.assign(static_cast<size_t>(size) * (half_bandwidth + 1), 0.0);
}

bool BandLdlt::Factorize() {
  const int b = half_bandwidth_;
  for (int j = 0; j < size_; ++j) {
    // Column j holds d_j and d_j l_rj; each later column c of the band
    // loses d_j l_rj l_cj (a right-looking update, contiguous in r).
    double* column = values_.data() + Position(j, j);
    const double d = column[0];
    if (d == 0 || !std::isfinite(d)) return false;
    const double inv_d = 1.0 / d;
    const int length = std::min(b, size_ - 1 - j);
    for (int c = 1; c <= length; ++c) {
      const double l_cj = column[c] * inv_d;
      double* target = values_.data() + Position(j + c, j + c) - c;  // target[r] = K(j + r, j + c)
      for (int r = c; r <= length; ++r) target[r] -= column[r] * l_cj;
    }
    for (int r = 1; r <= length; ++r) column[r] *= inv_d;
    column[0] = inv_d;
  }
  return true;
}

void BandLdlt::Solve(double* x) const {
  const int b = half_bandwidth_;
  // L y = x, column by column.
  for (int j = 0; j < size_; ++j) {
    const double* column = values_.data() + Position(j, j);
    const double x_j = x[j];
    const int length = std::min(b, size_ - 1 - j);
    for (int r = 1; r <= length; ++r) x[j + r] -= column[r] * x_j;
  }
  for (int j = 0; j < size_; ++j) x[j] *= values_[Position(j, j)];
  // L' x = y, column by column of L' (row k of L, entries b apart in
  // values()): each x_k, once final, is removed from the rows above it.
  for (int k = size_ - 1; k > 0; --k) {
    const double x_k = x[k];
    const double* row = values_.data() + Position(k, k);  // row[-r * b] = L(k, k - r)
    const int length = std::min(b, k);
    for (int r = 1; r <= length; ++r) x[k - r] -= row[-r * b] * x_k;
  }
}

}  // namespace trajopt::qp
