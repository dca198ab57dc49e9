#pragma once
// A shelf unit as ONE closed triangle mesh, for the convex decomposition
// tests: a C-shaped profile (a back wall and two boards) extruded, so that
// its convex hull is a solid block while the mesh encloses a cavity open on
// one side.

#include "engine/common/geometry.h"

namespace trajopt::testing {

struct ShelfSize {
  double depth_m = 0.3;       // x: from the back wall's outer face to the open front
  double height_m = 0.3;      // z: from the bottom board's underside to the top board's top
  double width_m = 0.4;       // y: the extrusion
  double thickness_m = 0.02;  // of the back wall and the boards
};

// The shelf in its own frame: x in [0, depth] with the back wall at x = 0
// and the opening at x = depth, y in [-width/2, width/2], z in [0, height].
// Closed, consistently oriented outwards; its hull as ComputeConvexHull
// makes it.
Mesh ShelfMesh(const ShelfSize& size);

// The volume the shelf's mesh encloses (its back wall and boards).
double ShelfVolume(const ShelfSize& size);

}  // namespace trajopt::testing
