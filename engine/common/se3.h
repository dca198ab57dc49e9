#pragma once
// SE(3) exponential and log maps (Schulman et al. IJRR 2014, Eq. 5-10 and
// 30-32), and the pose retraction used for SE(3) trajectory variables
// (Sec. III-A: X <- X * exp(delta^)).
//
// Twist order follows the paper: xi = [p; r] (translation, then rotation),
// so exp(xi^) = [e^[r], A p; 0, 1].

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace trajopt {

using Vector6d = Eigen::Matrix<double, 6, 1>;

// [r], the skew-symmetric matrix with [r] v = r x v (Eq. 6).
Eigen::Matrix3d Skew(const Eigen::Vector3d& r);

// e^[r] by Rodrigues' formula (Eq. 9), Taylor-expanded for |r| < 1e-4.
Eigen::Matrix3d So3Exp(const Eigen::Vector3d& r);
// The rotation vector of R with angle in [0, pi] (Eq. 31), robust near 0 and
// near pi (where Eq. 31 divides by sin(theta) ~ 0).
Eigen::Vector3d So3Log(const Eigen::Matrix3d& R);

// A of Eq. 10 (the left Jacobian of SO(3)), and its inverse (Eq. 32).
Eigen::Matrix3d So3LeftJacobian(const Eigen::Vector3d& r);
Eigen::Matrix3d So3LeftJacobianInverse(const Eigen::Vector3d& r);

// exp(xi^) (Eq. 8) and its inverse log(X)^v (Eq. 30).
Eigen::Isometry3d Se3Exp(const Vector6d& xi);
Vector6d Se3Log(const Eigen::Isometry3d& X);

// A pose stored as pose = [p; r]: X = [e^[r], p; 0, 1] (translation, then
// rotation vector). RetractPose returns the pose of X * exp(delta^): the
// retraction of an SE(3) variable block (sco::VariableBlock::retraction).
Vector6d RetractPose(const Vector6d& pose, const Vector6d& delta);
Eigen::Isometry3d PoseToIsometry(const Vector6d& pose);
Vector6d IsometryToPose(const Eigen::Isometry3d& X);

}  // namespace trajopt
