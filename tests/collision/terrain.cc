#include "tests/collision/terrain.h"

#include <cmath>
#include <memory>
#include <stdexcept>
#include <string>

#include "engine/common/convex_hull.h"

namespace trajopt::testing {

collision::SceneObject Terrain(int n) {
  auto mesh = std::make_shared<TriangleMesh>();
  for (int i = 0; i <= n; ++i) {
    for (int j = 0; j <= n; ++j) {
      mesh->vertices.emplace_back(-1 + 2.0 * i / n, -1 + 2.0 * j / n,
                                  0.05 * std::sin(0.3 * i) * std::cos(0.2 * j));
    }
  }
  for (int i = 0; i < n; ++i) {
    for (int j = 0; j < n; ++j) {
      const int a = i * (n + 1) + j, b = a + 1, c = a + n + 1, d = c + 1;
      mesh->triangles.push_back({a, b, d});
      mesh->triangles.push_back({a, d, c});
    }
  }
  StatusOr<ConvexHull> hull = ComputeConvexHull(mesh->vertices, 0, "terrain");
  if (!hull.ok()) throw std::runtime_error(std::string(hull.status().message()));
  collision::SceneObject object;
  object.id = "terrain";
  object.shape = Mesh{mesh, std::make_shared<const ConvexHull>(std::move(*hull)), "terrain"};
  object.X_WO.translation() = Eigen::Vector3d(0.1, -0.2, -0.5);
  return object;
}

collision::Scene VoxelGrid(int n) {
  collision::Scene scene;
  for (int i = 0; i < n; ++i) {
    for (int j = 0; j < n; ++j) {
      collision::SceneObject& voxel = scene.objects.emplace_back();
      voxel.id = "voxel-" + std::to_string(i * n + j);
      voxel.shape = Box{Eigen::Vector3d::Constant(0.01)};
      voxel.X_WO.translation() = Eigen::Vector3d(0.02 * i - 1, 0.02 * j - 1, -0.5);
    }
  }
  return scene;
}

}  // namespace trajopt::testing
