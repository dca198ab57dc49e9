#include "engine/collision/narrowphase.h"

#include <algorithm>
#include <array>
#include <cmath>

#include <BulletCollision/CollisionShapes/btBoxShape.h>
#include <BulletCollision/CollisionShapes/btCapsuleShape.h>
#include <BulletCollision/CollisionShapes/btCylinderShape.h>
#include <BulletCollision/CollisionShapes/btSphereShape.h>
#include <BulletCollision/CollisionShapes/btTriangleShape.h>
#include <BulletCollision/NarrowPhaseCollision/btGjkEpaPenetrationDepthSolver.h>
#include <BulletCollision/NarrowPhaseCollision/btGjkPairDetector.h>
#include <BulletCollision/NarrowPhaseCollision/btPointCollector.h>
#include <BulletCollision/NarrowPhaseCollision/btVoronoiSimplexSolver.h>
#include <fmt/format.h>

#include "engine/collision/convex_hull_shape.h"

namespace trajopt::collision {
namespace {

ConvexShapePtr MakeHull(const ConvexHull& hull) { return std::make_shared<ConvexHullShape>(hull); }

// Overlap of A and B along the unit direction n (from B to A):
// min over A of n.p minus max over B of n.p (Eq. 17 before the max over n).
double Separation(const btConvexShape& a, const Eigen::Isometry3d& X_WA, const btConvexShape& b,
                  const Eigen::Isometry3d& X_WB, const Eigen::Vector3d& n) {
  return n.dot(SupportPoint(a, X_WA, -n)) - n.dot(SupportPoint(b, X_WB, n));
}

// Eq. 23: the weight of p0 in the convex combination that approximates p.
double Alpha(const Eigen::Vector3d& p, const Eigen::Vector3d& p0, const Eigen::Vector3d& p1) {
  const double d0 = (p0 - p).norm();
  const double d1 = (p1 - p).norm();
  // Coincident supports (a body that does not move): either weight is exact.
  return d0 + d1 > 1e-12 ? d1 / (d0 + d1) : 0.5;
}

SweptWitness SweptSide(const btConvexShape& shape, const Eigen::Isometry3d& X_W0,
                       const Eigen::Isometry3d& X_W1, const Eigen::Vector3d& p_W,
                       const Eigen::Vector3d& towards_other_W) {
  SweptWitness w;
  w.p_W = p_W;
  w.p0_W = SupportPoint(shape, X_W0, towards_other_W);
  w.p1_W = SupportPoint(shape, X_W1, towards_other_W);
  w.alpha = Alpha(p_W, w.p0_W, w.p1_W);
  return w;
}

}  // namespace

StatusOr<std::vector<ConvexShapePtr>> MakeConvexPieces(const Shape& shape, MeshUse mesh_use,
                                                       std::string_view what,
                                                       MeshModel mesh_model) {
  TRAJOPT_RETURN_IF_ERROR(ValidateShape(shape, what));
  std::vector<ConvexShapePtr> pieces;
  if (const auto* box = std::get_if<Box>(&shape)) {
    auto s = std::make_shared<btBoxShape>(ToBt(Eigen::Vector3d(box->size_m / 2)));
    s->setMargin(0);  // keeps the half extents: Bullet re-derives the core from them
    pieces.push_back(std::move(s));
  } else if (const auto* sphere = std::get_if<Sphere>(&shape)) {
    pieces.push_back(std::make_shared<btSphereShape>(sphere->radius_m));
  } else if (const auto* cyl = std::get_if<Cylinder>(&shape)) {
    auto s = std::make_shared<btCylinderShapeZ>(
        btVector3(cyl->radius_m, cyl->radius_m, cyl->length_m / 2));
    s->setMargin(0);
    pieces.push_back(std::move(s));
  } else if (const auto* cap = std::get_if<Capsule>(&shape)) {
    pieces.push_back(std::make_shared<btCapsuleShapeZ>(cap->radius_m, cap->length_m));
  } else if (const auto* mesh = std::get_if<Mesh>(&shape)) {
    if (mesh_model == MeshModel::kDecomposition ||
        (mesh_model == MeshModel::kAuto && DecomposesByDefault(*mesh))) {
      TRAJOPT_ASSIGN_OR_RETURN(std::shared_ptr<const ConvexDecomposition> decomposition,
                               DecomposeMesh(*mesh, DecompositionOptions{}, what));
      for (const ConvexHull& piece : decomposition->pieces) pieces.push_back(MakeHull(piece));
    } else if (mesh_model == MeshModel::kHull || mesh_use == MeshUse::kHull) {
      pieces.push_back(MakeHull(*mesh->hull));
    } else {
      // ValidateShape has refused meshes of zero-area triangles only; a
      // triangle of zero area adds nothing a closed mesh does not cover.
      const auto& v = mesh->triangles->vertices;
      for (const auto& t : mesh->triangles->triangles) {
        if (HasZeroArea(*mesh->triangles, t)) continue;
        auto s = std::make_shared<btTriangleShape>(ToBt(v[t[0]]), ToBt(v[t[1]]), ToBt(v[t[2]]));
        s->setMargin(0);
        pieces.push_back(std::move(s));
      }
    }
  } else if (const auto* convex = std::get_if<ConvexMesh>(&shape)) {
    pieces.push_back(MakeHull(*convex->hull));
  }
  return pieces;
}

double BoundingRadius(const Shape& shape) {
  auto farthest = [](const std::vector<Eigen::Vector3d>& points) {
    double r = 0;
    for (const auto& p : points) r = std::max(r, p.norm());
    return r;
  };
  if (const auto* box = std::get_if<Box>(&shape)) return box->size_m.norm() / 2;
  if (const auto* sphere = std::get_if<Sphere>(&shape)) return sphere->radius_m;
  if (const auto* cyl = std::get_if<Cylinder>(&shape)) {
    return std::hypot(cyl->radius_m, cyl->length_m / 2);
  }
  if (const auto* cap = std::get_if<Capsule>(&shape)) return cap->radius_m + cap->length_m / 2;
  if (const auto* mesh = std::get_if<Mesh>(&shape)) return farthest(mesh->hull->vertices);
  return farthest(std::get<ConvexMesh>(shape).hull->vertices);
}

Eigen::Vector3d SupportPoint(const btConvexShape& shape, const Eigen::Isometry3d& X_WS,
                             const Eigen::Vector3d& v_W) {
  const Eigen::Vector3d v_S = X_WS.linear().transpose() * v_W;
  return X_WS * ToEigen(shape.localGetSupportingVertex(ToBt(v_S)));
}

SignedDistanceResult SignedDistance(const btConvexShape& a, const Eigen::Isometry3d& X_WA,
                                    const btConvexShape& b, const Eigen::Isometry3d& X_WB,
                                    double max_distance_m) {
  btVoronoiSimplexSolver simplex;
  btGjkEpaPenetrationDepthSolver epa;
  btGjkPairDetector gjk(&a, &b, &simplex, &epa);
  btDiscreteCollisionDetectorInterface::ClosestPointInput input;
  input.m_transformA = ToBt(X_WA);
  input.m_transformB = ToBt(X_WB);
  // GJK measures the cores; the margins (sphere and capsule radii) come off after.
  const double core_bound = max_distance_m + a.getMargin() + b.getMargin();
  input.m_maximumDistanceSquared =
      std::isfinite(core_bound) && core_bound >= 0 ? core_bound * core_bound : BT_LARGE_FLOAT;
  btPointCollector collector;
  gjk.getClosestPoints(input, collector, nullptr);

  SignedDistanceResult result;
  bool have_result = collector.m_hasResult && std::isfinite(collector.m_distance);
  // GJK found a separating axis proving the cores farther apart than the
  // bound (btGjkPairDetector marks that exit with 10); its point pair is
  // whatever the simplex held then, so only "beyond the bound" is known.
  constexpr int kProvenBeyondBound = 10;
  if (gjk.m_degenerateSimplex == kProvenBeyondBound) {
    if (have_result) {
      result.n_W = ToEigen(collector.m_normalOnBInWorld).normalized();
      result.p_WB = ToEigen(collector.m_pointInWorld);
    }
    result.distance =
        std::max(have_result ? collector.m_distance : max_distance_m,
                 std::nextafter(max_distance_m, std::numeric_limits<double>::infinity()));
    result.p_WA = result.p_WB + result.n_W * result.distance;
    return result;
  }
  if (have_result) {
    result.n_W = ToEigen(collector.m_normalOnBInWorld).normalized();
    result.distance = collector.m_distance;
    result.p_WB = ToEigen(collector.m_pointInWorld);
    result.p_WA = result.p_WB + result.n_W * result.distance;
    have_result = result.n_W.allFinite();
    if (have_result && result.distance >= 0) return result;  // GJK: exact
  }

  // Overlap (or no answer): re-measure along the EPA normal and the frame axes.
  std::array<Eigen::Vector3d, 13> axes;
  int num_axes = 0;
  if (have_result) axes[num_axes++] = result.n_W;
  for (int i = 0; i < 3; ++i) {
    for (const Eigen::Vector3d& axis :
         {Eigen::Vector3d(X_WA.linear().col(i)), Eigen::Vector3d(X_WB.linear().col(i))}) {
      axes[num_axes++] = axis;
      axes[num_axes++] = -axis;
    }
  }
  double best = -std::numeric_limits<double>::infinity();
  int best_axis = 0;
  for (int i = 0; i < num_axes; ++i) {
    const double s = Separation(a, X_WA, b, X_WB, axes[i]);
    if (s > best) {
      best = s;
      best_axis = i;
    }
  }
  // EPA's own answer stands when its normal achieves its depth.
  constexpr double kTolerance = 1e-9;
  if (have_result && best <= result.distance + kTolerance &&
      Separation(a, X_WA, b, X_WB, result.n_W) >= result.distance - kTolerance) {
    return result;
  }
  result.n_W = axes[best_axis];
  result.distance = best;
  result.p_WA = SupportPoint(a, X_WA, -result.n_W);
  result.p_WB = result.p_WA - result.n_W * result.distance;
  return result;
}

SweptDistanceResult SweptSignedDistance(const btConvexShape& a, const Eigen::Isometry3d& X_WA0,
                                        const Eigen::Isometry3d& X_WA1, const btConvexShape& b,
                                        const Eigen::Isometry3d& X_WB0,
                                        const Eigen::Isometry3d& X_WB1, double max_distance_m) {
  const SweptConvexShape swept_a(a, X_WA0, X_WA1);
  const Eigen::Isometry3d I = Eigen::Isometry3d::Identity();
  SignedDistanceResult sd;
  if (X_WB0.matrix() == X_WB1.matrix()) {
    sd = SignedDistance(swept_a, I, b, X_WB0, max_distance_m);
  } else {
    const SweptConvexShape swept_b(b, X_WB0, X_WB1);
    sd = SignedDistance(swept_a, I, swept_b, I, max_distance_m);
  }
  SweptDistanceResult result;
  result.distance = sd.distance;
  result.n_W = sd.n_W;
  result.a = SweptSide(a, X_WA0, X_WA1, sd.p_WA, -sd.n_W);
  result.b = SweptSide(b, X_WB0, X_WB1, sd.p_WB, sd.n_W);
  return result;
}

SweptConvexShape::SweptConvexShape(const btConvexShape& base, const Eigen::Isometry3d& X_W0,
                                   const Eigen::Isometry3d& X_W1)
    : SupportShape(base.getMargin()), base_(&base), X_W0_(ToBt(X_W0)), X_W1_(ToBt(X_W1)) {}

btVector3 SweptConvexShape::localGetSupportingVertexWithoutMargin(const btVector3& v) const {
  const btVector3 s0 = X_W0_ * base_->localGetSupportingVertexWithoutMargin(v * X_W0_.getBasis());
  const btVector3 s1 = X_W1_ * base_->localGetSupportingVertexWithoutMargin(v * X_W1_.getBasis());
  return s0.dot(v) >= s1.dot(v) ? s0 : s1;  // Eq. 22
}

void SweptConvexShape::getAabb(const btTransform& t, btVector3& aabb_min,
                               btVector3& aabb_max) const {
  btVector3 min0, max0, min1, max1;
  base_->getAabb(t * X_W0_, min0, max0);
  base_->getAabb(t * X_W1_, min1, max1);
  aabb_min = min0;
  aabb_min.setMin(min1);
  aabb_max = max0;
  aabb_max.setMax(max1);
}

}  // namespace trajopt::collision
