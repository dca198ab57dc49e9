#pragma once
// The convex hull of a 3-D point set through qhull (libqhull_r): the one
// place the engine calls it. The kinematics layer keeps the hull's vertices,
// the optimizer's hull shapes climb its edges, and the validator builds FCL
// meshes from its triangles.

#include <array>
#include <string_view>
#include <vector>

#include <Eigen/Core>

#include "engine/common/status.h"

namespace trajopt {

struct HullFacets {
  std::vector<int> vertices;                  // hull vertices, as indices into the points
  std::vector<std::array<int, 3>> triangles;  // triangulated facets (qhull "Qt"), same indices
};

// DEGENERATE_MESH when the points span no volume (fewer than 4, or all
// coplanar): "<what>: mesh needs at least 4 non-coplanar points (qhull:
// <qhull's first message line>)".
StatusOr<HullFacets> QhullFacets(const std::vector<Eigen::Vector3d>& points, std::string_view what);

}  // namespace trajopt
