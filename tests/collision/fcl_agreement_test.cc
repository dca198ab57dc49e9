// Bullet (the optimizer's checker) against FCL (the validator's) on random
// convex pairs: two independent implementations of the same distances.

#include <limits>
#include <random>
#include <vector>

#include <fcl/fcl.h>
#include <gtest/gtest.h>

#include "engine/collision/narrowphase.h"

namespace trajopt::collision {
namespace {

struct Pair {
  Shape a, b;
  std::shared_ptr<fcl::CollisionGeometryd> fcl_a, fcl_b;
};

std::shared_ptr<fcl::CollisionGeometryd> ToFcl(const Shape& shape) {
  if (const auto* box = std::get_if<Box>(&shape)) {
    return std::make_shared<fcl::Boxd>(box->size_m);
  }
  if (const auto* sphere = std::get_if<Sphere>(&shape)) {
    return std::make_shared<fcl::Sphered>(sphere->radius_m);
  }
  if (const auto* cyl = std::get_if<Cylinder>(&shape)) {
    return std::make_shared<fcl::Cylinderd>(cyl->radius_m, cyl->length_m);
  }
  const auto& cap = std::get<Capsule>(shape);
  return std::make_shared<fcl::Capsuled>(cap.radius_m, cap.length_m);
}

Shape RandomShape(int kind, std::mt19937& rng) {
  std::uniform_real_distribution<double> size(0.05, 0.4);
  switch (kind) {
    case 0:
      return Box{Eigen::Vector3d(size(rng), size(rng), size(rng))};
    case 1:
      return Sphere{size(rng) / 2};
    case 2:
      return Cylinder{size(rng) / 2, size(rng)};
    default:
      return Capsule{size(rng) / 2, size(rng)};
  }
}

Eigen::Isometry3d RandomPose(std::mt19937& rng, double spread) {
  std::uniform_real_distribution<double> u(-1, 1);
  Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
  X.linear() = Eigen::Quaterniond(u(rng), u(rng), u(rng), u(rng)).normalized().matrix();
  X.translation() = spread * Eigen::Vector3d(u(rng), u(rng), u(rng));
  return X;
}

double BulletDistance(const Shape& a, const Eigen::Isometry3d& X_WA, const Shape& b,
                      const Eigen::Isometry3d& X_WB) {
  auto pa = MakeConvexPieces(a, MeshUse::kHull, "a");
  auto pb = MakeConvexPieces(b, MeshUse::kHull, "b");
  return SignedDistance(*pa->front(), X_WA, *pb->front(), X_WB).distance;
}

// Separated pairs of every kind: FCL's GJK distance.
TEST(BulletAgreesWithFcl, OnTheDistanceOfRandomSeparatedConvexPairs) {
  std::mt19937 rng(21);
  int separated = 0;
  for (int i = 0; i < 2000 && separated < 400; ++i) {
    const Shape a = RandomShape(i % 4, rng), b = RandomShape((i / 4) % 4, rng);
    const Eigen::Isometry3d X_WA = RandomPose(rng, 0.4), X_WB = RandomPose(rng, 0.4);
    fcl::CollisionObjectd oa(ToFcl(a), X_WA), ob(ToFcl(b), X_WB);
    fcl::DistanceRequestd request;
    request.gjk_solver_type = fcl::GST_INDEP;
    request.distance_tolerance = 1e-9;
    fcl::DistanceResultd result;
    fcl::distance(&oa, &ob, request, result);
    if (result.min_distance <= 1e-3) continue;
    ++separated;
    // Two curved bodies (cylinder-cylinder): Bullet's GJK stops with its
    // witness distance up to ~2e-4 m above the support-function lower bound.
    const bool curved = a.index() == 2 && b.index() == 2;
    EXPECT_NEAR(BulletDistance(a, X_WA, b, X_WB), result.min_distance, curved ? 5e-4 : 1e-5)
        << "pair " << i << " kinds " << a.index() << "," << b.index();
  }
  EXPECT_EQ(separated, 400);
}

// Exact box-box signed distance when overlapping: the largest separation over
// the 15 separating-axis candidates (face normals and edge cross products).
double BoxBoxOverlap(const Box& a, const Eigen::Isometry3d& X_WA, const Box& b,
                     const Eigen::Isometry3d& X_WB) {
  std::vector<Eigen::Vector3d> axes;
  for (int i = 0; i < 3; ++i) {
    axes.push_back(X_WA.linear().col(i));
    axes.push_back(X_WB.linear().col(i));
    for (int j = 0; j < 3; ++j) {
      const Eigen::Vector3d c = X_WA.linear().col(i).cross(X_WB.linear().col(j));
      if (c.norm() > 1e-9) axes.push_back(c.normalized());
    }
  }
  double best = -std::numeric_limits<double>::infinity();
  const Eigen::Vector3d d = X_WA.translation() - X_WB.translation();
  for (const auto& n : axes) {
    const double ra = (X_WA.linear().transpose() * n).cwiseAbs().dot(a.size_m / 2);
    const double rb = (X_WB.linear().transpose() * n).cwiseAbs().dot(b.size_m / 2);
    best = std::max(best, std::abs(n.dot(d)) - ra - rb);
  }
  return best;
}

// Overlapping pairs against FCL's penetration depth where FCL has exact
// algorithms (sphere-box, sphere-sphere, sphere-capsule), and box-box against
// the exact separating-axis value: FCL's box-box depth (ODE's dBoxBox) is up
// to several mm deeper than the minimal translation, so it is no reference.
TEST(BulletAgreesWithFcl, OnThePenetrationDepthOfRandomOverlappingPairs) {
  std::mt19937 rng(22);
  const int kinds[][2] = {{0, 0}, {1, 0}, {1, 1}, {1, 3}};
  int overlapping = 0;
  for (int i = 0; i < 4000 && overlapping < 400; ++i) {
    const auto& kind = kinds[i % 4];
    const Shape a = RandomShape(kind[0], rng), b = RandomShape(kind[1], rng);
    const Eigen::Isometry3d X_WA = RandomPose(rng, 0.1), X_WB = RandomPose(rng, 0.1);
    fcl::CollisionObjectd oa(ToFcl(a), X_WA), ob(ToFcl(b), X_WB);
    fcl::CollisionRequestd request(1, /*enable_contact=*/true);
    fcl::CollisionResultd result;
    if (fcl::collide(&oa, &ob, request, result) == 0) continue;
    const double depth = result.getContact(0).penetration_depth;
    if (depth < 1e-3) continue;
    ++overlapping;
    const double expected =
        kind[0] == 0 ? BoxBoxOverlap(std::get<Box>(a), X_WA, std::get<Box>(b), X_WB) : -depth;
    EXPECT_NEAR(BulletDistance(a, X_WA, b, X_WB), expected, 1e-6)
        << "pair " << i << " kinds " << kind[0] << "," << kind[1];
  }
  EXPECT_EQ(overlapping, 400);
}

}  // namespace
}  // namespace trajopt::collision
