#include "engine/collision/narrowphase.h"

#include <cmath>
#include <random>

#include <gtest/gtest.h>

#include "engine/common/convex_hull.h"
#include "tests/collision/hulls.h"

namespace trajopt::collision {
namespace {

constexpr double kTol = 1e-6;

ConvexShapePtr Piece(const Shape& shape) {
  auto pieces = MakeConvexPieces(shape, MeshUse::kHull, "test shape");
  EXPECT_TRUE(pieces.ok()) << pieces.status();
  return pieces->front();
}

Eigen::Isometry3d At(double x, double y, double z,
                     const Eigen::Matrix3d& R = Eigen::Matrix3d::Identity()) {
  Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
  X.linear() = R;
  X.translation() = Eigen::Vector3d(x, y, z);
  return X;
}

Eigen::Matrix3d Rot(double angle, const Eigen::Vector3d& axis) {
  return Eigen::AngleAxisd(angle, axis.normalized()).toRotationMatrix();
}

ConvexShapePtr UnitBox() { return Piece(Box{Eigen::Vector3d::Ones()}); }

// Checks the reported triple is self-consistent: unit normal, p_WA = p_WB + n d.
void ExpectConsistent(const SignedDistanceResult& r) {
  EXPECT_NEAR(r.n_W.norm(), 1.0, 1e-9);
  EXPECT_LT((r.p_WA - (r.p_WB + r.n_W * r.distance)).norm(), kTol);
}

void ExpectVectorNear(const Eigen::Vector3d& actual, const Eigen::Vector3d& expected) {
  EXPECT_LT((actual - expected).norm(), kTol)
      << actual.transpose() << " vs " << expected.transpose();
}

TEST(SignedDistance, SeparatedSpheresGiveCentreDistanceMinusRadii) {
  auto a = Piece(Sphere{0.5});
  auto b = Piece(Sphere{0.3});
  auto r = SignedDistance(*a, At(0, 0, 0), *b, At(2, 0, 0));
  EXPECT_NEAR(r.distance, 1.2, kTol);
  ExpectVectorNear(r.n_W, Eigen::Vector3d(-1, 0, 0));
  ExpectVectorNear(r.p_WA, Eigen::Vector3d(0.5, 0, 0));
  ExpectVectorNear(r.p_WB, Eigen::Vector3d(1.7, 0, 0));
}

TEST(SignedDistance, OverlappingSpheresGiveNegativeDepth) {
  auto a = Piece(Sphere{0.5});
  auto b = Piece(Sphere{0.3});
  auto r = SignedDistance(*a, At(0, 0, 0), *b, At(0, 0.6, 0));
  EXPECT_NEAR(r.distance, -0.2, kTol);
  ExpectVectorNear(r.n_W, Eigen::Vector3d(0, -1, 0));
  ExpectVectorNear(r.p_WA, Eigen::Vector3d(0, 0.5, 0));
  ExpectVectorNear(r.p_WB, Eigen::Vector3d(0, 0.3, 0));
}

TEST(SignedDistance, ConcentricSpheresStillReportTheirFullDepth) {
  auto a = Piece(Sphere{0.5});
  auto b = Piece(Sphere{0.3});
  auto r = SignedDistance(*a, At(0, 0, 0), *b, At(0, 0, 0));
  EXPECT_NEAR(r.distance, -0.8, kTol);
  ExpectConsistent(r);
}

TEST(SignedDistance, SeparatedBoxesHaveNoMarginBias) {
  auto r = SignedDistance(*UnitBox(), At(0, 0, 0), *UnitBox(), At(1.5, 0.2, -0.1));
  EXPECT_NEAR(r.distance, 0.5, kTol);
  ExpectVectorNear(r.n_W, Eigen::Vector3d(-1, 0, 0));
  EXPECT_NEAR(r.p_WA.x(), 0.5, kTol);
  EXPECT_NEAR(r.p_WB.x(), 1.0, kTol);
  ExpectConsistent(r);
}

TEST(SignedDistance, BoxesAlongADiagonalMeasureCornerToCorner) {
  auto r = SignedDistance(*UnitBox(), At(0, 0, 0), *UnitBox(), At(1.5, 1.5, 1.5));
  EXPECT_NEAR(r.distance, std::sqrt(3.0) * 0.5, kTol);
  ExpectVectorNear(r.p_WA, Eigen::Vector3d(0.5, 0.5, 0.5));
  ExpectVectorNear(r.p_WB, Eigen::Vector3d(1, 1, 1));
}

TEST(SignedDistance, TouchingBoxesAreAtZero) {
  auto r = SignedDistance(*UnitBox(), At(0, 0, 0), *UnitBox(), At(0, 0, 1));
  EXPECT_NEAR(r.distance, 0.0, kTol);
}

TEST(SignedDistance, OverlappingBoxesWithIdenticalOrientationUseTheShallowestAxis) {
  // EPA alone gets some of these wrong (see DEPENDENCIES.md).
  const Eigen::Vector3d offsets[] = {{0.8, 0, 0}, {0.8, 0.3, 0.1}, {0, 0, -0.8}, {0.1, 0.85, 0.2}};
  const double depths[] = {-0.2, -0.2, -0.2, -0.15};
  const Eigen::Vector3d normals[] = {{-1, 0, 0}, {-1, 0, 0}, {0, 0, 1}, {0, -1, 0}};
  for (int i = 0; i < 4; ++i) {
    SCOPED_TRACE(i);
    const Eigen::Vector3d& o = offsets[i];
    auto r = SignedDistance(*UnitBox(), At(0, 0, 0), *UnitBox(), At(o.x(), o.y(), o.z()));
    EXPECT_NEAR(r.distance, depths[i], kTol);
    ExpectVectorNear(r.n_W, normals[i]);
    ExpectConsistent(r);
  }
}

TEST(SignedDistance, RotatedBoxCornerAgainstAFace) {
  const Eigen::Matrix3d R = Rot(M_PI / 4, Eigen::Vector3d::UnitZ());
  const double half_diagonal = std::sqrt(0.5);
  auto r = SignedDistance(*UnitBox(), At(0, 0, 0), *UnitBox(), At(1.5, 0, 0, R));
  EXPECT_NEAR(r.distance, 1.0 - half_diagonal, kTol);
  ExpectVectorNear(r.n_W, Eigen::Vector3d(-1, 0, 0));
  EXPECT_NEAR(r.p_WB.x(), 1.5 - half_diagonal, kTol);
  EXPECT_NEAR(r.p_WB.y(), 0.0, kTol);
  ExpectConsistent(r);

  auto deep = SignedDistance(*UnitBox(), At(0, 0, 0), *UnitBox(), At(1.2, 0, 0, R));
  EXPECT_NEAR(deep.distance, 1.2 - 0.5 - half_diagonal, kTol);
  ExpectVectorNear(deep.n_W, Eigen::Vector3d(-1, 0, 0));
  ExpectConsistent(deep);
}

TEST(SignedDistance, SphereAgainstBoxFaceCornerAndInside) {
  auto sphere = Piece(Sphere{0.2});
  auto face = SignedDistance(*sphere, At(1, 0.2, 0), *UnitBox(), At(0, 0, 0));
  EXPECT_NEAR(face.distance, 0.3, kTol);
  ExpectVectorNear(face.n_W, Eigen::Vector3d(1, 0, 0));
  ExpectVectorNear(face.p_WA, Eigen::Vector3d(0.8, 0.2, 0));
  ExpectVectorNear(face.p_WB, Eigen::Vector3d(0.5, 0.2, 0));

  auto edge = SignedDistance(*sphere, At(1, 1, 0), *UnitBox(), At(0, 0, 0));
  EXPECT_NEAR(edge.distance, std::sqrt(0.5) - 0.2, kTol);
  ExpectVectorNear(edge.p_WB, Eigen::Vector3d(0.5, 0.5, 0));

  auto inside = SignedDistance(*sphere, At(0.4, 0, 0), *UnitBox(), At(0, 0, 0));
  EXPECT_NEAR(inside.distance, -0.3, kTol);
  ExpectVectorNear(inside.n_W, Eigen::Vector3d(1, 0, 0));
  ExpectConsistent(inside);
}

TEST(SignedDistance, CylinderAgainstBoxSideCapAndLyingDown) {
  auto cylinder = Piece(Cylinder{0.1, 0.4});
  auto side = SignedDistance(*cylinder, At(0.8, 0, 0), *UnitBox(), At(0, 0, 0));
  EXPECT_NEAR(side.distance, 0.2, kTol);
  ExpectVectorNear(side.n_W, Eigen::Vector3d(1, 0, 0));
  EXPECT_NEAR(side.p_WA.x(), 0.7, kTol);

  auto cap = SignedDistance(*cylinder, At(0, 0, 1), *UnitBox(), At(0, 0, 0));
  EXPECT_NEAR(cap.distance, 0.3, kTol);
  ExpectVectorNear(cap.n_W, Eigen::Vector3d(0, 0, 1));

  const Eigen::Matrix3d lying = Rot(M_PI / 2, Eigen::Vector3d::UnitX());
  auto flat = SignedDistance(*cylinder, At(0.1, 0, 0.7, lying), *UnitBox(), At(0, 0, 0));
  EXPECT_NEAR(flat.distance, 0.1, kTol);
  EXPECT_NEAR(flat.p_WA.z(), 0.6, kTol);

  auto overlap = SignedDistance(*cylinder, At(0.55, 0, 0), *UnitBox(), At(0, 0, 0));
  EXPECT_NEAR(overlap.distance, -0.05, kTol);
  ExpectConsistent(overlap);
}

// A tilted body's support point along +x `gap` from the -x face of a large
// box: the signed distance is the gap and the normal the face's, exactly
// (the support point is unique and well inside the face).
struct FacingBox {
  Eigen::Isometry3d X_WB;
  double gap;
};
FacingBox BoxFacing(const btConvexShape& body, const Eigen::Isometry3d& X_WA, double gap) {
  const Eigen::Vector3d p = SupportPoint(body, X_WA, Eigen::Vector3d::UnitX());
  return {At(p.x() + gap + 0.5, p.y(), p.z()), gap};
}

TEST(SignedDistance, ATouchingOrNearlyTouchingBoxCornerHasTheFaceNormal) {
  // GJK's own normal at such a touch was off by up to 1.48 rad.
  auto small = Piece(Box{Eigen::Vector3d(0.03, 0.02, 0.05)});
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-1, 1);
  for (int i = 0; i < 20; ++i) {
    const Eigen::Isometry3d X_WA = At(0.3 * u(rng), 0.3 * u(rng), 0.3 * u(rng),
                                      Rot(3 * u(rng), Eigen::Vector3d(u(rng), u(rng), u(rng))));
    for (double gap : {0.0, 1e-9, 8e-7, 5e-6, 2e-5}) {
      SCOPED_TRACE(::testing::Message() << i << ", gap " << gap);
      const FacingBox box = BoxFacing(*small, X_WA, gap);
      const auto r = SignedDistance(*small, X_WA, *UnitBox(), box.X_WB);
      EXPECT_NEAR(r.distance, gap, 1e-12);
      EXPECT_LT((r.n_W - Eigen::Vector3d(-1, 0, 0)).norm(), 1e-9) << r.n_W.transpose();
      EXPECT_LT((r.p_WA - SupportPoint(*small, X_WA, Eigen::Vector3d::UnitX())).norm(), 1e-9);
      ExpectConsistent(r);
    }
  }
}

TEST(SignedDistance, CapsuleUsesItsRadiusExactly) {
  auto capsule = Piece(Capsule{0.1, 0.4});
  auto r = SignedDistance(*capsule, At(0, 0, 1), *UnitBox(), At(0, 0, 0));
  EXPECT_NEAR(r.distance, 1.0 - 0.2 - 0.1 - 0.5, kTol);
  ExpectVectorNear(r.p_WA, Eigen::Vector3d(0, 0, 0.7));
}

TEST(SignedDistance, ConvexHullMatchesTheEquivalentBox) {
  std::vector<Eigen::Vector3d> corners;
  for (int i = 0; i < 8; ++i) {
    corners.emplace_back(i & 1 ? 0.5 : -0.5, i & 2 ? 0.5 : -0.5, i & 4 ? 0.5 : -0.5);
  }
  auto cube = Piece(ConvexMesh{testing::HullOf(corners)});
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-1.3, 1.3);
  for (int i = 0; i < 200; ++i) {
    const Eigen::Isometry3d X_WB =
        At(u(rng), u(rng), u(rng), Rot(u(rng), Eigen::Vector3d(u(rng), u(rng), u(rng))));
    auto from_hull = SignedDistance(*cube, At(0, 0, 0), *UnitBox(), X_WB);
    auto from_box = SignedDistance(*UnitBox(), At(0, 0, 0), *UnitBox(), X_WB);
    EXPECT_NEAR(from_hull.distance, from_box.distance, kTol) << i;
    ExpectConsistent(from_hull);
  }
}

