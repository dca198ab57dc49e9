#include "engine/common/se3.h"

#include <algorithm>
#include <cmath>

namespace trajopt {
namespace {

// Below this angle the closed forms lose precision (they divide by theta^k)
// and their Taylor series are exact to double precision.
constexpr double kSmallAngle = 1e-4;

Eigen::Vector3d Vee(const Eigen::Matrix3d& S) { return {S(2, 1), S(0, 2), S(1, 0)}; }

}  // namespace

Eigen::Matrix3d Skew(const Eigen::Vector3d& r) {
  Eigen::Matrix3d S;
  S << 0, -r.z(), r.y(), r.z(), 0, -r.x(), -r.y(), r.x(), 0;
  return S;
}

Eigen::Matrix3d So3Exp(const Eigen::Vector3d& r) {
  const double theta2 = r.squaredNorm();
  const double theta = std::sqrt(theta2);
  // Eq. 9 with [r]/|r| sin|r| = a [r] and [r]^2/|r|^2 (1 - cos|r|) = b [r]^2.
  double a, b;
  if (theta < kSmallAngle) {
    a = 1.0 - theta2 / 6.0;
    b = 0.5 - theta2 / 24.0;
  } else {
    a = std::sin(theta) / theta;
    b = (1.0 - std::cos(theta)) / theta2;
  }
  const Eigen::Matrix3d S = Skew(r);
  return Eigen::Matrix3d::Identity() + a * S + b * S * S;
}

Eigen::Vector3d So3Log(const Eigen::Matrix3d& R) {
  // Eq. 31, with theta from atan2 (accurate at both ends, unlike arccos).
  const Eigen::Vector3d v = 0.5 * Vee(R - R.transpose());  // sin(theta) * axis
  const double sin_theta = v.norm();
  const double cos_theta = std::clamp(0.5 * (R.trace() - 1.0), -1.0, 1.0);
  const double theta = std::atan2(sin_theta, cos_theta);
  if (theta < kSmallAngle) return (1.0 + theta * theta / 6.0) * v;
  if (theta < M_PI - 1e-3) return theta / sin_theta * v;
  // Near pi, v ~ 0 carries no axis: use (R + R')/2 = I cos + (1 - cos) w w'.
  const Eigen::Matrix3d W =
      (0.5 * (R + R.transpose()) - cos_theta * Eigen::Matrix3d::Identity()) / (1.0 - cos_theta);
  int k = 0;
  W.diagonal().maxCoeff(&k);
  Eigen::Vector3d axis = W.col(k) / std::sqrt(W(k, k));
  axis.normalize();
  if (axis.dot(v) < 0) axis = -axis;
  return theta * axis;
}

Eigen::Matrix3d So3LeftJacobian(const Eigen::Vector3d& r) {
  // Eq. 10: A = I + [r]/|r|^2 (1 - cos|r|) + [r]^2/|r|^3 (|r| - sin|r|).
  const double theta2 = r.squaredNorm();
  const double theta = std::sqrt(theta2);
  double b, c;
  if (theta < kSmallAngle) {
    b = 0.5 - theta2 / 24.0;
    c = 1.0 / 6.0 - theta2 / 120.0;
  } else {
    b = (1.0 - std::cos(theta)) / theta2;
    c = (theta - std::sin(theta)) / (theta2 * theta);
  }
  const Eigen::Matrix3d S = Skew(r);
  return Eigen::Matrix3d::Identity() + b * S + c * S * S;
}

Eigen::Matrix3d So3LeftJacobianInverse(const Eigen::Vector3d& r) {
  // Eq. 32 with theta w = r: A^-1 = I - [r]/2 + d [r]^2,
  // d = (2 sin - theta (1 + cos)) / (2 theta^2 sin).
  const double theta2 = r.squaredNorm();
  const double theta = std::sqrt(theta2);
  double d;
  if (theta < kSmallAngle) {
    d = 1.0 / 12.0 + theta2 / 720.0;
  } else {
    const double s = std::sin(theta);
    d = (2.0 * s - theta * (1.0 + std::cos(theta))) / (2.0 * theta2 * s);
  }
  const Eigen::Matrix3d S = Skew(r);
  return Eigen::Matrix3d::Identity() - 0.5 * S + d * S * S;
}

Eigen::Isometry3d Se3Exp(const Vector6d& xi) {
  const Eigen::Vector3d p = xi.head<3>();
  const Eigen::Vector3d r = xi.tail<3>();
  Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
  X.linear() = So3Exp(r);
  X.translation() = So3LeftJacobian(r) * p;
  return X;
}

Vector6d Se3Log(const Eigen::Isometry3d& X) {
  const Eigen::Vector3d r = So3Log(X.linear());
  Vector6d xi;
  xi.head<3>() = So3LeftJacobianInverse(r) * X.translation();
  xi.tail<3>() = r;
  return xi;
}

Eigen::Isometry3d PoseToIsometry(const Vector6d& pose) {
  Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
  X.linear() = So3Exp(pose.tail<3>());
  X.translation() = pose.head<3>();
  return X;
}

Vector6d IsometryToPose(const Eigen::Isometry3d& X) {
  Vector6d pose;
  pose.head<3>() = X.translation();
  pose.tail<3>() = So3Log(X.linear());
  return pose;
}

Vector6d RetractPose(const Vector6d& pose, const Vector6d& delta) {
  return IsometryToPose(PoseToIsometry(pose) * Se3Exp(delta));
}

}  // namespace trajopt
