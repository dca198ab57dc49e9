#pragma once
// How far a robot's collision geometry can move along a straight segment in
// joint space, q(s) = qa + s (qb - qa) for s in [0, 1]: the certificate the
// validator's conservative advancement (validator.h) steps by.
//
// A point p of a part moves at |dp/ds| <= sum over the moving joints j above
// it of |dq_j/ds| * r_j, where r_j is p's distance from a revolute joint's
// axis (1 for a prismatic joint). The bound replaces r_j by a radius that
// holds in every configuration of the segment, from the chain by the triangle
// inequality: the next joint's distance from j's axis, the lengths of the
// links after it, the strokes of the prismatic joints after j (their largest
// |value| at the segment's ends: a value is linear along it) and the part's
// extent about its own joint. Since |dq_j/ds| is constant, every point of the
// part stays within s * Part(g, qa, qb) of where it is at qa.
//
// Where the segment starts, the part's actual distance from j's axis is known
// (its bounding sphere's, from the kinematics at qa); along the segment it
// can grow only by how far the joints below j move the part relative to j,
// which is the same sum over those joints. The smaller of the two radii is
// used, which for short segments is close to the part's real distance.

#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "engine/common/geometry.h"
#include "engine/kinematics/kinematics_state.h"
#include "engine/kinematics/robot_model.h"

namespace trajopt::collision {

// A collision part of a link: its shape at X_LG in the link frame.
struct PartPlacement {
  int link = -1;
  Eigen::Isometry3d X_LG = Eigen::Isometry3d::Identity();
  const Shape* shape = nullptr;
};

class MotionBound {
 public:
  MotionBound() = default;
  MotionBound(const kinematics::RobotModel& model, const std::vector<PartPlacement>& parts);

  // Upper bound (m) on how far any point of part g moves, in the robot's
  // root frame, along the straight segment from qa = at_a.q() (at_a: the
  // kinematics there) to qb.
  double Part(int g, const kinematics::KinematicsState& at_a, const Eigen::VectorXd& qb) const;
  // Upper bound (m) on how much the distance between parts a and b can
  // shrink along it: their moving joints in common move both rigidly, so
  // only the others count.
  double Pair(int a, int b, const kinematics::KinematicsState& at_a,
              const Eigen::VectorXd& qb) const;

 private:
  // One moving joint above a part, root first.
  struct Entry {
    int joint = -1;
    int dof = -1;
    double scale = 1;   // joint value = scale * q[dof] + offset (a mimic's multiplier)
    double offset = 0;
    bool prismatic = false;
    // Revolute: the radius about the axis, without the prismatic strokes
    // below the joint (added per segment).
    double radius_m = 0;
  };
  // A sphere around a part, in its link's frame.
  struct Sphere {
    int link = -1;
    Eigen::Vector3d center_L = Eigen::Vector3d::Zero();
    double radius_m = 0;
  };
  double Sum(int g, size_t first, const kinematics::KinematicsState& at_a,
             const Eigen::VectorXd& qb) const;

  std::vector<std::vector<Entry>> chains_;  // per part
  std::vector<Sphere> spheres_;             // per part
};

}  // namespace trajopt::collision
