#pragma once
// Per-worker kinematics workspace and the FK / Jacobian functions. The
// workspace is sized once from the model; ForwardKinematics and the Jacobians
// allocate nothing and take no locks.

#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "engine/kinematics/robot_model.h"

namespace trajopt::kinematics {

class KinematicsState {
 public:
  explicit KinematicsState(const RobotModel& model);

  // Pose of link L in the world, valid after ForwardKinematics.
  const Eigen::Isometry3d& X_WL(int link) const { return X_WL_[link]; }
  // World position and unit axis of each joint, used by the Jacobians.
  const Eigen::Vector3d& p_WJ(int joint) const { return p_WJ_[joint]; }
  const Eigen::Vector3d& axis_W(int joint) const { return axis_W_[joint]; }
  // The configuration the poses were computed for.
  const Eigen::VectorXd& q() const { return q_; }

 private:
  friend void ForwardKinematics(const RobotModel&, const Eigen::Ref<const Eigen::VectorXd>&,
                                KinematicsState*);
  std::vector<Eigen::Isometry3d> X_WL_;
  std::vector<Eigen::Vector3d> p_WJ_;
  std::vector<Eigen::Vector3d> axis_W_;
  Eigen::VectorXd q_;
};

// Poses of every link for the full configuration q (size model.num_dofs()).
// To plan a group, fill the group's DOFs of q and hold the others.
void ForwardKinematics(const RobotModel& model, const Eigen::Ref<const Eigen::VectorXd>& q,
                       KinematicsState* state);

// J (3 x num_dofs): d p_WP / d q for the point P (given in world) fixed to
// `link`. Columns of DOFs that do not move the link are zero.
void PointJacobian(const RobotModel& model, const KinematicsState& state, int link,
                   const Eigen::Vector3d& p_WP, Eigen::Ref<Eigen::MatrixXd> J);

// J (6 x num_dofs): rows 0-2 the angular velocity of `link` in world, rows
// 3-5 the linear velocity of its origin, per unit dq (Drake's [w; v] order).
void FrameJacobian(const RobotModel& model, const KinematicsState& state, int link,
                   Eigen::Ref<Eigen::MatrixXd> J);

}  // namespace trajopt::kinematics
