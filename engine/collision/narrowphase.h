#pragma once
// Convex-convex signed distance on double-precision Bullet (Sec. IV-A,
// Eq. 11-17) and the swept hull of a convex body between two poses (Sec.
// IV-B, Eq. 20-22). Internal to the collision layer: the planning layer uses
// CollisionWorld and RobotCollisionChecker.
//
// Bullet's collision margins inflate boxes and hulls (a 0.04 m margin turns
// a 0.5 m gap into 0.42 m), so every shape built here has margin 0, except
// spheres and capsules, whose margin *is* their radius (their core is a point
// or a segment), which is exact.

#include <limits>
#include <memory>
#include <string_view>
#include <vector>

#include <Eigen/Geometry>

#include "engine/collision/convex_decomposition.h"
#include "engine/collision/support_shape.h"
#include "engine/common/geometry.h"
#include "engine/common/status.h"

namespace trajopt::collision {

// How a Mesh becomes convex pieces unless its MeshModel says otherwise:
// robot links use the convex hull (what the optimizer linearizes),
// triangle-mesh obstacles one piece per triangle (as the paper does for
// meshes, Sec. VI-A).
enum class MeshUse { kHull, kTriangles };

using ConvexShapePtr = std::shared_ptr<const btConvexShape>;

inline btVector3 ToBt(const Eigen::Vector3d& v) { return btVector3(v.x(), v.y(), v.z()); }
inline Eigen::Vector3d ToEigen(const btVector3& v) { return Eigen::Vector3d(v.x(), v.y(), v.z()); }
inline btTransform ToBt(const Eigen::Isometry3d& X) {
  btTransform t;
  t.setFromOpenGLMatrix(X.matrix().data());  // column-major 4x4, as Eigen stores it
  return t;
}

// Bullet shapes for `shape` in its own frame (one piece except for a Mesh
// modelled by its triangles or its convex decomposition). A Mesh is modelled
// as `mesh_model` says (convex_decomposition.h), `mesh_use` being what kAuto
// keeps for a mesh it does not decompose. Validates the shape first; `what`
// names it in errors, which include DecomposeMesh's for kDecomposition.
StatusOr<std::vector<ConvexShapePtr>> MakeConvexPieces(const Shape& shape, MeshUse mesh_use,
                                                       std::string_view what,
                                                       MeshModel mesh_model = MeshModel::kAuto);

// The largest distance of a point of `shape` from its frame's origin: the r of
// the arc correction d_arc = r phi^2 / 8 (Eq. 27) is bounded by it.
double BoundingRadius(const Shape& shape);

struct SignedDistanceResult {
  // Negative when the bodies overlap (minus the penetration depth).
  double distance = 0;
  Eigen::Vector3d p_WA = Eigen::Vector3d::Zero();  // witness on A, p_WA = p_WB + n_W * distance
  Eigen::Vector3d p_WB = Eigen::Vector3d::Zero();  // witness on B
  // Unit, from B to A: translating A along n_W increases the distance.
  Eigen::Vector3d n_W = Eigen::Vector3d::UnitZ();
};

// Signed distance between convex `a` at X_WA and convex `b` at X_WB: GJK when
// separated, EPA when overlapping (btGjkPairDetector with
// btGjkEpaPenetrationDepthSolver and btVoronoiSimplexSolver). EPA can report
// a depth its own normal does not achieve (measured when both bodies have the
// same orientation); the overlap is therefore re-measured from the support
// mappings along the EPA normal and both bodies' frame axes, and the best
// (largest) of these separations is reported. Each is a lower bound of the
// true signed distance (Eq. 17 is a max over directions), so a residual EPA
// error can only make the answer conservative. Bodies apart by less than
// 1e-5 m (touching, or nearly) are re-measured with B moved a millimetre
// away: there GJK's own normal can be off by more than a radian.
//
// `max_distance_m` lets GJK stop as soon as it proves the bodies farther
// apart than that: the result then has distance > max_distance_m and is not
// otherwise exact. Results below the bound are exact.
SignedDistanceResult SignedDistance(
    const btConvexShape& a, const Eigen::Isometry3d& X_WA, const btConvexShape& b,
    const Eigen::Isometry3d& X_WB, double max_distance_m = std::numeric_limits<double>::infinity());

// The world-frame support point of `shape` at X_WS along direction v_W
// (including the margin): argmax over the body of v_W . p (Eq. 14).
Eigen::Vector3d SupportPoint(const btConvexShape& shape, const Eigen::Isometry3d& X_WS,
                             const Eigen::Vector3d& v_W);

// convhull(S(X_W0), S(X_W1)) for a convex shape S, expressed in the world
// frame (use it at the identity pose). Its support mapping is the better of
// the two posed supports (Eq. 22), so GJK/EPA run on it without building the
// hull. Holds a pointer to `base`, which must outlive it.
//
// It remembers which pose each of its last kPosesKept support points came
// from (PoseOf), so that a GJK simplex of its points can be split by pose.
// That makes one instance a single query's workspace: not for sharing
// between threads.
class SweptConvexShape final : public SupportShape {
 public:
  BT_DECLARE_ALIGNED_ALLOCATOR();

