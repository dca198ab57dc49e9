#pragma once
// The terms of statically stable humanoid motion (paper Sec. VII-A): the
// support polygon of the planted links and the constraint that keeps the
// whole-body centre of mass over it. The planted feet themselves are held by
// the pose constraint over a range of steps (kinematic_terms.h).

#include <memory>
#include <vector>

#include <Eigen/Core>

#include "engine/kinematics/kinematics_state.h"
#include "engine/kinematics/robot_model.h"
#include "engine/planning/trajectory.h"
#include "engine/sco/problem.h"

namespace trajopt::planning {

// The convex hull of the support points' ground projections (world x, y) as
// k half-planes n_i . p <= b_i, n_i unit and pointing out, counterclockwise.
struct SupportPolygon {
  std::vector<Eigen::Vector2d> vertices;  // counterclockwise
  std::vector<Eigen::Vector2d> normals;
  std::vector<double> offsets;

  // How far p lies inside: min_i (b_i - n_i . p); negative outside.
  double Depth(const Eigen::Vector2d& p) const;
};

// The world positions of the contact points of `links` at `state` (a link
// without any contributes none).
std::vector<Eigen::Vector3d> SupportPoints(const kinematics::RobotModel& model,
                                           const kinematics::KinematicsState& state,
                                           const std::vector<int>& links);

// The polygon of `points`; DEGENERATE_SUPPORT when they span less than 1 cm^2.
StatusOr<SupportPolygon> MakeSupportPolygon(const std::vector<Eigen::Vector3d>& points);

// n_i . p_xy(Cm(q_t)) - b_i + margin_m <= 0 for every half-plane i and every
// waypoint t of [first_step, last_step], linearized with the centre of mass
// Jacobian. The model must have mass (kinematics::TotalMass > 0).
std::unique_ptr<sco::ConstraintTerm> MakeStabilityConstraint(const kinematics::RobotModel& model,
                                                             const TrajectoryLayout& layout,
                                                             SupportPolygon polygon,
                                                             double margin_m, int first_step,
                                                             int last_step);

}  // namespace trajopt::planning
