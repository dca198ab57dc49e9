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
  const double* v = values_.data();
  // Each x_j is a dot product with the x_i just found, summed from the
  // farthest one in: x_j then waits on its neighbour's multiply and
  // subtract only, where updating the entries below after each x_j would
  // chain a store and a load per entry.
  // L y = x, by rows of L (entries b apart in values(): L(j, j - r) is at
  // Position(j, j) - r b).
  for (int j = 1; j < size_; ++j) {
    const double* row = v + Position(j, j);
    double sum = x[j];
    for (int r = std::min(b, j); r >= 1; --r) sum -= row[-r * b] * x[j - r];
    x[j] = sum;
  }
  // L' x = D^-1 y, by columns of L.
  for (int j = size_ - 1; j >= 0; --j) {
    const double* column = v + Position(j, j);
    double sum = x[j] * column[0];
    for (int r = std::min(b, size_ - 1 - j); r >= 1; --r) sum -= column[r] * x[j + r];
    x[j] = sum;
  }
}

}  // namespace trajopt::qp
