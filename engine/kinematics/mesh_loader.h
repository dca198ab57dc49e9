#pragma once
// Collision meshes: bytes (OBJ, STL, DAE, ... whatever assimp reads) to a
// TriangleMesh plus its convex hull. Used by RobotModel::Load for URDF meshes;
// scene importers can use it for mesh obstacles.

#include <string>
#include <string_view>
#include <vector>

#include <Eigen/Core>

#include "engine/common/geometry.h"
#include "engine/common/status.h"

namespace trajopt::kinematics {

// Parses `bytes` with assimp, using the extension of `uri` as the format hint.
// All meshes of the file are merged, each moved by its node's transform
// (except the root node's, which assimp uses for the Collada up-axis and
// unit conversion; ROS tools ignore it too), then scaled per axis by `scale`.
// Errors (reasons): MESH_PARSE_ERROR, EMPTY_MESH (no triangles),
// NON_MANIFOLD_MESH (an edge shared by more than two triangles),
// DEGENERATE_MESH (fewer than 4 non-coplanar points), INVALID_SCALE (an entry
// <= 0 or not finite), NON_FINITE_VALUE. Messages start with `uri`.
// The hull is ComputeConvexHull's (engine/common/convex_hull.h) with
// `max_hull_vertices` (see LoadOptions::max_hull_vertices).
StatusOr<Mesh> LoadMesh(std::string_view bytes, std::string_view uri, const Eigen::Vector3d& scale,
                        int max_hull_vertices);

}  // namespace trajopt::kinematics