TEST(SignedDistance, BoundedQueriesAreExactBelowTheBoundAndAboveItOtherwise) {
  std::vector<Eigen::Vector3d> cloud;
  std::mt19937 rng(9);
  std::uniform_real_distribution<double> u(-1, 1);
  for (int i = 0; i < 60; ++i) cloud.emplace_back(0.2 * u(rng), 0.1 * u(rng), 0.3 * u(rng));
  const ConvexShapePtr shapes[] = {Piece(ConvexMesh{testing::HullOf(cloud)}), Piece(Sphere{0.1}),
                                   Piece(Capsule{0.05, 0.2}), UnitBox()};
  int early = 0;
  for (int i = 0; i < 2000; ++i) {
    const auto& a = shapes[i % 4];
    const auto& b = shapes[(i / 4) % 4];
    const Eigen::Isometry3d X_WA = At(u(rng), u(rng), u(rng), Rot(3 * u(rng), {u(rng), u(rng), 1}));
    const Eigen::Isometry3d X_WB = At(u(rng), u(rng), u(rng), Rot(3 * u(rng), {1, u(rng), u(rng)}));
    const double bound = i % 2 == 0 ? 0.05 : 0.0;
    const auto exact = SignedDistance(*a, X_WA, *b, X_WB);
    const auto bounded = SignedDistance(*a, X_WA, *b, X_WB, bound);
    if (exact.distance < bound) {
      EXPECT_NEAR(bounded.distance, exact.distance, 1e-9) << i;
    } else {
      EXPECT_GT(bounded.distance, bound) << i;
      early += std::abs(bounded.distance - exact.distance) > 1e-9;
    }
  }
  EXPECT_GT(early, 0);  // the bound does cut work short
}

