#include "engine/collision/narrowphase.h"

#include <algorithm>
#include <cmath>

#include <Eigen/Cholesky>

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

// The largest Separation along the frame axes of A and B, both ways (a
// box's face normals are among them), and that axis.
double BestFrameAxis(const btConvexShape& a, const Eigen::Isometry3d& X_WA, const btConvexShape& b,
                     const Eigen::Isometry3d& X_WB, Eigen::Vector3d* best_axis) {
  double best = -std::numeric_limits<double>::infinity();
  for (int i = 0; i < 3; ++i) {
    for (const Eigen::Vector3d& axis :
         {Eigen::Vector3d(X_WA.linear().col(i)), Eigen::Vector3d(X_WB.linear().col(i))}) {
      for (const Eigen::Vector3d& n : {axis, Eigen::Vector3d(-axis)}) {
        const double s = Separation(a, X_WA, b, X_WB, n);
        if (s > best) {
          best = s;
          *best_axis = n;
        }
      }
    }
  }
  return best;
}

// Eq. 23: the weight of p0 in the convex combination that approximates p.
double Alpha(const Eigen::Vector3d& p, const Eigen::Vector3d& p0, const Eigen::Vector3d& p1) {
  const double d0 = (p0 - p).norm();
  const double d1 = (p1 - p).norm();
  // Coincident supports (a body that does not move): either weight is exact.
  return d0 + d1 > 1e-12 ? d1 / (d0 + d1) : 0.5;
}

// Supports along the normal closer than this (m) count as equal.
constexpr double kEqualSupportM = 1e-9;

// The split of a swept side's witness p_W without a simplex (SweptWitness).
SweptWitness SplitBySupports(const btConvexShape& shape, const Eigen::Isometry3d& X_W0,
                             const Eigen::Isometry3d& X_W1, const Eigen::Vector3d& p_W,
                             const Eigen::Vector3d& towards_other_W) {
  SweptWitness w;
  w.p_W = p_W;
  if (X_W0.matrix() == X_W1.matrix()) {
    w.p0_W = w.p1_W = p_W;
    w.alpha = 0.5;
    return w;
  }
  w.p0_W = SupportPoint(shape, X_W0, towards_other_W);
  w.p1_W = SupportPoint(shape, X_W1, towards_other_W);
  const double ahead = towards_other_W.dot(w.p0_W - w.p1_W);
  if (ahead > kEqualSupportM) {
    w.alpha = 1;
    w.p0_W = p_W;
  } else if (ahead < -kEqualSupportM) {
    w.alpha = 0;
    w.p1_W = p_W;
  } else {
    w.alpha = Alpha(p_W, w.p0_W, w.p1_W);
  }
  return w;
}

// The weights lambda (summing to 1) of the point of the affine hull of the
// simplex `w` (n <= 3 points) closest to the origin: GJK's closest point,
// since its simplex keeps only the points whose weights are positive.
// False for a degenerate simplex or weights outside [0, 1].
bool SimplexWeights(const btVector3* w, int n, double* lambda) {
  if (n < 1 || n > 3) return false;
  lambda[0] = 1;
  if (n > 1) {
    // lambda_0 = 1 - sum mu, (lambda_1, lambda_2) = mu with E'E mu = -E' w_0.
    const Eigen::Vector3d w0 = ToEigen(w[0]);
    Eigen::Matrix<double, 3, 2> E = Eigen::Matrix<double, 3, 2>::Zero();
    for (int i = 1; i < n; ++i) E.col(i - 1) = ToEigen(w[i]) - w0;
    Eigen::Matrix2d G = E.transpose() * E;
    if (n == 2) G(1, 1) = 1;  // the unused second column: mu_2 = 0
    const Eigen::LDLT<Eigen::Matrix2d> ldlt(G);
    if (ldlt.info() != Eigen::Success || !(ldlt.rcond() > 1e-12)) return false;
    const Eigen::Vector2d mu = ldlt.solve(-E.transpose() * w0);
    for (int i = 1; i < n; ++i) {
      lambda[i] = mu(i - 1);
      lambda[0] -= mu(i - 1);
    }
  }
  constexpr double kSlack = 1e-9;
  for (int i = 0; i < n; ++i) {
    if (!(lambda[i] >= -kSlack && lambda[i] <= 1 + kSlack)) return false;
  }
  return true;
}

