#include "engine/common/convex_hull.h"

#include <cmath>
#include <map>
#include <utility>
#include <vector>

#include <gtest/gtest.h>

namespace trajopt {
namespace {

// 400 points on the unit sphere (a Fibonacci spiral) and each one halved,
// inside it.
std::vector<Eigen::Vector3d> SphereAndInterior() {
  std::vector<Eigen::Vector3d> points;
  for (int i = 0; i < 400; ++i) {
    const double z = -1 + 2.0 * (i + 0.5) / 400, phi = i * 2.399963;
    const double r = std::sqrt(1 - z * z);
    points.emplace_back(r * std::cos(phi), r * std::sin(phi), z);
    points.push_back(0.5 * points.back());
  }
  return points;
}

// The facets index the vertices and close a surface: every edge borders
// exactly two triangles, and Euler's formula for a triangulated sphere holds.
void ExpectClosedTriangulation(const ConvexHull& hull) {
  const int v = static_cast<int>(hull.vertices.size());
  std::map<std::pair<int, int>, int> edges;
  for (const auto& t : hull.triangles) {
    for (int a = 0; a < 3; ++a) {
      ASSERT_GE(t[a], 0);
      ASSERT_LT(t[a], v);
      const int i = t[a], j = t[(a + 1) % 3];
      ++edges[{std::min(i, j), std::max(i, j)}];
    }
  }
  for (const auto& [edge, count] : edges) EXPECT_EQ(count, 2);
  EXPECT_EQ(static_cast<int>(hull.triangles.size()), 2 * v - 4);
}

// `hull` has `vertex_count` vertices, all on the unit sphere, and a closed
// triangulation.
void ExpectSphereHull(const StatusOr<ConvexHull>& hull, size_t vertex_count) {
  ASSERT_TRUE(hull.ok()) << hull.status();
  EXPECT_EQ(hull->vertices.size(), vertex_count);
  for (const auto& p : hull->vertices) EXPECT_NEAR(p.norm(), 1.0, 1e-12);
  ExpectClosedTriangulation(*hull);
}

TEST(ComputeConvexHull, KeepsOnlyHullVerticesWithAClosedTriangulation) {
  ExpectSphereHull(ComputeConvexHull(SphereAndInterior(), 0, "sphere"), 400);
}

TEST(ComputeConvexHull, HonoursTheVertexBudgetWithTheHullOfTheKeptVertices) {
  ExpectSphereHull(ComputeConvexHull(SphereAndInterior(), 24, "sphere"), 24);
}

// A panel is the flat convex shape it is: its outline, with the inner and
// collinear points dropped, triangulated on both faces.
TEST(ComputeConvexHull, TakesCoplanarPointsAsTheFlatHullInTheirPlane) {
  const std::vector<Eigen::Vector3d> plate = {{0, 0, 0.5}, {1, 0, 0.5},   {0, 1, 0.5},
                                              {1, 1, 0.5}, {0.5, 0.5, 0.5}, {0.5, 0, 0.5}};
  auto flat = ComputeConvexHull(plate, 0, "obstacle 'plate'");
  ASSERT_TRUE(flat.ok()) << flat.status();
  EXPECT_EQ(flat->vertices.size(), 4u);
  EXPECT_EQ(flat->triangles.size(), 4u);  // two per face
  for (const auto& v : flat->vertices) EXPECT_DOUBLE_EQ(v.z(), 0.5);
  auto triangle = ComputeConvexHull({{0, 0, 0}, {1, 0, 0}, {0, 1, 0}}, 0, "triangle");
  ASSERT_TRUE(triangle.ok()) << triangle.status();
  EXPECT_EQ(triangle->vertices.size(), 3u);
}

TEST(ComputeConvexHull, RejectsCollinearAndNonFinitePointsNamingTheElement) {
  auto line = ComputeConvexHull({{0, 0, 0}, {1, 1, 1}, {2, 2, 2}, {3, 3, 3}}, 0, "obstacle 'rod'");
  ASSERT_FALSE(line.ok());
  EXPECT_EQ(ReasonOf(line.status()), "DEGENERATE_MESH");
  EXPECT_EQ(line.status().message().rfind("obstacle 'rod': mesh needs at least 3 points", 0), 0u)
      << line.status();
  auto few = ComputeConvexHull({{0, 0, 0}, {1, 0, 0}}, 0, "segment");
  EXPECT_EQ(ReasonOf(few.status()), "DEGENERATE_MESH");
  auto nan = ComputeConvexHull({{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, NAN}}, 0, "tet");
  EXPECT_EQ(ReasonOf(nan.status()), "NON_FINITE_VALUE");
  EXPECT_EQ(nan.status().message(), "tet: mesh has a non-finite vertex");
  // An interior point counts too: it is checked before the hull is taken.
  auto far =
      ComputeConvexHull({{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}, {1e200, 0, 0}}, 0, "tet");
  EXPECT_EQ(ReasonOf(far.status()), "COORDINATE_OUT_OF_RANGE");
}

}  // namespace
}  // namespace trajopt