TEST(MakeConvexPieces, RejectsDegenerateShapesWithTheirName) {
  auto line = std::make_shared<ConvexHull>();
  line->vertices = {{0, 0, 0}, {1, 0, 0}, {2, 0, 0}, {3, 0, 0}};
  auto r = MakeConvexPieces(ConvexMesh{line}, MeshUse::kHull, "obstacle 'rod'");
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(ReasonOf(r.status()), "DEGENERATE_MESH");
  EXPECT_NE(r.status().message().find("obstacle 'rod'"), std::string::npos);

  auto zero = MakeConvexPieces(Box{Eigen::Vector3d(1, 0, 1)}, MeshUse::kHull, "obstacle 'wall'");
  ASSERT_FALSE(zero.ok());
  EXPECT_EQ(ReasonOf(zero.status()), "INVALID_SHAPE_SIZE");
}

TEST(MakeConvexPieces, TriangleMeshBecomesOnePiecePerTriangle) {
  Mesh mesh;
  auto tri = std::make_shared<TriangleMesh>();
  tri->vertices = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
  tri->triangles = {{0, 1, 2}, {0, 1, 3}, {0, 2, 3}, {1, 2, 3}};
  mesh.triangles = tri;
  mesh.hull = testing::HullOf(tri->vertices);
  auto pieces = MakeConvexPieces(mesh, MeshUse::kTriangles, "tetrahedron");
  ASSERT_TRUE(pieces.ok()) << pieces.status();
  EXPECT_EQ(pieces->size(), 4u);
  // The sphere above the slanted face is closest to that triangle.
  auto sphere = Piece(Sphere{0.1});
  const Eigen::Vector3d c = Eigen::Vector3d::Constant(1.0);
  double best = 1e9;
  for (const auto& piece : *pieces) {
    best = std::min(best, SignedDistance(*sphere, At(c.x(), c.y(), c.z()), *piece,
                                         Eigen::Isometry3d::Identity())
                              .distance);
  }
  // Distance from (1,1,1) to the plane x + y + z = 1 is 2 / sqrt(3).
  EXPECT_NEAR(best, 2 / std::sqrt(3.0) - 0.1, kTol);
}