  static constexpr int kPosesKept = 64;

  SweptConvexShape(const btConvexShape& base, const Eigen::Isometry3d& X_W0,
                   const Eigen::Isometry3d& X_W1);

  btVector3 localGetSupportingVertexWithoutMargin(const btVector3& v) const override;
  void getAabb(const btTransform& t, btVector3& aabb_min, btVector3& aabb_max) const override;
  const char* getName() const override { return "SweptConvex"; }

  // The pose (0 or 1) of the most recent support point (without margin)
  // within `tolerance` of p; -1 when none of the last kPosesKept is.
  int PoseOf(const btVector3& p, double tolerance) const;

 private:
  const btConvexShape* base_;
  btTransform X_W0_, X_W1_;
  struct Support {
    btVector3 p;
    int pose;
  };
  mutable Support supports_[kPosesKept];  // a ring, the next at num_supports_ % kPosesKept
  mutable long long num_supports_ = 0;
};

// One body's side of a swept contact (Eq. 23-24): the witness p_W on its swept
// hull as alpha p0_W + (1 - alpha) p1_W, with p0_W a point of the body at
// pose 0 and p1_W one at pose 1, each on that pose's support along the
// contact normal (towards the other body). For a body that does not move,
// p0_W = p1_W = p_W and alpha = 0.5.
//
// Eq. 23 takes p0, p1 to be the poses' support points and alpha from the
// distances to them, which is exact only when those are unique: where a pose
// meets the other body with a face or an edge, its support is that whole
// feature and the support point one arbitrary vertex of it. So when GJK
// measured the distance, the split comes from its simplex instead: GJK's
// witness is sum_i lambda_i P_i over the simplex's support points P_i of the
// swept hull, each a point of one pose (SweptConvexShape::PoseOf); alpha is
// the sum of pose 0's lambda_i and p0_W their lambda-weighted mean (a point
// of the body at pose 0, and on its support face, since the witness is),
// p1_W the same for pose 1. That is exact and costs a 3 x 3 solve. When
// the hulls overlap (EPA, or the re-measured separation) there is no
// simplex: a pose whose support along the normal is strictly farther than
// the other's holds the whole supporting face, so alpha is 0 or 1 with the
// witness as its point; only at equal supports does Eq. 23 decide.
struct SweptWitness {
  Eigen::Vector3d p_W = Eigen::Vector3d::Zero();
  Eigen::Vector3d p0_W = Eigen::Vector3d::Zero();
  Eigen::Vector3d p1_W = Eigen::Vector3d::Zero();
  double alpha = 1;
};

struct SweptDistanceResult {
  double distance = 0;                             // signed distance between the two swept hulls
  Eigen::Vector3d n_W = Eigen::Vector3d::UnitZ();  // unit, from B to A
  SweptWitness a, b;
};

// Signed distance between convhull(A(X_WA0), A(X_WA1)) and convhull(B(X_WB0),
// B(X_WB1)) from their support mappings (Eq. 21-22). A static B (equal
// poses) costs one plain support call per GJK step. `max_distance_m` as for
// SignedDistance.
SweptDistanceResult SweptSignedDistance(
    const btConvexShape& a, const Eigen::Isometry3d& X_WA0, const Eigen::Isometry3d& X_WA1,
    const btConvexShape& b, const Eigen::Isometry3d& X_WB0, const Eigen::Isometry3d& X_WB1,
    double max_distance_m = std::numeric_limits<double>::infinity());

}  // namespace trajopt::collision
