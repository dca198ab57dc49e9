#include "engine/planning/trajectory.h"

#include <algorithm>
#include <utility>

namespace trajopt::planning {

TrajectoryLayout::TrajectoryLayout(int num_steps, std::vector<int> group_dofs,
                                   Eigen::VectorXd fixed_q)
    : num_steps_(num_steps), group_dofs_(std::move(group_dofs)), fixed_q_(std::move(fixed_q)) {}

void TrajectoryLayout::FullConfiguration(const Eigen::VectorXd& x, int t,
                                         Eigen::VectorXd* q) const {
  *q = fixed_q_;
  for (int k = 0; k < num_group_dofs(); ++k) (*q)(group_dofs_[k]) = x(var(t, k));
}

Eigen::MatrixXd TrajectoryLayout::ToMatrix(const Eigen::VectorXd& x) const {
  Eigen::MatrixXd m(num_steps_, num_group_dofs());
  for (int t = 0; t < num_steps_; ++t) {
    for (int k = 0; k < num_group_dofs(); ++k) m(t, k) = x(var(t, k));
  }
  return m;
}

Eigen::VectorXd TrajectoryLayout::FromMatrix(const Eigen::MatrixXd& trajectory) const {
  Eigen::VectorXd x(num_variables());
  for (int t = 0; t < num_steps_; ++t) {
    for (int k = 0; k < num_group_dofs(); ++k) x(var(t, k)) = trajectory(t, k);
  }
  return x;
}

void TrajectoryLayout::AddGradient(int t, const Eigen::Ref<const Eigen::RowVectorXd>& gradient,
                                   sco::AffExpr* expr) const {
  for (int k = 0; k < num_group_dofs(); ++k) {
    const double g = gradient(group_dofs_[k]);
    if (g != 0.0) expr->AddTerm(var(t, k), g);
  }
}

TrajectoryKinematics::TrajectoryKinematics(const kinematics::RobotModel& model,
                                           const TrajectoryLayout& layout)
    : model_(model),
      layout_(layout),
      states_(layout.num_steps(), kinematics::KinematicsState(model)),
      q_(model.num_dofs()) {}

void TrajectoryKinematics::Update(const Eigen::VectorXd& x) {
  if (x_.size() == x.size() && x_ == x) return;
  x_ = x;
  for (int t = 0; t < layout_.num_steps(); ++t) {
    layout_.FullConfiguration(x, t, &q_);
    kinematics::ForwardKinematics(model_, q_, &states_[t]);
  }
}

double PathLength(const Eigen::MatrixXd& trajectory) {
  double length = 0;
  for (int t = 0; t + 1 < trajectory.rows(); ++t) {
    length += (trajectory.row(t + 1) - trajectory.row(t)).norm();
  }
  return length;
}

std::vector<bool> TranslationDofs(const kinematics::RobotModel& model,
                                  const std::vector<int>& dofs) {
  std::vector<bool> translation;
  for (int dof : dofs) {
    // A base's x, y and z are virtual prismatic joints (robot_model.h).
    translation.push_back(model.joints()[model.dof_joint(dof)].type ==
                          kinematics::JointType::kPrismatic);
  }
  return translation;
}

double DefaultLengthScale(const kinematics::RobotModel& model, const std::vector<int>& dofs) {
  kinematics::KinematicsState state(model);
  kinematics::ForwardKinematics(model, model.default_configuration(), &state);
  const std::vector<bool> translation = TranslationDofs(model, dofs);
  double reach = 0;
  for (size_t k = 0; k < dofs.size(); ++k) {
    if (translation[k]) continue;
    const kinematics::Joint& joint = model.joints()[model.dof_joint(dofs[k])];
    // The joint's frame is its child link's, and its axis turns into itself.
    const Eigen::Isometry3d& X_WJ = state.X_WL(joint.child_link);
    const Eigen::Vector3d axis_W = X_WJ.linear() * joint.axis;
    for (int link = 0; link < static_cast<int>(model.links().size()); ++link) {
      const std::vector<int>& moved_by = model.supporting_dofs(link);
      if (!std::binary_search(moved_by.begin(), moved_by.end(), dofs[k])) continue;
      const Eigen::Vector3d r = state.X_WL(link).translation() - X_WJ.translation();
      reach = std::max(reach, (r - r.dot(axis_W) * axis_W).norm());
    }
  }
  return reach > 0 ? reach : 1.0;
}

PathLengths SplitPathLength(const Eigen::MatrixXd& trajectory,
                            const std::vector<bool>& translation) {
  // Masks, so that each norm sums the same entries in the same order as
  // PathLength's (a row of a column-major matrix is summed one entry after
  // another; masked entries add zeros).
  Eigen::RowVectorXd turns(trajectory.cols()), moves(trajectory.cols());
  for (int k = 0; k < trajectory.cols(); ++k) {
    turns(k) = translation[k] ? 0.0 : 1.0;
    moves(k) = 1.0 - turns(k);
  }
  PathLengths lengths;
  for (int t = 0; t + 1 < trajectory.rows(); ++t) {
    lengths.rad += (trajectory.row(t + 1) - trajectory.row(t)).cwiseProduct(turns).norm();
    lengths.m += (trajectory.row(t + 1) - trajectory.row(t)).cwiseProduct(moves).norm();
  }
  return lengths;
}

}  // namespace trajopt::planning