// Densely sampled discrete distances along a motion of A from X0 to X1.
double MinSampledDistance(const btConvexShape& a, const Eigen::Isometry3d& X0,
                          const Eigen::Isometry3d& X1, const btConvexShape& b,
                          const Eigen::Isometry3d& X_WB, int samples) {
  const Eigen::Quaterniond q0(X0.linear()), q1(X1.linear());
  double best = std::numeric_limits<double>::infinity();
  for (int i = 0; i <= samples; ++i) {
    const double t = static_cast<double>(i) / samples;
    Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
    X.linear() = q0.slerp(t, q1).toRotationMatrix();
    X.translation() = (1 - t) * X0.translation() + t * X1.translation();
    best = std::min(best, SignedDistance(a, X, b, X_WB).distance);
  }
  return best;
}

TEST(SweptSignedDistance, TranslationIsBelowEverySampleAndCloseToTheirMinimum) {
  auto box = Piece(Box{Eigen::Vector3d(0.2, 0.1, 0.3)});
  auto sphere = Piece(Sphere{0.15});
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(-1, 1);
  for (int i = 0; i < 100; ++i) {
    SCOPED_TRACE(i);
    const Eigen::Matrix3d R = Rot(3 * u(rng), Eigen::Vector3d(u(rng), u(rng), u(rng)));
    const Eigen::Isometry3d X0 = At(-0.6, 0.3 * u(rng), 0.3 * u(rng), R);
    const Eigen::Isometry3d X1 = At(0.6, 0.3 * u(rng), 0.3 * u(rng), R);
    const Eigen::Isometry3d X_WB = At(0.3 * u(rng), 0.4 * u(rng), 0.4 * u(rng));
    const auto swept = SweptSignedDistance(*box, X0, X1, *sphere, X_WB, X_WB);
    const double sampled = MinSampledDistance(*box, X0, X1, *sphere, X_WB, 400);
    EXPECT_LE(swept.distance, sampled + 1e-9);
    // Penetrating samples measure depth at one instant; the hull's depth can
    // be larger, so the closeness bound holds for clearance only.
    if (sampled > 0) {
      EXPECT_NEAR(swept.distance, sampled, 1e-3);
    }
    // Eq. 24's combination lies on the segment between the two supports.
    EXPECT_GE(swept.a.alpha, 0.0);
    EXPECT_LE(swept.a.alpha, 1.0);
  }
}

