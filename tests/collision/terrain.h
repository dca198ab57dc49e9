#pragma once
// A large mesh obstacle for the collision tests and benchmark: a wavy terrain
// whose triangles are listed row by row, the spatial order in which
// scanned and exported meshes usually arrive.

#include "engine/collision/scene.h"

namespace trajopt::testing {

// 2 n^2 triangles over [-1, 1]^2 (heights within 0.05 m), posed at
// (0.1, -0.2, -0.5), with id "terrain".
collision::SceneObject Terrain(int n);

}  // namespace trajopt::testing
