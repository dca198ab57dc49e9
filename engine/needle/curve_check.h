#pragma once
// The independent check of a planned curve: conservative advancement along
// its exact arcs (kinematics.h) against the scene's original geometry with
// FCL (collision::BallDistance: mesh triangles, solid primitives), sharing
// nothing with the optimizer's Bullet model but the scene data.
//
// A point on an arc moves at unit speed in arc length, so the distance d(s)
// of the tip ball to anything is 1-Lipschitz in s: from a point where it is
// d the ball stays clear for d - contact/2 further, where the next distance
// is measured. Between two checked points h apart d is at least
// (d_0 + d_1 - h) / 2, the certified clearance reported. Other curves are
// capsules around each step's chord, widened by the arc's sagitta so that
// they contain the arc.
//
// Limitation (the validator's): FCL measures a mesh by its triangles, so a
// curve that starts inside a closed mesh obstacle and never crosses its
// surface is not found.

#include <string>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "engine/collision/validator.h"
#include "engine/common/status.h"
#include "engine/needle/kinematics.h"

namespace trajopt::needle {

struct CurveCheckOptions {
  // Balls closer than this (m) count as touching.
  double contact_distance_m = 1e-5;
  // The longest advancement step (m): bounds how much the certified
  // clearance can fall short of the true one (by half of this).
  double max_step_m = 0.002;
};

// A capsule that contains one step of another curve.
struct CurveSegment {
  Eigen::Vector3d a_m = Eigen::Vector3d::Zero();
  Eigen::Vector3d b_m = Eigen::Vector3d::Zero();
  double radius_m = 0;
  std::string name;  // e.g. "curve[2]"
};

// The distance from p_m to the capsule's surface (negative inside).
double CapsuleDistance(const Eigen::Vector3d& p_m, const CurveSegment& segment);

// The capsules of a curve of tube radius `radius_m` from X_0 (m) and its controls (m).
std::vector<CurveSegment> SegmentsOf(const Eigen::Isometry3d& X0_m, const Controls& u_m,
                                     double radius_m, const std::string& name);

struct CurveCheck {
  bool collision_free = true;
  double clearance_m = 0;     // certified lower bound (see above); at most the first contact's
  std::string nearest;        // what the clearance is to
  double contact_arc_m = -1;  // arc length of the first contact, -1 when none
  int points_checked = 0;
};

// Checks the curve of tube radius radius_m (> 0) from X0_m (m) under u_m
// (step in m) against `scene` and `others`. INVALID_ARGUMENT
// ("INVALID_CURVE") for a non-positive radius or step, mismatched or
// non-finite controls.
StatusOr<CurveCheck> CheckCurve(const collision::ValidatorScene& scene,
                                const Eigen::Isometry3d& X0_m, const Controls& u_m, double radius_m,
                                const std::vector<CurveSegment>& others,
                                const CurveCheckOptions& options = {});

}  // namespace trajopt::needle
