#include "engine/collision/convex_hull_shape.h"

#include <algorithm>
#include <cmath>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include <BulletCollision/CollisionShapes/btConvexHullShape.h>
#include <gtest/gtest.h>

#include "engine/collision/narrowphase.h"
#include "tests/collision/hulls.h"
#include "tests/collision/mbm_scene.h"
#include "tests/support/shared_data.h"

namespace trajopt::collision {
namespace {

// Bullet's own hull, which scans every vertex: the reference.
std::shared_ptr<btConvexHullShape> ScanningHull(const std::vector<Eigen::Vector3d>& points) {
  auto hull = std::make_shared<btConvexHullShape>();
  hull->setMargin(0);
  for (const auto& p : points) hull->addPoint(ToBt(p), false);
  hull->recalcLocalAabb();
  return hull;
}

struct NamedHull {
  std::string name;
  ConvexHull hull;
};

// Every mesh hull of the Panda's links; empty (and a failure) if it fails to load.
std::vector<NamedHull> PandaHulls(const std::string& shared) {
  auto model = testing::LoadPanda(shared);
  EXPECT_TRUE(model.ok()) << model.status();
  std::vector<NamedHull> hulls;
  if (!model.ok()) return hulls;
  for (const auto& link : (*model)->links()) {
    for (const auto& geometry : link.collision) {
      if (const auto* mesh = std::get_if<Mesh>(&geometry.shape)) {
        hulls.push_back({link.name, *mesh->hull});
      }
    }
  }
  return hulls;
}

Eigen::Vector3d RandomDirection(std::mt19937& rng) {
  std::normal_distribution<double> normal;
  return Eigen::Vector3d(normal(rng), normal(rng), normal(rng));
}

Eigen::Isometry3d RandomPose(std::mt19937& rng, double spread_m) {
  std::normal_distribution<double> normal;
  std::uniform_real_distribution<double> u(-spread_m, spread_m);
  Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
  X.linear() = Eigen::Quaterniond(normal(rng), normal(rng), normal(rng), normal(rng))
                   .normalized()
                   .toRotationMatrix();
  X.translation() = Eigen::Vector3d(u(rng), u(rng), u(rng));
  return X;
}

// For `count` random directions (and the six axis directions, where flat
// faces tie), the support value of the climbing hull equals the scan's to
// 1e-12 of |v| times the hull's radius, and the point is one of `points`.
void ExpectSupportMatchesScan(const std::vector<Eigen::Vector3d>& points, int count,
                              std::mt19937& rng, const std::string& what) {
  const ConvexHullShape hull(*testing::HullOf(points));
  const auto scan = ScanningHull(points);
  double radius = 0;
  for (const auto& p : points) radius = std::max(radius, p.norm());
  std::vector<Eigen::Vector3d> directions;
  for (int i = 0; i < 3; ++i) {
    directions.push_back(Eigen::Vector3d::Unit(i));
    directions.push_back(-Eigen::Vector3d::Unit(i));
  }
  for (int i = 0; i < count; ++i) directions.push_back(RandomDirection(rng));
  int failures = 0;
  for (const auto& v : directions) {
    const Eigen::Vector3d p = ToEigen(hull.localGetSupportingVertexWithoutMargin(ToBt(v)));
    const Eigen::Vector3d q = ToEigen(scan->localGetSupportingVertexWithoutMargin(ToBt(v)));
    const bool same = std::abs(v.dot(p) - v.dot(q)) <= 1e-12 * v.norm() * radius;
    const bool is_input_point = std::find(points.begin(), points.end(), p) != points.end();
    if ((!same || !is_input_point) && ++failures <= 5) {
      ADD_FAILURE() << what << ": direction " << v.transpose() << " support value " << v.dot(p)
                    << " vs scan " << v.dot(q) << (is_input_point ? "" : " (not an input point)");
    }
  }
  EXPECT_EQ(failures, 0) << what;
}

TEST(ConvexHullShape, SupportValueEqualsTheLinearScanOnEveryPandaLinkHull) {
  TRAJOPT_REQUIRE_SHARED(panda, "robots/panda");
  const auto hulls = PandaHulls(*testing::SharedDir());
  ASSERT_FALSE(hulls.empty());
  std::mt19937 rng(1);
  for (const auto& h : hulls) {
    const ConvexHullShape hull(h.hull);
    EXPECT_EQ(hull.num_vertices(), static_cast<int>(h.hull.vertices.size())) << h.name;
    EXPECT_EQ(hull.climbs(), hull.num_vertices() >= ConvexHullShape::kMinClimbVertices) << h.name;
    ExpectSupportMatchesScan(h.hull.vertices, 5000, rng, h.name);
  }
}

TEST(ConvexHullShape, SupportValueEqualsTheLinearScanOnRandomPointCloudHulls) {
  std::mt19937 rng(2);
  std::uniform_real_distribution<double> u(-1, 1);
  for (int size : {20, 50, 200, 1000, 3000}) {
    // Uniform in a box: few hull vertices, many interior points.
    std::vector<Eigen::Vector3d> box, ball, sphere;
    for (int i = 0; i < size; ++i) {
      box.emplace_back(0.3 * u(rng), 0.1 * u(rng), 0.05 * u(rng));
      ball.push_back(0.2 * RandomDirection(rng));
      // On a sphere: every point is a hull vertex.
      sphere.push_back(0.1 * RandomDirection(rng).normalized() + Eigen::Vector3d(0.5, 0, 0));
    }
    ExpectSupportMatchesScan(box, 2000, rng, "box cloud of " + std::to_string(size));
    ExpectSupportMatchesScan(ball, 2000, rng, "gaussian cloud of " + std::to_string(size));
    ExpectSupportMatchesScan(sphere, 2000, rng, "sphere cloud of " + std::to_string(size));
  }
}

TEST(ConvexHullShape, FlatFacesWithManyCoplanarVerticesStillGiveTheMaximum) {
  // A 64-sided prism: two flat caps of 64 coplanar vertices each, whose
  // supports tie along the axis, plus the cap centres (coplanar, not vertices).
  std::vector<Eigen::Vector3d> prism;
  for (int i = 0; i < 64; ++i) {
    const double a = 2 * M_PI * i / 64;
    prism.emplace_back(0.05 * std::cos(a), 0.05 * std::sin(a), -0.1);
    prism.emplace_back(0.05 * std::cos(a), 0.05 * std::sin(a), 0.1);
  }
  prism.emplace_back(0, 0, 0.1);
  prism.emplace_back(0, 0, -0.1);
  std::mt19937 rng(3);
  ExpectSupportMatchesScan(prism, 5000, rng, "prism");
  EXPECT_TRUE(ConvexHullShape(*testing::HullOf(prism)).climbs());
}

TEST(ConvexHullShape, SmallHullsScanAndDropInteriorPoints) {
  std::vector<Eigen::Vector3d> box;
  for (int i = 0; i < 8; ++i)
    box.emplace_back(i & 1 ? 0.1 : -0.1, i & 2 ? 0.2 : -0.2, i & 4 ? 0.3 : -0.3);
  box.emplace_back(0, 0, 0);
  const ConvexHullShape hull(*testing::HullOf(box));
  EXPECT_FALSE(hull.climbs());
  EXPECT_EQ(hull.num_vertices(), 8);
  std::mt19937 rng(4);
  ExpectSupportMatchesScan(box, 1000, rng, "box");
}

// Both kinds of hull: a NaN direction once made the scanning one index
// vertex -1 (found by fuzzing the service, under AddressSanitizer).
TEST(ConvexHullShape, ZeroAndNonFiniteDirectionsReturnAHullVertex) {
  std::mt19937 rng(5);
  std::vector<Eigen::Vector3d> sphere;
  for (int i = 0; i < 200; ++i) sphere.push_back(RandomDirection(rng).normalized());
  std::vector<Eigen::Vector3d> box;
  for (int i = 0; i < 8; ++i)
    box.emplace_back(i & 1 ? 0.1 : -0.1, i & 2 ? 0.2 : -0.2, i & 4 ? 0.3 : -0.3);
  for (const auto& points : {sphere, box}) {
    const ConvexHullShape hull(*testing::HullOf(points));
    EXPECT_EQ(hull.climbs(), points.size() == sphere.size());
    for (const btVector3& v : {btVector3(0, 0, 0), btVector3(NAN, 0, 1), btVector3(NAN, NAN, NAN),
                               btVector3(INFINITY, 0, 0)}) {
      const Eigen::Vector3d p = ToEigen(hull.localGetSupportingVertexWithoutMargin(v));
      EXPECT_NE(std::find(points.begin(), points.end(), p), points.end()) << p.transpose();
    }
  }
}

TEST(ConvexHullShape, BatchedSupportsEqualSingleSupports) {
  std::mt19937 rng(6);
  std::vector<Eigen::Vector3d> cloud;
  for (int i = 0; i < 500; ++i) cloud.push_back(RandomDirection(rng));
  const ConvexHullShape hull(*testing::HullOf(cloud));
  std::vector<btVector3> directions, supports(100);
  for (int i = 0; i < 100; ++i) directions.push_back(ToBt(RandomDirection(rng).normalized()));
  hull.batchedUnitVectorGetSupportingVertexWithoutMargin(directions.data(), supports.data(), 100);
  for (int i = 0; i < 100; ++i) {
    EXPECT_EQ(supports[i], hull.localGetSupportingVertexWithoutMargin(directions[i]));
  }
}

TEST(ConvexHullShape, KeepsMarginZeroAndHasNoInertia) {
  std::mt19937 rng(8);
  std::vector<Eigen::Vector3d> cloud;
  for (int i = 0; i < 30; ++i) cloud.push_back(RandomDirection(rng));
  ConvexHullShape hull(*testing::HullOf(cloud));
  hull.setMargin(0.04);  // Bullet's default, which would inflate an exact hull
  EXPECT_EQ(hull.getMargin(), 0.0);
  btVector3 inertia(1, 1, 1);
  hull.calculateLocalInertia(1.0, inertia);
  EXPECT_EQ(inertia, btVector3(0, 0, 0));
}

TEST(ConvexHullShape, AabbAtAnyPoseEqualsTheScanningHulls) {
  std::mt19937 rng(7);
  std::vector<Eigen::Vector3d> cloud;
  for (int i = 0; i < 500; ++i) cloud.push_back(0.1 * RandomDirection(rng));
  const ConvexHullShape hull(*testing::HullOf(cloud));
  const auto scan = ScanningHull(cloud);
  for (int i = 0; i < 100; ++i) {
    const btTransform t = ToBt(RandomPose(rng, 1.0));
    btVector3 min_a, max_a, min_b, max_b;
    hull.getAabb(t, min_a, max_a);
    scan->getAabb(t, min_b, max_b);
    EXPECT_LT((ToEigen(min_a) - ToEigen(min_b)).norm(), 1e-12);
    EXPECT_LT((ToEigen(max_a) - ToEigen(max_b)).norm(), 1e-12);
  }
}

// Random pairs of Panda link hulls at random poses (overlapping and apart):
// discrete and swept signed distances equal those of the scanning hull.
TEST(ConvexHullShape, NarrowphaseDistancesOnPandaHullsAreUnchanged) {
  TRAJOPT_REQUIRE_SHARED(panda, "robots/panda");
  const auto hulls = PandaHulls(*testing::SharedDir());
  ASSERT_GE(hulls.size(), 2u);
  std::vector<std::shared_ptr<const btConvexShape>> climbing, scanning;
  for (const auto& h : hulls) {
    climbing.push_back(std::make_shared<ConvexHullShape>(h.hull));
    scanning.push_back(ScanningHull(h.hull.vertices));
  }
  std::mt19937 rng(8);
  std::uniform_int_distribution<size_t> pick(0, hulls.size() - 1);
  int overlapping = 0;
  for (int trial = 0; trial < 500; ++trial) {
    const size_t i = pick(rng), j = pick(rng);
    const Eigen::Isometry3d X_A = RandomPose(rng, 0.15), X_B = RandomPose(rng, 0.15);
    const auto new_sd = SignedDistance(*climbing[i], X_A, *climbing[j], X_B);
    const auto old_sd = SignedDistance(*scanning[i], X_A, *scanning[j], X_B);
    EXPECT_NEAR(new_sd.distance, old_sd.distance, 1e-9) << hulls[i].name << " " << hulls[j].name;
    overlapping += old_sd.distance < 0;

    const Eigen::Isometry3d X_A1 = X_A * RandomPose(rng, 0.05);
    const auto new_swept = SweptSignedDistance(*climbing[i], X_A, X_A1, *climbing[j], X_B, X_B);
    const auto old_swept = SweptSignedDistance(*scanning[i], X_A, X_A1, *scanning[j], X_B, X_B);
    EXPECT_NEAR(new_swept.distance, old_swept.distance, 1e-9)
        << hulls[i].name << " " << hulls[j].name << " (swept)";
  }
  // Both GJK (apart) and EPA (overlapping) were exercised.
  EXPECT_GT(overlapping, 50);
  EXPECT_LT(overlapping, 450);
}

}  // namespace
}  // namespace trajopt::collision
