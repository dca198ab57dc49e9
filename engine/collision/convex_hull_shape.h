#pragma once
// A convex hull for Bullet's GJK/EPA whose support mapping (Eq. 14) is
// sub-linear in the number of vertices. Internal to the collision layer.
//
// Why it exists: btConvexHullShape answers a support query by scanning every
// vertex. The robot's link hulls are what GJK/EPA query most (directly in
// discrete checks, twice per call through SweptConvexShape in swept checks),
// and that scan was ~14% of all planning time in trajopt-bench
// (trajopt-multi, MBM Panda, Release), plus ~5% in its inlined maxDot loop.
// The Panda's link hulls have 102-260 vertices (18 for the fingers).
//
// How: hill climbing on the hull's vertex graph (the edges of its
// triangulated facets). A linear function on a convex polytope has no local
// maxima along the edges of its vertex graph, so a vertex none of whose
// neighbours is strictly better is a global maximizer: the answer equals the
// linear scan's up to ties. The climb starts at a vertex read from a cube map
// of directions (kCubeCells^2 cells per face, each holding the support vertex
// of its centre direction), which puts it a few edges from the answer.
// Hulls with fewer than kMinClimbVertices vertices use the linear scan, which
// is faster there (Release, random directions: 20 ns scan vs 38 ns climb at
// 18 vertices, break-even near 28; at 152 vertices 212 ns vs 47 ns).
//
// The shape is immutable after construction (no warm-start state), so one
// instance is safely shared by every worker thread. Its margin is 0 and stays
// 0: the hull is exact (see narrowphase.h).

#include <vector>

#include "engine/collision/support_shape.h"
#include "engine/common/geometry.h"

namespace trajopt::collision {

class ConvexHullShape final : public SupportShape {
 public:
  BT_DECLARE_ALIGNED_ALLOCATOR();

  static constexpr int kMinClimbVertices = 32;
  static constexpr int kCubeCells = 8;

  // The shape of `hull` (valid, as ValidateShape requires): its vertices,
  // and its facets' edges as the vertex graph.
  explicit ConvexHullShape(const ConvexHull& hull);

  // The number of hull vertices the support mapping chooses from.
  int num_vertices() const { return static_cast<int>(vertices_.size()); }
  // True when the support mapping climbs the vertex graph (else it scans).
  bool climbs() const { return !start_.empty(); }

  btVector3 localGetSupportingVertexWithoutMargin(const btVector3& v) const override;
  void getAabb(const btTransform& t, btVector3& aabb_min, btVector3& aabb_max) const override;
  const char* getName() const override { return "ConvexHull"; }

 private:
  int SupportIndex(const btVector3& v) const;
  int CubeCell(const btVector3& v) const;

  std::vector<btVector3> vertices_;
  // Vertex graph in compressed rows: the neighbours of vertex i are
  // neighbors_[offsets_[i] .. offsets_[i + 1]).
  std::vector<int> offsets_, neighbors_;
  std::vector<int> start_;  // per cube-map cell: where the climb starts; empty: scan
  btVector3 aabb_min_, aabb_max_;
};

}  // namespace trajopt::collision
