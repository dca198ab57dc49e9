#pragma once
// How a trajectory of a planning group maps onto the SCO variables and back
// onto full robot configurations. Variables are T x K, row-major: the value of
// group DOF k at waypoint t is x[t * K + k] (the layout keeps each waypoint's
// block contiguous, so QP matrices stay block-banded).

#include <vector>

#include <Eigen/Core>

#include "engine/kinematics/kinematics_state.h"
#include "engine/kinematics/robot_model.h"
#include "engine/sco/problem.h"

namespace trajopt::planning {

class TrajectoryLayout {
 public:
  TrajectoryLayout(int num_steps, std::vector<int> group_dofs, Eigen::VectorXd fixed_q);

  int num_steps() const { return num_steps_; }
  int num_group_dofs() const { return static_cast<int>(group_dofs_.size()); }
  int num_variables() const { return num_steps_ * num_group_dofs(); }
  const std::vector<int>& group_dofs() const { return group_dofs_; }
  // Index of group DOF k at waypoint t.
  int var(int t, int k) const { return t * num_group_dofs() + k; }

  // The full configuration of waypoint t: fixed values with the group's DOFs
  // taken from x. `q` must have the model's DOF count.
  void FullConfiguration(const Eigen::VectorXd& x, int t, Eigen::VectorXd* q) const;
  // x as a T x K matrix (row t = waypoint t) and back.
  Eigen::MatrixXd ToMatrix(const Eigen::VectorXd& x) const;
  Eigen::VectorXd FromMatrix(const Eigen::MatrixXd& trajectory) const;
  // Adds `gradient` . dq_t to `expr`, for a gradient over the model's DOFs
  // (size num_dofs): only the group's columns are variables at waypoint t.
  void AddGradient(int t, const Eigen::Ref<const Eigen::RowVectorXd>& gradient,
                   sco::AffExpr* expr) const;

 private:
  int num_steps_;
  std::vector<int> group_dofs_;
  Eigen::VectorXd fixed_q_;
};

// Forward kinematics of every waypoint of a trajectory, recomputed only when
// x changes (terms evaluate Value and Convexify at the same x). Each term owns
// one: workspaces are per term and per worker, never shared.
class TrajectoryKinematics {
 public:
  TrajectoryKinematics(const kinematics::RobotModel& model, const TrajectoryLayout& layout);

  // Brings every waypoint's state up to date with x.
  void Update(const Eigen::VectorXd& x);
  const kinematics::KinematicsState& state(int t) const { return states_[t]; }

  const kinematics::RobotModel& model() const { return model_; }
  const TrajectoryLayout& layout() const { return layout_; }

 private:
  const kinematics::RobotModel& model_;
  const TrajectoryLayout& layout_;
  std::vector<kinematics::KinematicsState> states_;
  Eigen::VectorXd x_;  // the x the states are for (empty: none yet)
  Eigen::VectorXd q_;  // scratch full configuration
};

// Sum over segments of the joint-space L2 norm of the step (the path length
// VAMP and the benchmark report), in rad (or m for prismatic DOFs).
double PathLength(const Eigen::MatrixXd& trajectory);

}  // namespace trajopt::planning
