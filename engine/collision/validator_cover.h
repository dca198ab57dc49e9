#pragma once
// Cheap lower bounds on the validator's distances (validator.h), so that its
// conservative advancement measures with FCL only the pairs that are close.
//
// A part of the robot is covered by a few spheres whose union contains it
// (its convex hull for a mesh: what the validator measures first); an
// obstacle answers the distance from a point to its solid (a mesh or convex
// mesh obstacle: to its axis-aligned bounding box, which contains its
// triangles). The distance between a part and an obstacle is then at least
// the least, over the part's spheres, of the centre's distance less the
// radius, and between two parts at least the least over pairs of spheres of
// the centres' distance less both radii: each a lower bound on what FCL
// would measure, and cheap (a few dozen flops a sphere).

#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "engine/common/geometry.h"

namespace trajopt::collision {

struct CoverSphere {
  Eigen::Vector3d center = Eigen::Vector3d::Zero();
  double radius_m = 0;
};

// Spheres, in the shape's frame, whose union contains the solid `shape` (a
// mesh by its convex hull). At most kMaxCoverSpheres: the hull is cut into
// slabs along the axis that gives the smallest spheres, each slab's piece
// (exactly: the hull's vertices in it and its edges' crossings of the two
// planes) in its own sphere.
inline constexpr int kMaxCoverSpheres = 8;
std::vector<CoverSphere> CoverShape(const Shape& shape);

// The distance from a point to an obstacle's solid, or a lower bound on it
// (0 or less inside). Built once per obstacle.
class PointBound {
 public:
  PointBound(const Shape& shape, const Eigen::Isometry3d& X_WO);
  double Distance(const Eigen::Vector3d& p_W) const;

 private:
  enum class Kind { kBox, kSphere, kCylinder, kCapsule } kind_;
  Eigen::Isometry3d X_OW_;  // the world in the obstacle's frame (kBox: an AABB's centre)
  Eigen::Vector3d half_ = Eigen::Vector3d::Zero();  // kBox: half sides
  double radius_m_ = 0;
  double half_length_m_ = 0;
};

}  // namespace trajopt::collision
