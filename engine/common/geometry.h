#pragma once
// Shapes shared by robot links (engine/kinematics) and scene obstacles
// (engine/collision). Plain immutable data: the collision layer builds its
// Bullet objects from these, the independent validator its FCL objects, so the
// two checkers share the geometry and nothing else.
//
// Frames follow the monogram convention: X_AB is the pose of frame B in A,
// p_AQ the position of point Q in A.

#include <array>
#include <memory>
#include <string>
#include <variant>
#include <vector>

#include <Eigen/Geometry>

#include "engine/common/status.h"

namespace trajopt {

// Axis-aligned in its own frame, centred at the origin.
struct Box {
  Eigen::Vector3d size_m;  // full side lengths (x, y, z)
};

struct Sphere {
  double radius_m = 0;
};

// Axis along z, centred at the origin.
struct Cylinder {
  double radius_m = 0;
  double length_m = 0;
};

// Axis along z, centred at the origin; length_m excludes the two caps.
struct Capsule {
  double radius_m = 0;
  double length_m = 0;
};

// A triangle mesh as loaded from a file (after scale). Kept for the
// independent validator, which checks against the original triangles.
struct TriangleMesh {
  std::vector<Eigen::Vector3d> vertices;
  std::vector<std::array<int, 3>> triangles;
};

// The convex hull of a point set, as ComputeConvexHull
// (engine/common/convex_hull.h) makes it: its vertices, for the optimizer's
// support mappings, and its triangulated facets as indices into them, for
// the hull shapes' edge graph and the validator's meshes.
struct ConvexHull {
  std::vector<Eigen::Vector3d> vertices;
  std::vector<std::array<int, 3>> triangles;
};

// A collision mesh of a link or an obstacle: the original triangles and
// their convex hull. `source` names where it came from, for error messages.
struct Mesh {
  std::shared_ptr<const TriangleMesh> triangles;
  std::shared_ptr<const ConvexHull> hull;
  std::string source;
};

// A convex mesh obstacle given by its hull.
struct ConvexMesh {
  std::shared_ptr<const ConvexHull> hull;
};

using Shape = std::variant<Box, Sphere, Cylinder, Capsule, Mesh, ConvexMesh>;

// The largest size, position or mesh coordinate a shape or pose may have:
// 1,000 km. No workspace is larger, and far below where the collision
// libraries break: FCL's AABB tree dereferences null once the squared
// extents of an obstacle overflow (a box at 1e160 m crashed the server),
// while obstacles up to 1e12 m were still detected exactly.
inline constexpr double kMaxCoordinateM = 1e6;

// Checks a point (a mesh vertex) is finite ("NON_FINITE_VALUE") and within
// kMaxCoordinateM of the origin in every axis ("COORDINATE_OUT_OF_RANGE").
Status ValidatePoint(const Eigen::Vector3d& p, std::string_view what);

// Checks sizes are positive, finite and at most kMaxCoordinateM, hulls have
// >= 4 non-coplanar points (valid as ValidatePoint) and facets that index
// their vertices, and mesh triangles index theirs; `what` names the element
// in the error message.
Status ValidateShape(const Shape& shape, std::string_view what);

// How a point set spreads about its mean: the eigen decomposition of its
// scatter, eigenvalues ascending, axes the matching unit eigenvectors.
struct PointSpread {
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  Eigen::Vector3d eigenvalues = Eigen::Vector3d::Zero();
  Eigen::Matrix3d axes = Eigen::Matrix3d::Identity();
};
PointSpread SpreadOf(const std::vector<Eigen::Vector3d>& points);

// Whether the points span three dimensions (not all on one plane), or at
// least two (not all on one line), judged relative to the set's extent.
bool SpansVolume(const std::vector<Eigen::Vector3d>& points);
bool SpansArea(const std::vector<Eigen::Vector3d>& points);

// Whether triangle `t` of `mesh` has zero area (up to 1e-14 m^2 twice over):
// the exact triangles collision checks keep only the others.
bool HasZeroArea(const TriangleMesh& mesh, const std::array<int, 3>& t);

// Checks every entry of a pose is finite, its position within
// kMaxCoordinateM ("COORDINATE_OUT_OF_RANGE") and its rotation orthonormal.
Status ValidatePose(const Eigen::Isometry3d& X, std::string_view what);

}  // namespace trajopt
