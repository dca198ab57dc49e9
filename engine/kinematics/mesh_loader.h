#pragma once
// Collision meshes: bytes (OBJ, STL, DAE, ... whatever assimp reads) to a
// TriangleMesh plus its convex hull. Used by RobotModel::Load for URDF meshes;
// scene importers can use it for mesh obstacles.

#include <functional>
#include <string>
#include <string_view>
#include <vector>

#include <Eigen/Core>

#include "engine/common/geometry.h"
#include "engine/common/status.h"

namespace trajopt::kinematics {

// Reads the triangles of a mesh file with assimp, using the extension of
// `uri` as the format hint: all meshes of the file are merged, each moved by
// its node's transform (except the root node's, which assimp uses for the
// Collada up-axis and unit conversion; ROS tools ignore it too), then scaled
// per axis by `scale`, with vertices at equal positions welded. Fails with
// MESH_PARSE_ERROR (messages start with `uri`). Only `bytes` are read: a
// file that names another (a glTF buffer or image, an OBJ mtllib) fails to
// open it, whatever the name, and parses without it or not at all.
//
// This is the step that reads untrusted bytes, and assimp is not hardened
// against them: a Collada <p> with a letter among its indices makes it
// allocate until memory runs out. A service therefore runs it in a
// resource-limited child process (server/mesh_sandbox.h).
StatusOr<TriangleMesh> ParseMeshFile(std::string_view bytes, std::string_view uri,
                                     const Eigen::Vector3d& scale);

// What LoadMesh reads a file's triangles with: ParseMeshFile, or a wrapper of
// it with the same contract.
using MeshParser = std::function<StatusOr<TriangleMesh>(
    std::string_view bytes, std::string_view uri, const Eigen::Vector3d& scale)>;

// A collision mesh from a file's bytes: `parse` reads the triangles, then
// they are checked and their convex hull taken. Errors (reasons):
// INVALID_SCALE (an entry <= 0 or not finite), those of `parse`, EMPTY_MESH
// (no triangles), DEGENERATE_MESH (all points on one line),
// NON_FINITE_VALUE, COORDINATE_OUT_OF_RANGE. Messages start with `uri`.
// Meshes as shipped are taken: a flat one (a panel) is the flat convex
// shape it is, and one that is not manifold (fins, duplicated faces, as in
// widely used gripper STLs) is fine, since the optimizer needs only its
// hull and the validator only its triangles.
// The hull is ComputeConvexHull's (engine/common/convex_hull.h) with
// `max_hull_vertices` (see LoadOptions::max_hull_vertices).
StatusOr<Mesh> LoadMesh(std::string_view bytes, std::string_view uri, const Eigen::Vector3d& scale,
                        int max_hull_vertices, const MeshParser& parse = ParseMeshFile);

}  // namespace trajopt::kinematics