// One swept side's split from GJK's simplex (SweptWitness): `points` are the
// side's simplex points in GJK's frame (the world less `offset`), `lambda`
// their weights, `towards_other_W` the unit normal towards the other body,
// along which the margin (a sphere's or capsule's radius) is added. False
// when a point is not one the shape remembers.
bool SplitBySimplex(const SweptConvexShape& shape, const btVector3* points, const double* lambda,
                    int n, const btVector3& offset, const Eigen::Vector3d& towards_other_W,
                    SweptWitness* w) {
  Eigen::Vector3d sum[2] = {Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero()};
  double weight[2] = {0, 0};
  for (int i = 0; i < n; ++i) {
    const btVector3 p = points[i] + offset;
    const int pose = shape.PoseOf(p, 1e-9 * (1 + p.length()));
    if (pose < 0) return false;
    sum[pose] += lambda[i] * ToEigen(p);
    weight[pose] += lambda[i];
  }
  const Eigen::Vector3d margin_W = shape.getMargin() * towards_other_W;
  w->alpha = std::clamp(weight[0] / (weight[0] + weight[1]), 0.0, 1.0);
  // A pose without weight keeps the witness as its point (it adds nothing).
  w->p0_W = weight[0] > 0 ? Eigen::Vector3d(sum[0] / weight[0] + margin_W) : w->p_W;
  w->p1_W = weight[1] > 0 ? Eigen::Vector3d(sum[1] / weight[1] + margin_W) : w->p_W;
  return true;
}

// SignedDistance, telling in *by_gjk whether the answer is GJK's (bodies
// apart, below the bound): then `simplex` holds GJK's last simplex, whose
// closest point to the origin is the witness pair's difference of cores.
SignedDistanceResult Measure(const btConvexShape& a, const Eigen::Isometry3d& X_WA,
                             const btConvexShape& b, const Eigen::Isometry3d& X_WB,
                             double max_distance_m, btVoronoiSimplexSolver* simplex, bool* by_gjk);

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
  bool by_gjk = false;
  return Measure(a, X_WA, b, X_WB, max_distance_m, &simplex, &by_gjk);
}

namespace {

// Below this distance (m) GJK's answer for bodies apart is unreliable:
// Bullet's GJK stops on its progress, not its bounds, and at a touch its
// normal is the direction of a vector of rounding errors. Measured on a box
// corner touching a cube's face: at sd = 0 and 1e-9 m the normal was 1.48
// rad off, at 8e-7 m 0.375 rad off with the distance 6.2e-8 m too large;
// from 1e-5 m on exact.
constexpr double kTouchBandM = 1e-5;
// How far B moves away from A to re-measure a pair in that band: far enough
// for GJK to be exact, near enough that the features that touch stay those
// that face each other (a millimetre beside them along a wrong normal).
constexpr double kTouchShiftM = 1e-3;

// Measure without the touching band's re-measurement.
SignedDistanceResult MeasureOnce(const btConvexShape& a, const Eigen::Isometry3d& X_WA,
                                 const btConvexShape& b, const Eigen::Isometry3d& X_WB,
                                 double max_distance_m, btVoronoiSimplexSolver* simplex,
                                 bool* by_gjk);

SignedDistanceResult Measure(const btConvexShape& a, const Eigen::Isometry3d& X_WA,
                             const btConvexShape& b, const Eigen::Isometry3d& X_WB,
                             double max_distance_m, btVoronoiSimplexSolver* simplex, bool* by_gjk) {
  SignedDistanceResult result = MeasureOnce(a, X_WA, b, X_WB, max_distance_m, simplex, by_gjk);
  if (!*by_gjk || result.distance >= kTouchBandM) return result;
  // Touching or nearly: B moved away along GJK's doubtful normal, GJK finds
  // the contact normal (a face's normal, or the cross product of two edges,
  // does not change as B moves); moved away along that one, B's features
  // face A's as they do here, so GJK's witness on A is that of the touch.
  // The distance is the separation along it (Eq. 17), a lower bound of sd
  // that is sd for the right normal, or along a frame axis (a box's face
  // normal, exact where the away normal is a rounding off) that separates
  // the bodies better. GJK's own normal is not a candidate.
  *by_gjk = false;
  Eigen::Vector3d n_W = result.n_W;
  SignedDistanceResult away;
  for (int i = 0; i < 2; ++i) {
    Eigen::Isometry3d X_WB_away = X_WB;
    X_WB_away.translation() -= kTouchShiftM * n_W;
    bool away_by_gjk = false;
    away = MeasureOnce(a, X_WA, b, X_WB_away, std::numeric_limits<double>::infinity(), simplex,
                       &away_by_gjk);
    n_W = away.n_W;
  }
  Eigen::Vector3d axis;
  const double along_axis = BestFrameAxis(a, X_WA, b, X_WB, &axis);
  const double along_normal = Separation(a, X_WA, b, X_WB, n_W);
  result.distance = std::max(along_normal, along_axis);
  result.n_W = along_normal >= along_axis ? n_W : axis;
  result.p_WA = away.p_WA;
  result.p_WB = away.p_WA - result.n_W * result.distance;
  return result;
}

SignedDistanceResult MeasureOnce(const btConvexShape& a, const Eigen::Isometry3d& X_WA,
                                 const btConvexShape& b, const Eigen::Isometry3d& X_WB,
                                 double max_distance_m, btVoronoiSimplexSolver* simplex,
                                 bool* by_gjk) {
  *by_gjk = false;
  btGjkEpaPenetrationDepthSolver epa;
  btGjkPairDetector gjk(&a, &b, simplex, &epa);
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
    if (have_result && result.distance >= 0) {  // GJK: exact
      *by_gjk = true;
      return result;
    }
  }

