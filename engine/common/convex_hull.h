#pragma once
// Convex hulls of 3-D point sets through qhull (libqhull_r): the one place
// the engine calls it. A hull keeps its triangulated facets, so each user
// takes what it needs from the one computation: the optimizer's hull shapes
// climb its edges, and the validator builds FCL meshes from its triangles.

#include <string_view>
#include <vector>

#include <Eigen/Core>

#include "engine/common/geometry.h"
#include "engine/common/status.h"

namespace trajopt {

// The convex hull of `points`: its vertices and its facets, triangulated
// (qhull "Qt"). With max_vertices > 0 it has at most that many vertices
// (and at least 4): the hull of the farthest-point subset of the full hull's
// vertices, the first being the one farthest from their centroid. Points
// that lie in one plane give the flat hull in that plane (its facets on both
// faces). Errors name `what`: DEGENERATE_MESH when the points span no area
// (all on one line, or fewer than 3), or qhull fails ("(qhull: <its first
// message line>)"); NON_FINITE_VALUE for a NaN or infinite point. A hull it
// returns passes ValidateShape.
StatusOr<ConvexHull> ComputeConvexHull(const std::vector<Eigen::Vector3d>& points, int max_vertices,
                                       std::string_view what);

}  // namespace trajopt
