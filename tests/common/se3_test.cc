#include "engine/common/se3.h"

#include <cmath>
#include <random>

#include <gtest/gtest.h>

namespace trajopt {
namespace {

Vector6d RandomTwist(std::mt19937& rng, double max_angle) {
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  Vector6d xi;
  for (int k = 0; k < 3; ++k) xi[k] = 2.0 * u(rng);
  Eigen::Vector3d axis(u(rng), u(rng), u(rng));
  axis.normalize();
  xi.tail<3>() = axis * (max_angle * 0.5 * (1.0 + u(rng)));
  return xi;
}

TEST(Se3, SkewIsTheCrossProductMatrix) {
  const Eigen::Vector3d r(0.3, -1.2, 2.0), v(-0.7, 0.1, 0.4);
  EXPECT_NEAR((Skew(r) * v - r.cross(v)).norm(), 0.0, 1e-15);
}

TEST(Se3, So3ExpMatchesEigenAngleAxis) {
  std::mt19937 rng(7);
  for (int k = 0; k < 200; ++k) {
    const Eigen::Vector3d r = RandomTwist(rng, 3.1).tail<3>();
    const Eigen::Matrix3d expected = Eigen::AngleAxisd(r.norm(), r.normalized()).toRotationMatrix();
    EXPECT_NEAR((So3Exp(r) - expected).norm(), 0.0, 1e-13) << r.transpose();
  }
}

TEST(Se3, So3LogInvertsExpUpToPi) {
  std::mt19937 rng(11);
  for (double max_angle : {1e-9, 1e-5, 1e-3, 1.0, 3.0, M_PI - 1e-6}) {
    for (int k = 0; k < 100; ++k) {
      const Eigen::Vector3d r = RandomTwist(rng, max_angle).tail<3>();
      EXPECT_NEAR((So3Log(So3Exp(r)) - r).norm(), 0.0,
                  1e-9 * std::max(1.0, 1.0 / (M_PI - r.norm())))
          << "angle " << r.norm();
    }
  }
}

TEST(Se3, So3LogOfAHalfTurnHasAnglePiAndTheRightAxis) {
  const Eigen::Vector3d axis = Eigen::Vector3d(1.0, 2.0, -2.0).normalized();
  const Eigen::Matrix3d R = Eigen::AngleAxisd(M_PI, axis).toRotationMatrix();
  const Eigen::Vector3d r = So3Log(R);
  EXPECT_NEAR(r.norm(), M_PI, 1e-12);
  EXPECT_NEAR(std::abs(r.normalized().dot(axis)), 1.0, 1e-12);
  EXPECT_NEAR((So3Exp(r) - R).norm(), 0.0, 1e-12);
}

TEST(Se3, So3LogMatchesEigenAngleAxis) {
  std::mt19937 rng(3);
  for (int k = 0; k < 200; ++k) {
    const Eigen::Quaterniond q = Eigen::Quaterniond::UnitRandom();
    const Eigen::AngleAxisd aa(q);
    const Eigen::Vector3d r = So3Log(q.toRotationMatrix());
    const Eigen::Vector3d expected = aa.angle() * aa.axis();
    // Eigen's angle is in [0, pi] as well, so the vectors agree exactly.
    EXPECT_NEAR((r - expected).norm(), 0.0, 1e-10);
  }
  (void)rng;
}

TEST(Se3, LeftJacobianInverseIsTheInverse) {
  std::mt19937 rng(5);
  for (double max_angle : {1e-8, 1e-4, 0.5, 3.0}) {
    for (int k = 0; k < 50; ++k) {
      const Eigen::Vector3d r = RandomTwist(rng, max_angle).tail<3>();
      EXPECT_NEAR(
          (So3LeftJacobian(r) * So3LeftJacobianInverse(r) - Eigen::Matrix3d::Identity()).norm(),
          0.0, 1e-12);
    }
  }
}

TEST(Se3, ExpOfAPureTranslationIsATranslation) {
  Vector6d xi = Vector6d::Zero();
  xi.head<3>() = Eigen::Vector3d(1.0, -2.0, 3.0);
  const Eigen::Isometry3d X = Se3Exp(xi);
  EXPECT_TRUE(X.linear().isIdentity(0.0));
  EXPECT_EQ(X.translation(), xi.head<3>());
}

TEST(Se3, ExpMatchesTheMatrixExponentialSeries) {
  // exp(xi^) = sum_k (xi^)^k / k!, summed to convergence.
  std::mt19937 rng(13);
  for (int trial = 0; trial < 20; ++trial) {
    const Vector6d xi = RandomTwist(rng, 2.0);
    Eigen::Matrix4d hat = Eigen::Matrix4d::Zero();
    hat.topLeftCorner<3, 3>() = Skew(xi.tail<3>());
    hat.topRightCorner<3, 1>() = xi.head<3>();
    Eigen::Matrix4d sum = Eigen::Matrix4d::Identity(), term = Eigen::Matrix4d::Identity();
    for (int k = 1; k < 60; ++k) {
      term = term * hat / k;
      sum += term;
    }
    EXPECT_NEAR((Se3Exp(xi).matrix() - sum).norm(), 0.0, 1e-11);
  }
}

TEST(Se3, LogInvertsExpIncludingSmallAngles) {
  std::mt19937 rng(17);
  for (double max_angle : {0.0, 1e-10, 1e-6, 1e-4, 0.1, 2.0, 3.0}) {
    for (int k = 0; k < 50; ++k) {
      const Vector6d xi = RandomTwist(rng, max_angle);
      EXPECT_NEAR((Se3Log(Se3Exp(xi)) - xi).norm(), 0.0, 1e-10) << "angle " << max_angle;
    }
  }
}

TEST(Se3, ExpInvertsLogOfRandomPoses) {
  for (int k = 0; k < 100; ++k) {
    Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
    X.linear() = Eigen::Quaterniond::UnitRandom().toRotationMatrix();
    X.translation() = Eigen::Vector3d::Random() * 3.0;
    EXPECT_NEAR((Se3Exp(Se3Log(X)).matrix() - X.matrix()).norm(), 0.0, 1e-10);
  }
}

TEST(Se3, RetractPoseComposesOnTheRight) {
  std::mt19937 rng(19);
  const Vector6d pose = RandomTwist(rng, 2.0);
  const Vector6d delta = RandomTwist(rng, 0.3);
  const Eigen::Isometry3d expected = PoseToIsometry(pose) * Se3Exp(delta);
  EXPECT_NEAR((PoseToIsometry(RetractPose(pose, delta)).matrix() - expected.matrix()).norm(), 0.0,
              1e-12);
  EXPECT_NEAR((RetractPose(pose, Vector6d::Zero()) - pose).norm(), 0.0, 1e-14);
}

TEST(Se3, RetractPoseHasIdentityDerivativeAtZeroForTranslationInTheBodyFrame) {
  // d/d delta of the translation at delta = 0 is R (Eq. 36: dp/dp = R, dp/dr = 0).
  std::mt19937 rng(23);
  const Vector6d pose = RandomTwist(rng, 2.0);
  const Eigen::Matrix3d R = So3Exp(pose.tail<3>());
  const double h = 1e-7;
  for (int k = 0; k < 6; ++k) {
    Vector6d d = Vector6d::Zero();
    d[k] = h;
    const Eigen::Vector3d dp = (RetractPose(pose, d).head<3>() - pose.head<3>()) / h;
    const Eigen::Vector3d expected = k < 3 ? Eigen::Vector3d(R.col(k)) : Eigen::Vector3d::Zero();
    EXPECT_NEAR((dp - expected).norm(), 0.0, 1e-6) << "component " << k;
  }
}

}  // namespace
}  // namespace trajopt