TEST(SweptSignedDistance, WitnessPassingMidwayIsAnEvenMixOfTheSupports) {
  // A sphere moving along x past a box: its swept hull is a capsule whose top
  // line is the segment between the two supports, so Eq. 24 is exact.
  auto sphere = Piece(Sphere{0.1});
  auto box = Piece(Box{Eigen::Vector3d(0.2, 0.2, 0.2)});
  const auto swept =
      SweptSignedDistance(*sphere, At(-1, 0, 0), At(1, 0, 0), *box, At(0, 0.5, 0), At(0, 0.5, 0));
  EXPECT_NEAR(swept.distance, 0.5 - 0.1 - 0.1, kTol);
  ExpectVectorNear(swept.n_W, Eigen::Vector3d(0, -1, 0));
  ExpectVectorNear(swept.a.p0_W, Eigen::Vector3d(-1, 0.1, 0));
  ExpectVectorNear(swept.a.p1_W, Eigen::Vector3d(1, 0.1, 0));
  EXPECT_NEAR(swept.a.alpha, 0.5, 0.05 + kTol);
  ExpectVectorNear(swept.a.alpha * swept.a.p0_W + (1 - swept.a.alpha) * swept.a.p1_W, swept.a.p_W);
}

TEST(SweptSignedDistance, AFaceSweptAwayPutsTheWitnessOnTheNearPose) {
  // A box whose -x face is 0.1 from a sphere at pose 1 and retreats to 0.3
  // at pose 0: the swept hull's closest point is on pose 1's face, facing
  // the sphere (Eq. 23 from the support vertices gave any alpha).
  auto box = Piece(Box{Eigen::Vector3d(0.2, 0.4, 0.4)});
  auto sphere = Piece(Sphere{0.05});
  const Eigen::Matrix3d R = Rot(0.2, Eigen::Vector3d::UnitZ());
  const auto swept = SweptSignedDistance(*box, At(-0.4, 0.05, 0.02, R), At(-0.2, 0.03, -0.01),
                                         *sphere, At(0.05, 0.07, 0.04), At(0.05, 0.07, 0.04));
  EXPECT_NEAR(swept.distance, 0.1, kTol);
  EXPECT_NEAR(swept.a.alpha, 0.0, 1e-9);
  ExpectVectorNear(swept.a.p1_W, Eigen::Vector3d(-0.1, 0.07, 0.04));
  ExpectVectorNear(swept.a.p_W, Eigen::Vector3d(-0.1, 0.07, 0.04));
}

