#include "tests/collision/shelf_mesh.h"

#include <array>
#include <memory>
#include <utility>
#include <vector>

#include "engine/common/convex_hull.h"

namespace trajopt::testing {

Mesh ShelfMesh(const ShelfSize& s) {
  // The C profile in the x-z plane, counter-clockwise seen from -y (so that
  // its extrusion along +y is outward-oriented as built below).
  const double d = s.depth_m, h = s.height_m, t = s.thickness_m;
  const std::vector<Eigen::Vector2d> profile = {{0, 0},     {d, 0},     {d, t}, {t, t},
                                                {t, h - t}, {d, h - t}, {d, h}, {0, h}};
  // The profile's triangles (it is not convex, so not a fan).
  const std::vector<std::array<int, 3>> caps = {{0, 1, 2}, {0, 2, 3}, {0, 3, 4},
                                                {0, 4, 7}, {4, 5, 6}, {4, 6, 7}};
  auto mesh = std::make_shared<TriangleMesh>();
  const int n = static_cast<int>(profile.size());
  for (double y : {-s.width_m / 2, s.width_m / 2}) {
    for (const auto& p : profile) mesh->vertices.emplace_back(p.x(), y, p.y());
  }
  for (const auto& c : caps) {
    mesh->triangles.push_back({c[0], c[1], c[2]});
    mesh->triangles.push_back({n + c[0], n + c[2], n + c[1]});
  }
  for (int i = 0; i < n; ++i) {
    const int j = (i + 1) % n;
    mesh->triangles.push_back({i, n + i, n + j});
    mesh->triangles.push_back({i, n + j, j});
  }
  // Orient outwards: the enclosed signed volume is positive.
  double six_volume = 0;
  for (const auto& tri : mesh->triangles) {
    six_volume += mesh->vertices[tri[0]].dot(mesh->vertices[tri[1]].cross(mesh->vertices[tri[2]]));
  }
  if (six_volume < 0) {
    for (auto& tri : mesh->triangles) std::swap(tri[1], tri[2]);
  }
  auto hull = ComputeConvexHull(mesh->vertices, 0, "shelf");
  return Mesh{std::move(mesh), std::make_shared<const ConvexHull>(std::move(*hull)), "shelf"};
}

double ShelfVolume(const ShelfSize& s) {
  const double t = s.thickness_m;
  return s.width_m * (2 * s.depth_m * t + (s.height_m - 2 * t) * t);
}

}  // namespace trajopt::testing
