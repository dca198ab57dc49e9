#include "engine/planning/trajectory_problem.h"

#include "engine/common/se3.h"
#include "engine/planning/collision_term.h"
#include "engine/planning/kinematic_terms.h"

namespace trajopt::planning {
namespace {

// |q(t+1, k) - q(t, k)| <= step, as two linear inequalities.
void AddStepLimit(const TrajectoryLayout& layout, int t, int k, double step,
                  sco::Problem* problem) {
  sco::AffExpr upper, lower;
  upper.AddTerm(layout.var(t + 1, k), 1.0);
  upper.AddTerm(layout.var(t, k), -1.0);
  upper.constant = -step;  // dq - step <= 0
  lower.AddTerm(layout.var(t + 1, k), -1.0);
  lower.AddTerm(layout.var(t, k), 1.0);
  lower.constant = -step;  // -dq - step <= 0
  problem->AddLinearConstraint(std::move(upper), sco::ConstraintType::kInequality);
  problem->AddLinearConstraint(std::move(lower), sco::ConstraintType::kInequality);
}

}  // namespace

sco::Problem BuildProblem(const kinematics::RobotModel& model, const PlanRequest& request,
                          const Resolved& r, const TrajectoryLayout& layout,
                          collision::RobotCollisionChecker* checker, double max_substep) {
  const int T = layout.num_steps();
  const int K = layout.num_group_dofs();
  sco::Problem problem;
  problem.AddVariables("q", T * K, r.lower.replicate(T, 1), r.upper.replicate(T, 1));
  // Radians per unit of each DOF: a translation's metres count as
  // metres / length_scale_m rad in the costs, and its trust region is
  // length_scale_m times as wide (rotations: 1, bit for bit as unscaled).
  Eigen::VectorXd unit(K);
  for (int k = 0; k < K; ++k) unit(k) = r.translation[k] ? 1.0 / r.length_scale_m : 1.0;
  for (int k = 0; k < K; ++k) {
    problem.SetBounds(layout.var(0, k), request.start(k), request.start(k));
    if (r.goal) problem.SetBounds(layout.var(T - 1, k), (*r.goal)(k), (*r.goal)(k));
    if (!r.translation[k]) continue;
    for (int t = 0; t < T; ++t) problem.SetTrustRegionScale(layout.var(t, k), r.length_scale_m);
  }
  for (int t = 0; t + 1 < T; ++t) {
    for (int k = 0; k < K; ++k) {
      sco::AffExpr dq;
      dq.AddTerm(layout.var(t + 1, k), 1.0);
      dq.AddTerm(layout.var(t, k), -1.0);
      if (request.joint_velocity_coeff > 0)
        problem.AddSquaredCost(request.joint_velocity_coeff * unit(k) * unit(k), dq);
      const double v_max = model.velocity_limits()(r.group->dofs[k]);
      if (request.moving) {
        // A plan in time must keep every limit, so a joint without one gets
        // the default the time parameterization uses.
        const double step = (std::isfinite(v_max) ? v_max : kDefaultMaxVelocity) *
                            request.timing.velocity_scaling * request.moving->step_s;
        AddStepLimit(layout, t, k, step, &problem);
      } else if (request.max_step_time_s > 0 && std::isfinite(v_max)) {
        AddStepLimit(layout, t, k, v_max * request.max_step_time_s, &problem);
      }
    }
  }
  if (request.joint_acceleration_coeff > 0) {
    for (int t = 1; t + 1 < T; ++t) {
      for (int k = 0; k < K; ++k) {
        sco::AffExpr ddq;
        ddq.AddTerm(layout.var(t + 1, k), 1.0);
        ddq.AddTerm(layout.var(t, k), -2.0);
        ddq.AddTerm(layout.var(t - 1, k), 1.0);
        problem.AddSquaredCost(request.joint_acceleration_coeff * unit(k) * unit(k), ddq);
      }
    }
  }
  if (request.collision.enabled) {
    // A fixed goal cannot move out of the others' way: where it parks is
    // the validator's to judge (and the cell's, before planning).
    problem.AddConstraint(MakeCollisionConstraint(model, layout, checker, request.collision,
                                                  r.margins, max_substep, request.moving.get(),
                                                  /*rest_contacts=*/!r.goal));
  }
  if (r.pose_link >= 0) {
    problem.AddConstraint(
        MakePoseConstraint(model, layout, r.pose_link, std::get<PoseGoal>(request.goal), T - 1));
  }
  for (size_t i = 0; i < r.orientation_links.size(); ++i) {
    problem.AddConstraint(MakeOrientationConstraint(model, layout, r.orientation_links[i],
                                                    request.orientation_constraints[i]));
  }
  for (size_t i = 0; i < r.cartesian_links.size(); ++i) {
    problem.AddConstraint(MakeCartesianVelocityLimit(model, layout, r.cartesian_links[i],
                                                     request.cartesian_velocity_limits[i]));
  }
  return problem;
}

double GoalError(const kinematics::RobotModel& model, const PlanRequest& request, const Resolved& r,
                 const TrajectoryLayout& layout, const Eigen::VectorXd& x) {
  const int T = layout.num_steps();
  Eigen::VectorXd last = layout.ToMatrix(x).row(T - 1).transpose();
  if (r.goal) return (last - *r.goal).cwiseAbs().maxCoeff();
  const auto& pose = std::get<PoseGoal>(request.goal);
  Eigen::VectorXd q;
  layout.FullConfiguration(x, T - 1, &q);
  kinematics::KinematicsState state(model);
  kinematics::ForwardKinematics(model, q, &state);
  const Eigen::Isometry3d& X_WL = state.X_WL(r.pose_link);
  const double position = (X_WL.translation() - pose.X_WT.translation()).norm();
  const double rotation = So3Log(pose.X_WT.linear().transpose() * X_WL.linear()).norm();
  return std::max(position, rotation);
}

}  // namespace trajopt::planning