  // Overlap (or no answer): re-measure along the EPA normal and the frame axes.
  Eigen::Vector3d axis;
  double best = BestFrameAxis(a, X_WA, b, X_WB, &axis);
  if (have_result) {
    const double along_epa = Separation(a, X_WA, b, X_WB, result.n_W);
    if (along_epa >= best) {
      best = along_epa;
      axis = result.n_W;
    }
  }
  // EPA's own answer stands when its normal achieves its depth.
  constexpr double kTolerance = 1e-9;
  if (have_result && best <= result.distance + kTolerance &&
      Separation(a, X_WA, b, X_WB, result.n_W) >= result.distance - kTolerance) {
    return result;
  }
  result.n_W = axis;
  result.distance = best;
  result.p_WA = SupportPoint(a, X_WA, -result.n_W);
  result.p_WB = result.p_WA - result.n_W * result.distance;
  return result;
}

}  // namespace

SweptDistanceResult SweptSignedDistance(const btConvexShape& a, const Eigen::Isometry3d& X_WA0,
                                        const Eigen::Isometry3d& X_WA1, const btConvexShape& b,
                                        const Eigen::Isometry3d& X_WB0,
                                        const Eigen::Isometry3d& X_WB1, double max_distance_m) {
  const SweptConvexShape swept_a(a, X_WA0, X_WA1);
  const Eigen::Isometry3d I = Eigen::Isometry3d::Identity();
  const bool b_moves = X_WB0.matrix() != X_WB1.matrix();
  // B's hull only when it moves: a static B costs one plain support call.
  const SweptConvexShape swept_b(b, X_WB0, b_moves ? X_WB1 : X_WB0);
  const btConvexShape& shape_b = b_moves ? static_cast<const btConvexShape&>(swept_b) : b;
  const Eigen::Isometry3d& X_WB = b_moves ? I : X_WB0;
  btVoronoiSimplexSolver simplex;
  bool by_gjk = false;
  const SignedDistanceResult sd =
      Measure(swept_a, I, shape_b, X_WB, max_distance_m, &simplex, &by_gjk);
  SweptDistanceResult result;
  result.distance = sd.distance;
  result.n_W = sd.n_W;
  result.a.p_W = sd.p_WA;
  result.b.p_W = sd.p_WB;
  // GJK's frame: btGjkPairDetector moves both bodies by minus the midpoint
  // of their origins before it runs.
  const btVector3 offset = (ToBt(I).getOrigin() + ToBt(X_WB).getOrigin()) * btScalar(0.5);
  btVector3 P[4], Q[4], W[4];
  double lambda[4];
  const int n = by_gjk ? simplex.getSimplex(P, Q, W) : 0;
  const bool split = by_gjk && SimplexWeights(W, n, lambda) &&
                     SplitBySimplex(swept_a, P, lambda, n, offset, -sd.n_W, &result.a) &&
                     (!b_moves || SplitBySimplex(swept_b, Q, lambda, n, offset, sd.n_W, &result.b));
  if (!split) result.a = SplitBySupports(a, X_WA0, X_WA1, sd.p_WA, -sd.n_W);
  if (!split || !b_moves) result.b = SplitBySupports(b, X_WB0, X_WB1, sd.p_WB, sd.n_W);
  return result;
}

SweptConvexShape::SweptConvexShape(const btConvexShape& base, const Eigen::Isometry3d& X_W0,
                                   const Eigen::Isometry3d& X_W1)
    : SupportShape(base.getMargin()), base_(&base), X_W0_(ToBt(X_W0)), X_W1_(ToBt(X_W1)) {}

btVector3 SweptConvexShape::localGetSupportingVertexWithoutMargin(const btVector3& v) const {
  const btVector3 s0 = X_W0_ * base_->localGetSupportingVertexWithoutMargin(v * X_W0_.getBasis());
  const btVector3 s1 = X_W1_ * base_->localGetSupportingVertexWithoutMargin(v * X_W1_.getBasis());
  const int pose = s0.dot(v) >= s1.dot(v) ? 0 : 1;  // Eq. 22
  const btVector3& s = pose == 0 ? s0 : s1;
  supports_[num_supports_++ % kPosesKept] = {s, pose};
  return s;
}

int SweptConvexShape::PoseOf(const btVector3& p, double tolerance) const {
  const long long first = std::max(0LL, num_supports_ - kPosesKept);
  for (long long i = num_supports_ - 1; i >= first; --i) {
    const Support& s = supports_[i % kPosesKept];
    if ((s.p - p).length2() <= tolerance * tolerance) return s.pose;
  }
  return -1;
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
