#include "engine/common/geometry.h"

#include <cmath>
#include <limits>

#include <gtest/gtest.h>

namespace trajopt {
namespace {

TEST(ValidateShape, AcceptsPositiveSizes) {
  EXPECT_TRUE(ValidateShape(Box{Eigen::Vector3d(1, 2, 3)}, "box").ok());
  EXPECT_TRUE(ValidateShape(Sphere{0.1}, "s").ok());
  EXPECT_TRUE(ValidateShape(Cylinder{0.1, 0.5}, "c").ok());
  EXPECT_TRUE(ValidateShape(Capsule{0.1, 0.0}, "cap").ok());
}

TEST(ValidateShape, RejectsZeroNegativeAndNonFiniteSizesNamingTheElement) {
  Status s = ValidateShape(Box{Eigen::Vector3d(1, 0, 3)}, "scene 'a': object 'shelf'");
  EXPECT_EQ(ReasonOf(s), "INVALID_SHAPE_SIZE");
  EXPECT_NE(s.message().find("object 'shelf'"), std::string::npos);
  EXPECT_FALSE(ValidateShape(Sphere{-1}, "s").ok());
  EXPECT_FALSE(ValidateShape(Cylinder{std::nan(""), 1}, "c").ok());
  EXPECT_FALSE(ValidateShape(Sphere{std::numeric_limits<double>::infinity()}, "s").ok());
}

TEST(ValidateShape, RejectsSizesAndVerticesBeyondTheLargestCoordinate) {
  EXPECT_TRUE(ValidateShape(Box{Eigen::Vector3d(kMaxCoordinateM, 1, 1)}, "box").ok());
  const Status s = ValidateShape(Box{Eigen::Vector3d(1, 2 * kMaxCoordinateM, 1)}, "object 'wall'");
  EXPECT_EQ(ReasonOf(s), "INVALID_SHAPE_SIZE");
  EXPECT_EQ(s.message(), "object 'wall': box size must be positive, finite and at most 1e+06 m");
  EXPECT_EQ(ReasonOf(ValidateShape(Sphere{1e160}, "s")), "INVALID_SHAPE_SIZE");
  EXPECT_EQ(ReasonOf(ValidateShape(Capsule{0.1, 1e300}, "cap")), "INVALID_SHAPE_SIZE");
  auto hull = std::make_shared<ConvexHull>();
  hull->vertices = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, -1e160}};
  hull->triangles = {{0, 1, 2}, {0, 1, 3}, {0, 2, 3}, {1, 2, 3}};
  const Status v = ValidateShape(ConvexMesh{hull}, "object 'spike'");
  EXPECT_EQ(ReasonOf(v), "COORDINATE_OUT_OF_RANGE");
  EXPECT_EQ(v.message(),
            "object 'spike': mesh vertex (0, 0, -1e+160) is farther than 1e+06 m from the origin");
}

TEST(ValidateShape, RejectsCollinearHulls) {
  auto hull = std::make_shared<ConvexHull>();
  hull->vertices = {{0, 0, 0}, {1, 0, 0}, {2, 0, 0}, {0.5, 0, 0}};
  Status s = ValidateShape(ConvexMesh{hull}, "hull");
  EXPECT_EQ(ReasonOf(s), "DEGENERATE_MESH");
}

// Found by the MoveIt YAML fuzzer: a scene mesh whose vertices span a volume
// but whose every triangle has zero area passed validation and was refused
// only when its collision worlds were built.
TEST(ValidateShape, RejectsMeshesWhoseEveryTriangleHasZeroArea) {
  auto triangles = std::make_shared<TriangleMesh>();
  triangles->vertices = {{1, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
  triangles->triangles = {{0, 1, 2}, {0, 1, 3}};
  auto hull = std::make_shared<ConvexHull>();
  hull->vertices = {{1, 0, 0}, {0, 1, 0}, {0, 0, 1}, {0, 0, 0}};
  hull->triangles = {{0, 1, 2}, {0, 1, 3}, {0, 2, 3}, {1, 2, 3}};
  Mesh mesh{triangles, hull, "wedge"};
  Status s = ValidateShape(mesh, "object 'wedge'");
  EXPECT_EQ(ReasonOf(s), "DEGENERATE_MESH");
  EXPECT_EQ(s.message(), "object 'wedge': every triangle has zero area");
  triangles->triangles.push_back({1, 2, 3});
  EXPECT_TRUE(ValidateShape(mesh, "object 'wedge'").ok());
}

TEST(ValidateShape, RejectsHullsWhoseFacetsAreMissingOrIndexNoVertex) {
  auto hull = std::make_shared<ConvexHull>();
  hull->vertices = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
  Status s = ValidateShape(ConvexMesh{hull}, "obstacle 'tet'");
  EXPECT_EQ(ReasonOf(s), "INVALID_MESH");
  EXPECT_EQ(s.message(), "obstacle 'tet': convex hull has no facets");
  hull->triangles = {{0, 1, 2}, {0, 1, 3}, {0, 2, 3}, {1, 2, 4}};
  s = ValidateShape(ConvexMesh{hull}, "obstacle 'tet'");
  EXPECT_EQ(ReasonOf(s), "INVALID_MESH");
  EXPECT_EQ(s.message(), "obstacle 'tet': convex hull facet index 4 out of range [0, 4)");
  hull->triangles.back() = {1, 2, 3};
  EXPECT_TRUE(ValidateShape(ConvexMesh{hull}, "obstacle 'tet'").ok());
}

TEST(ValidateShape, RejectsMeshTrianglesThatIndexNoVertex) {
  auto hull = std::make_shared<ConvexHull>();
  hull->vertices = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
  hull->triangles = {{0, 1, 2}, {0, 1, 3}, {0, 2, 3}, {1, 2, 3}};
  auto triangles = std::make_shared<TriangleMesh>();
  triangles->vertices = hull->vertices;
  triangles->triangles = {{0, 1, 2}, {0, 1, -1}};
  const Mesh mesh{triangles, hull, "tet.stl"};
  const Status s = ValidateShape(mesh, "link 'l' collision #0");
  EXPECT_EQ(ReasonOf(s), "INVALID_MESH");
  EXPECT_EQ(s.message(), "link 'l' collision #0: triangle index -1 out of range [0, 4)");
  triangles->triangles.back() = {0, 1, 3};
  EXPECT_TRUE(ValidateShape(mesh, "link 'l' collision #0").ok());
}

TEST(ValidatePose, RejectsNonFiniteAndNonOrthonormal) {
  Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
  EXPECT_TRUE(ValidatePose(X, "p").ok());
  X.translation().x() = std::nan("");
  EXPECT_EQ(ReasonOf(ValidatePose(X, "p")), "NON_FINITE_VALUE");
  X = Eigen::Isometry3d::Identity();
  X.linear()(0, 0) = 2;
  EXPECT_EQ(ReasonOf(ValidatePose(X, "p")), "INVALID_POSE");
}

TEST(ValidatePose, RejectsPositionsBeyondTheLargestCoordinate) {
  Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
  X.translation() = Eigen::Vector3d(-kMaxCoordinateM, 0, kMaxCoordinateM);
  EXPECT_TRUE(ValidatePose(X, "p").ok());
  X.translation().y() = 1e160;
  const Status s = ValidatePose(X, "object 'far'");
  EXPECT_EQ(ReasonOf(s), "COORDINATE_OUT_OF_RANGE");
  EXPECT_EQ(
      s.message(),
      "object 'far': position (-1e+06, 1e+160, 1e+06) is farther than 1e+06 m from the origin");
}

}  // namespace
}  // namespace trajopt
