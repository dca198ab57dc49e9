#pragma once
// A plan request after its one validation, in the model's terms: what the
// problem builder, the timing and the portfolio read. Internal to the
// planning layer.

#include <optional>
#include <vector>

#include <Eigen/Core>

#include "engine/common/status.h"
#include "engine/kinematics/robot_model.h"
#include "engine/planning/planner.h"

namespace trajopt::planning {

// The request after validation, in model terms.
struct Resolved {
  const kinematics::Group* group = nullptr;
  Eigen::VectorXd fixed_q;              // full configuration holding non-group DOFs
  std::optional<Eigen::VectorXd> goal;  // joint goal, group DOFs
  int pose_link = -1;
  std::vector<int> orientation_links, cartesian_links;
  Eigen::VectorXd lower, upper;  // group limits
  // Per group DOF: a translation (m) or a rotation (rad) (TranslationDofs),
  // and the request's length scale or its default.
  std::vector<bool> translation;
  double length_scale_m = 1.0;
  std::vector<double> margins;  // d_safe per link
};

// Validates `request` for `model` (ValidatePlanRequest's errors) and resolves
// its names and defaults.
StatusOr<Resolved> Resolve(const kinematics::RobotModel& model, const PlanRequest& request);

}  // namespace trajopt::planning
