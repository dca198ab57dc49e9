#include "engine/qp/band_ldlt.h"

#include <cmath>
#include <limits>
#include <random>

#include <gtest/gtest.h>
#include <Eigen/Dense>

namespace trajopt::qp {
namespace {

// A random symmetric matrix of half-bandwidth b whose diagonal entries
// dominate their rows, positive before row `negative_from` and negative from
// it on: LDL' factorizes it without pivoting.
Eigen::MatrixXd RandomBandMatrix(int n, int b, int negative_from, std::uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> uniform(-1.0, 1.0);
  Eigen::MatrixXd K = Eigen::MatrixXd::Zero(n, n);
  for (int j = 0; j < n; ++j) {
    for (int i = j + 1; i <= std::min(n - 1, j + b); ++i) K(i, j) = K(j, i) = uniform(rng);
  }
  for (int i = 0; i < n; ++i) {
    const double dominant = K.row(i).cwiseAbs().sum() + 1.0;
    K(i, i) = i < negative_from ? dominant : -dominant;
  }
  return K;
}

void Fill(const Eigen::MatrixXd& K, int b, BandLdlt* ldlt) {
  ldlt->Resize(static_cast<int>(K.rows()), b);
  for (int j = 0; j < K.cols(); ++j) {
    for (int i = j; i <= std::min<int>(static_cast<int>(K.rows()) - 1, j + b); ++i) {
      ldlt->values()[ldlt->Position(i, j)] = K(i, j);
    }
  }
}

void ExpectSolves(const Eigen::MatrixXd& K, int b) {
  BandLdlt ldlt;
  Fill(K, b, &ldlt);
  ASSERT_TRUE(ldlt.Factorize());
  const Eigen::VectorXd rhs = Eigen::VectorXd::LinSpaced(K.rows(), -1.0, 2.0);
  Eigen::VectorXd x = rhs;
  ldlt.Solve(x.data());
  const Eigen::VectorXd reference = K.partialPivLu().solve(rhs);
  EXPECT_LE((x - reference).lpNorm<Eigen::Infinity>(), 1e-12 * reference.lpNorm<Eigen::Infinity>());
  EXPECT_LE((K * x - rhs).lpNorm<Eigen::Infinity>(), 1e-12 * rhs.lpNorm<Eigen::Infinity>());
}

TEST(BandLdlt, SolvesAPositiveDefiniteBandSystem) {
  ExpectSolves(RandomBandMatrix(40, 5, 40, 1), 5);
}

// K = [A B'; B -C] with A, C positive definite, as the interior-point
// solver's KKT matrix is with equality rows.
TEST(BandLdlt, SolvesAQuasiDefiniteBandSystem) { ExpectSolves(RandomBandMatrix(40, 6, 30, 2), 6); }

TEST(BandLdlt, SolvesDiagonalAndDenseSystems) {
  ExpectSolves(RandomBandMatrix(7, 0, 7, 3), 0);
  ExpectSolves(RandomBandMatrix(1, 0, 1, 4), 0);
  ExpectSolves(RandomBandMatrix(9, 8, 9, 5), 8);  // the band is the whole matrix
}

TEST(BandLdlt, ReportsAZeroOrNonFinitePivot) {
  BandLdlt ldlt;
  ldlt.Resize(2, 1);
  ldlt.values()[ldlt.Position(1, 0)] = 1.0;  // [0 1; 1 0] needs pivoting
  ldlt.values()[ldlt.Position(1, 1)] = 0.0;
  EXPECT_FALSE(ldlt.Factorize());
  ldlt.Resize(2, 1);
  ldlt.values()[ldlt.Position(0, 0)] = 1.0;
  ldlt.values()[ldlt.Position(1, 0)] = std::numeric_limits<double>::infinity();
  ldlt.values()[ldlt.Position(1, 1)] = 1.0;
  EXPECT_FALSE(ldlt.Factorize());  // the second pivot is 1 - inf^2
}

}  // namespace
}  // namespace trajopt::qp
