#pragma once
// Convex decomposition of concave meshes for the optimizer (Sec. VI-A: a
// general volume as a union of convex bodies, by HACD as the paper did,
// here Debian's libHACD-float64 from libbullet-extras-dev). Internal to the
// collision layer: MakeConvexPieces turns a Mesh into its pieces' hull
// shapes; the validator keeps checking the original triangles.
//
// A shelf given as one mesh is, as its convex hull, a solid block that
// nothing can be planned into; as a decomposition its boards are separate
// convex pieces and the cavity between them is free.
//
// Each piece is the convex hull (ComputeConvexHull) of the vertices of one
// HACD cluster of triangles, so every triangle of the mesh lies in some
// piece: the pieces cover the surface, never less. HACD has no randomness,
// so the same mesh and options give the same pieces, in the same order.
// Decompositions are cached by content (the vertex and triangle bytes and
// the options), process-wide and thread-safe: a robot or scene registered
// twice, or planned in by many workers, is decomposed once.

#include <memory>
#include <optional>
#include <string_view>
#include <vector>

#include "engine/common/geometry.h"
#include "engine/common/status.h"

namespace trajopt::collision {

// How the optimizer models a Mesh (link or obstacle).
enum class MeshModel {
  // Convex pieces when the mesh is far from convex (IsFarFromConvex) and
  // within the decomposition budget; else what its use did before
  // decomposition existed (a link its hull, an obstacle its triangles).
  kAuto,
  kHull,           // its convex hull, one piece
  kDecomposition,  // its HACD convex pieces; errors when it cannot be had
};

struct DecompositionOptions {
  // Work bounds, checked before HACD runs: MESH_TOO_LARGE_TO_DECOMPOSE above
  // them. Its clustering grows faster than linearly in the triangles
  // (Release CPU time: the 28-triangle test shelf 1 ms, the PR2's meshes of
  // 96 to 200 triangles 11 to 58 ms, of 1,000 triangles 0.2 to 1.0 s; see
  // bench/README.md).
  int max_vertices = 1'000;
  int max_triangles = 1'000;
  // HACD's concavity bound, as a fraction of the mesh's size (HACD scales
  // the mesh into [0, 1000] before it measures): clusters merge while the merged cluster's concavity (the largest
  // distance from its hull to its surface) stays below it. In (0, 1].
  double max_concavity_fraction = 0.05;
  // HACD merges no further than this many clusters; more remain when merging
  // would exceed the concavity bound. In [1, 256].
  int min_pieces = 1;
};

// DECOMPOSITION_OPTIONS_INVALID naming the field when out of range.
Status ValidateDecompositionOptions(const DecompositionOptions& options);

// A mesh as convex pieces, their hulls in the mesh's frame.
struct ConvexDecomposition {
  std::vector<ConvexHull> pieces;
};

// Volume enclosed by a closed mesh whose triangles are consistently oriented
// (every directed edge used once, its reverse once), by the divergence
// theorem; nullopt for any other mesh (open, non-manifold, inconsistent),
// whose volume is not defined.
std::optional<double> ClosedMeshVolume(const TriangleMesh& mesh);

// The volume of a convex hull (facets fanned from its vertex centroid).
double HullVolume(const ConvexHull& hull);

// A closed mesh enclosing at most kFarFromConvexVolumeFraction of its hull's
// volume (a shelf, a cabinet, a U-shaped gripper). Open meshes are never far
// from convex by this rule: nothing says which side of them is solid.
inline constexpr double kFarFromConvexVolumeFraction = 0.6;
bool IsFarFromConvex(const Mesh& mesh);

// What MeshModel::kAuto decomposes: a mesh far from convex and within the
// default DecompositionOptions' budget (a larger one keeps its use's model).
bool DecomposesByDefault(const Mesh& mesh);

// The pieces of `mesh` (cached by content, see above). Errors name `what`:
// DECOMPOSITION_OPTIONS_INVALID, MESH_TOO_LARGE_TO_DECOMPOSE, the reasons of
// ValidateShape and ValidatePoint, DECOMPOSITION_FAILED when HACD reports
// failure.
StatusOr<std::shared_ptr<const ConvexDecomposition>> DecomposeMesh(
    const Mesh& mesh, const DecompositionOptions& options, std::string_view what);

}  // namespace trajopt::collision