TEST(SweptSignedDistance, RotationNeedsTheArcCorrectionToStayBelowSamples) {
  const Shape shape = Box{Eigen::Vector3d(0.6, 0.05, 0.05)};
  auto bar = Piece(shape);
  auto sphere = Piece(Sphere{0.05});
  const double r = BoundingRadius(shape);
  for (double phi : {0.3, 0.8, 1.5}) {
    SCOPED_TRACE(phi);
    const Eigen::Isometry3d X0 = At(0, 0, 0, Rot(-phi / 2, Eigen::Vector3d::UnitZ()));
    const Eigen::Isometry3d X1 = At(0, 0, 0, Rot(phi / 2, Eigen::Vector3d::UnitZ()));
    // The bar's tip sweeps an arc through (0.3, 0); the chord passes inside it.
    const Eigen::Isometry3d X_WB = At(0.38, 0, 0);
    const auto swept = SweptSignedDistance(*bar, X0, X1, *sphere, X_WB, X_WB);
    const double sampled = MinSampledDistance(*bar, X0, X1, *sphere, X_WB, 400);
    const double d_arc = r * phi * phi / 8;
    EXPECT_LE(swept.distance - d_arc, sampled + 1e-9);
  }
}

TEST(SweptSignedDistance, TwoMovingBodiesMeetInTheirHulls) {
  auto box = Piece(Box{Eigen::Vector3d(0.2, 0.2, 0.2)});
  // A moves right along y = 0, B moves left along y = 0.5: the hulls overlap
  // in x and are 0.3 apart in y.
  const auto swept =
      SweptSignedDistance(*box, At(-1, 0, 0), At(1, 0, 0), *box, At(1, 0.5, 0), At(-1, 0.5, 0));
  EXPECT_NEAR(swept.distance, 0.3, kTol);
  EXPECT_NEAR(swept.n_W.y(), -1, kTol);
  EXPECT_NEAR(swept.b.p0_W.y(), 0.4, kTol);
  EXPECT_NEAR(swept.b.p1_W.y(), 0.4, kTol);
}

// A flat mesh (a panel) is the flat convex shape it is: distances to it
// from either side, and into it, are the plate's.
TEST(SignedDistance, FlatHullsAreThinPlates) {
  auto plate = ComputeConvexHull({{-0.5, -0.5, 0}, {0.5, -0.5, 0}, {0.5, 0.5, 0}, {-0.5, 0.5, 0}},
                                 0, "panel");
  ASSERT_TRUE(plate.ok()) << plate.status();
  auto pieces = MakeConvexPieces(ConvexMesh{std::make_shared<ConvexHull>(*plate)}, MeshUse::kHull,
                                 "obstacle 'panel'");
  ASSERT_TRUE(pieces.ok()) << pieces.status();
  auto ball = MakeConvexPieces(Sphere{0.1}, MeshUse::kHull, "ball");
  ASSERT_TRUE(ball.ok());
  for (double z : {0.5, -0.3}) {
    const auto r = SignedDistance(*ball->front(), At(0.1, 0.2, z), *pieces->front(), At(0, 0, 0));
    EXPECT_NEAR(r.distance, std::abs(z) - 0.1, 1e-6) << z;
    EXPECT_NEAR(std::abs(r.n_W.z()), 1, 1e-6) << z;
  }
  const auto into =
      SignedDistance(*ball->front(), At(0.1, 0.2, 0.05), *pieces->front(), At(0, 0, 0));
  EXPECT_LT(into.distance, 0);
  EXPECT_GT(into.distance, -0.15 - 1e-6);
}

}  // namespace
}  // namespace trajopt::collision
