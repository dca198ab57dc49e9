#include "engine/planning/trajectory.h"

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

}  // namespace trajopt::planning
