#pragma once
// Large obstacles for the collision tests and benchmark, listed in the
// spatial order in which scanned and exported geometry usually arrives: a
// wavy terrain mesh whose triangles go row by row, and a voxel grid whose
// boxes do.

#include "engine/collision/scene.h"

namespace trajopt::testing {

// 2 n^2 triangles over [-1, 1]^2 (heights within 0.05 m), posed at
// (0.1, -0.2, -0.5), with id "terrain".
collision::SceneObject Terrain(int n);

// n^2 boxes of 1 cm, 2 cm apart, in a row-major grid at z = -0.5 (a
// voxelized sensor scene), with ids "voxel-<k>".
collision::Scene VoxelGrid(int n);

}  // namespace trajopt::testing
