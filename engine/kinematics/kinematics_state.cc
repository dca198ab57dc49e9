#include "engine/kinematics/kinematics_state.h"

#include <cassert>

namespace trajopt::kinematics {

KinematicsState::KinematicsState(const RobotModel& model)
    : X_WL_(model.links().size(), Eigen::Isometry3d::Identity()),
      p_WJ_(model.joints().size(), Eigen::Vector3d::Zero()),
      axis_W_(model.joints().size(), Eigen::Vector3d::UnitZ()),
      q_(Eigen::VectorXd::Zero(model.num_dofs())) {}

void ForwardKinematics(const RobotModel& model, const Eigen::Ref<const Eigen::VectorXd>& q,
                       KinematicsState* state) {
  assert(q.size() == model.num_dofs());
  assert(state->X_WL_.size() == model.links().size());
  state->q_ = q;
  const std::vector<Joint>& joints = model.joints();
  // Joints are in topological order, so each parent pose is ready.
  for (size_t i = 0; i < joints.size(); ++i) {
    const Joint& j = joints[i];
    const Eigen::Isometry3d X_WJ = state->X_WL_[j.parent_link] * j.X_PJ;
    state->p_WJ_[i] = X_WJ.translation();
    state->axis_W_[i] = X_WJ.linear() * j.axis;
    Eigen::Isometry3d& X_WC = state->X_WL_[j.child_link];
    if (j.type == JointType::kFixed) {
      X_WC = X_WJ;
      continue;
    }
    const double value =
        j.dof >= 0 ? q[j.dof] : j.mimic_multiplier * q[j.mimic_dof] + j.mimic_offset;
    if (j.type == JointType::kPrismatic) {
      X_WC.linear() = X_WJ.linear();
      X_WC.translation() = X_WJ.translation() + value * state->axis_W_[i];
    } else {
      X_WC.linear() = X_WJ.linear() * Eigen::AngleAxisd(value, j.axis).toRotationMatrix();
      X_WC.translation() = X_WJ.translation();
    }
  }
}

void PointJacobian(const RobotModel& model, const KinematicsState& state, int link,
                   const Eigen::Vector3d& p_WP, Eigen::Ref<Eigen::MatrixXd> J) {
  assert(J.rows() == 3 && J.cols() == model.num_dofs());
  J.setZero();
  for (const JointSupport& s : model.supporting_joints(link)) {
    const Eigen::Vector3d& a = state.axis_W(s.joint);
    if (model.joints()[s.joint].type == JointType::kPrismatic) {
      J.col(s.dof) += s.scale * a;
    } else {
      J.col(s.dof) += s.scale * a.cross(p_WP - state.p_WJ(s.joint));
    }
  }
}

void FrameJacobian(const RobotModel& model, const KinematicsState& state, int link,
                   Eigen::Ref<Eigen::MatrixXd> J) {
  assert(J.rows() == 6 && J.cols() == model.num_dofs());
  J.setZero();
  const Eigen::Vector3d p_WL = state.X_WL(link).translation();
  for (const JointSupport& s : model.supporting_joints(link)) {
    const Eigen::Vector3d& a = state.axis_W(s.joint);
    if (model.joints()[s.joint].type == JointType::kPrismatic) {
      J.col(s.dof).tail<3>() += s.scale * a;
    } else {
      J.col(s.dof).head<3>() += s.scale * a;
      J.col(s.dof).tail<3>() += s.scale * a.cross(p_WL - state.p_WJ(s.joint));
    }
  }
}

}  // namespace trajopt::kinematics
