#pragma once
// Convex hulls for the collision tests, computed as the engine computes
// them (ComputeConvexHull), from points that span a volume.

#include <memory>
#include <vector>

#include <Eigen/Core>

#include "engine/common/convex_hull.h"

namespace trajopt::testing {

inline std::shared_ptr<const ConvexHull> HullOf(const std::vector<Eigen::Vector3d>& points) {
  return std::make_shared<const ConvexHull>(ComputeConvexHull(points, 0, "test points").value());
}

}  // namespace trajopt::testing
