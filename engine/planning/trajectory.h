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
// VAMP reports), over every column whatever its unit.
double PathLength(const Eigen::MatrixXd& trajectory);

// Which of `dofs` translate (prismatic joints, a planar or floating base's x,
// y and z: metres); the others turn (radians).
std::vector<bool> TranslationDofs(const kinematics::RobotModel& model,
                                  const std::vector<int>& dofs);

// The default of PlanRequest::length_scale_m, the metres that count as one
// radian in the costs and the trust region: the group's reach, the largest
// distance at the model's default configuration from the axis of one of its
// rotational DOFs to a link origin that DOF moves (the PR2's whole body and
// right arm: 1.001 m, a shoulder's pan axis to its tool frame with the arm
// stretched out ahead; the Panda: 0.71 m). Turning that DOF by 1 / reach rad
// moves that link one metre, so one metre of base or torso travel costs
// about what moving the tool a metre with the joints does, for a small robot
// as for a large one (1 m = 1 rad holds that balance only at a reach of
// 1 m). 1 when no rotational DOF moves a link off its axis (a group of
// translations only).
double DefaultLengthScale(const kinematics::RobotModel& model, const std::vector<int>& dofs);

// Sums over segments of the L2 norm of the step, over the rotational DOFs
// (rad) and the translations (m) apart; `translation` per column
// (TranslationDofs). With none, `rad` is PathLength, bit for bit.
struct PathLengths {
  double rad = 0;
  double m = 0;
};
PathLengths SplitPathLength(const Eigen::MatrixXd& trajectory,
                            const std::vector<bool>& translation);

}  // namespace trajopt::planning
