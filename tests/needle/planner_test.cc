#include "engine/needle/planner.h"

#include <cmath>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "engine/needle/curve_check.h"
#include "engine/needle/scenes.h"

namespace trajopt::needle {
namespace {

const NeedleScene& Pelvis() {
  static const NeedleScene* scene = new NeedleScene(PrepareScene(MakePelvisScene().scene).value());
  return *scene;
}

const NeedleScene& Implant() {
  static const NeedleScene* scene = new NeedleScene(PrepareScene(MakeImplantScene().scene).value());
  return *scene;
}

Controls ControlsOf(const CurveResult& r) {
  Controls u{r.step_m, r.twist_rad, {}};
  for (const double kappa : r.curvature_per_m) u.turn.push_back(kappa * r.step_m);
  return u;
}

void ExpectNeedleSucceeded(const CurveResult& r, const NeedleOptions& options) {
  EXPECT_TRUE(r.success);
  EXPECT_TRUE(r.collision_free);
  EXPECT_TRUE(r.goal_reached);
  EXPECT_TRUE(r.start_reached);
  EXPECT_GT(r.clearance_m, 0.0);
  for (const double kappa : r.curvature_per_m) {
    EXPECT_NEAR(kappa, options.max_curvature_per_m, 1e-6 * options.max_curvature_per_m);
  }
  EXPECT_NEAR(r.path_length_m, options.num_steps * r.step_m, 1e-12);
}

TEST(NeedlePlanner, SingleNeedleReachesItsTargetWithConstantCurvature) {
  const PelvisScene pelvis = MakePelvisScene();
  const Eigen::Vector3d target(0.008, -0.004, 0.10);
  ASSERT_TRUE(IsPelvisTarget(pelvis, target, 0.004));
  for (const Method method : {Method::kShooting, Method::kCollocation}) {
    NeedleOptions options = PelvisNeedleOptions();
    options.method = method;
    const auto plan = PlanJointly(Pelvis(), {PelvisNeedle(pelvis, target)}, options);
    ASSERT_TRUE(plan.ok()) << plan.status();
    ASSERT_EQ(plan->curves.size(), 1u);
    SCOPED_TRACE(plan->message);
    EXPECT_TRUE(plan->success);
    const CurveResult& r = plan->curves[0];
    ExpectNeedleSucceeded(r, options);
    EXPECT_LE((r.poses.back().translation() - target).norm(), pelvis.target_radius_m + 1e-6);
    EXPECT_LE(std::abs(r.poses.front().translation().z()), 0.0005 + 1e-6);
    // The independent check agrees with the reported curve.
    const auto check =
        CheckCurve(*Pelvis().validator, r.poses.front(), ControlsOf(r), options.radius_m, {});
    ASSERT_TRUE(check.ok());
    EXPECT_TRUE(check->collision_free);
  }
}

// A scene of one ball, and a needle from a 2 mm entry zone at the origin to
// a target 9 cm up the z axis.
StatusOr<NeedleScene> BallScene(const Eigen::Vector3d& centre_m, double radius_m) {
  collision::Scene scene;
  scene.objects.push_back(
      {"ball", Sphere{radius_m}, Eigen::Isometry3d(Eigen::Translation3d(centre_m))});
  return PrepareScene(scene);
}

CurveSpec NeedleUpTheZAxis() {
  CurveSpec spec;
  spec.start = BoxZone{Eigen::Vector3d::Zero(), Eigen::Vector3d(0.002, 0.002, 0.001)};
  spec.goal = SphereZone{Eigen::Vector3d(0, 0, 0.09), 0.0025};
  return spec;
}

TEST(NeedlePlanner, NeedleBendsAroundAnObstacleOnTheStraightLine) {
  // A ball on the line from a small entry zone to the target: the needle
  // must pass beside it.
  const auto prepared = BallScene({0, 0, 0.045}, 0.008);
  ASSERT_TRUE(prepared.ok()) << prepared.status();
  const CurveSpec spec = NeedleUpTheZAxis();
  NeedleOptions options = PelvisNeedleOptions();
  const auto plan = PlanJointly(*prepared, {spec}, options);
  ASSERT_TRUE(plan.ok()) << plan.status();
  SCOPED_TRACE(plan->message);
  ASSERT_TRUE(plan->success);
  const CurveResult& r = plan->curves[0];
  ExpectNeedleSucceeded(r, options);
  // It passed the ball's height beside it, farther than the ball's radius.
  const Eigen::Vector3d mid = r.poses[r.poses.size() / 2].translation();
  EXPECT_GT(std::hypot(mid.x(), mid.y()), 0.008);
  EXPECT_EQ(r.nearest, "ball");
}

TEST(NeedlePlanner, ClearanceWeightKeepsTheNeedleFartherFromObstacles) {
  // A ball beside the chord: the needle's arc bulges about 1.5 cm to one
  // side, and with alpha_O it turns that side away from the ball.
  const auto prepared = BallScene({0.004, 0, 0.045}, 0.005);
  ASSERT_TRUE(prepared.ok()) << prepared.status();
  const CurveSpec spec = NeedleUpTheZAxis();
  std::vector<double> clearance;
  for (const double weight : {0.0, 10.0}) {
    NeedleOptions options = PelvisNeedleOptions();
    options.clearance_weight = weight;
    const auto plan = PlanJointly(*prepared, {spec}, options);
    ASSERT_TRUE(plan.ok()) << plan.status();
    ASSERT_TRUE(plan->success) << plan->message;
    clearance.push_back(plan->curves[0].clearance_m);
  }
  // Measured 7.7 mm without the term and 8.4 mm with it (deterministic).
  EXPECT_GT(clearance[1], clearance[0] + 0.0005);
}

TEST(NeedlePlanner, SequentialNeedlesDoNotIntersect) {
  const PelvisScene pelvis = MakePelvisScene();
  const std::vector<Eigen::Vector3d> targets = {
      {0.009, -0.003, 0.100}, {0.011, 0.000, 0.103}, {0.008, 0.003, 0.098}};
  std::vector<CurveSpec> specs;
  for (const auto& t : targets) specs.push_back(PelvisNeedle(pelvis, t));
  const NeedleOptions options = PelvisNeedleOptions();
  const auto plan = PlanSequentially(Pelvis(), specs, options);
  ASSERT_TRUE(plan.ok()) << plan.status();
  SCOPED_TRACE(plan->message);
  ASSERT_TRUE(plan->success);
  ASSERT_EQ(plan->curves.size(), 3u);
  for (size_t i = 0; i < 3; ++i) {
    ExpectNeedleSucceeded(plan->curves[i], options);
    // Checked again against both others (each was planned against the earlier ones only).
    std::vector<CurveSegment> others;
    for (size_t j = 0; j < 3; ++j) {
      if (j == i) continue;
      for (auto& s : SegmentsOf(plan->curves[j].poses.front(), ControlsOf(plan->curves[j]),
                                options.radius_m, "needle " + std::to_string(j))) {
        others.push_back(s);
      }
    }
    const auto check = CheckCurve(*Pelvis().validator, plan->curves[i].poses.front(),
                                  ControlsOf(plan->curves[i]), options.radius_m, others);
    ASSERT_TRUE(check.ok());
    EXPECT_TRUE(check->collision_free) << "needle " << i << " meets " << check->nearest;
  }
}

TEST(NeedlePlanner, SmallChannelLayoutIsFeasible) {
  const ImplantScene implant = MakeImplantScene();
  std::vector<CurveSpec> specs;
  for (int k = 0; k < 3; ++k) {
    const double a = 2 * M_PI * k / 3;
    const Eigen::Vector3d radial(std::cos(a), std::sin(a), 0);
    const Eigen::Vector3d tangent(-std::sin(a), std::cos(a), 0);
    specs.push_back(ImplantChannel(implant, 0.014 * radial + Eigen::Vector3d(0, 0, 0.075),
                                   (tangent - Eigen::Vector3d::UnitZ()).normalized()));
  }
  const NeedleOptions options = ChannelOptions();
  const auto plan = PlanJointly(Implant(), specs, options);
  ASSERT_TRUE(plan.ok()) << plan.status();
  SCOPED_TRACE(plan->message);
  ASSERT_TRUE(plan->success);
  for (const CurveResult& r : plan->curves) {
    EXPECT_TRUE(r.collision_free);
    EXPECT_TRUE(r.goal_reached);
    EXPECT_LE(r.total_curvature_rad, 1.57 + 1e-6);
    for (const double kappa : r.curvature_per_m) {
      EXPECT_GE(kappa, -1e-9);
      EXPECT_LE(kappa, 100 * (1 + 1e-6));
    }
    EXPECT_LE(std::abs(r.poses.back().translation().z()), 0.0005 + 1e-6);
  }
}

TEST(NeedlePlanner, BadInputsAreInvalidArgumentsNamingTheField) {
  const PelvisScene pelvis = MakePelvisScene();
  const CurveSpec good = PelvisNeedle(pelvis, {0.008, -0.004, 0.10});
  struct Case {
    std::vector<CurveSpec> curves;
    NeedleOptions options;
    std::string reason, field;
  };
  std::vector<Case> cases;
  cases.push_back({{}, PelvisNeedleOptions(), "NO_CURVES", "curves"});
  NeedleOptions steps = PelvisNeedleOptions();
  steps.num_steps = 0;
  cases.push_back({{good}, steps, "INVALID_NEEDLE_OPTION", "options.num_steps"});
  NeedleOptions kappa = PelvisNeedleOptions();
  kappa.max_curvature_per_m = std::nan("");
  cases.push_back({{good}, kappa, "INVALID_NEEDLE_OPTION", "options.max_curvature_per_m"});
  NeedleOptions bounds = PelvisNeedleOptions();
  bounds.max_step_m = bounds.min_step_m / 2;
  cases.push_back({{good}, bounds, "INVALID_NEEDLE_OPTION", "options.max_step_m"});
  NeedleOptions sco = PelvisNeedleOptions();
  sco.sco.max_iterations = -1;
  cases.push_back({{good}, sco, "INVALID_SCO_OPTIONS", "options.sco"});
  CurveSpec zone = good;
  zone.goal = SphereZone{Eigen::Vector3d::Zero(), -1};
  cases.push_back({{good, zone}, PelvisNeedleOptions(), "INVALID_ZONE", "curves[1].goal"});
  CurveSpec direction = good;
  direction.start_direction = Eigen::Vector3d::Zero();
  cases.push_back(
      {{direction}, PelvisNeedleOptions(), "INVALID_DIRECTION", "curves[0].start_direction"});
  for (const Case& c : cases) {
    for (const bool sequential : {false, true}) {
      const auto plan = sequential ? PlanSequentially(Pelvis(), c.curves, c.options)
                                   : PlanJointly(Pelvis(), c.curves, c.options);
      ASSERT_FALSE(plan.ok()) << c.reason;
      EXPECT_EQ(plan.status().code(), absl::StatusCode::kInvalidArgument) << plan.status();
      EXPECT_EQ(ReasonOf(plan.status()), c.reason) << plan.status();
      EXPECT_EQ(FieldOf(plan.status()), c.field) << plan.status();
    }
  }
  const auto check = CheckCurve(*Pelvis().validator, Eigen::Isometry3d::Identity(),
                                Controls{0.01, {0.0}, {0.1}}, 0.0, {});
  ASSERT_FALSE(check.ok());
  EXPECT_EQ(ReasonOf(check.status()), "INVALID_CURVE");
}

TEST(NeedleCurveCheck, CertifiesClearanceAndFindsTheFirstContact) {
  collision::Scene scene;
  scene.objects.push_back(
      {"ball", Sphere{0.01}, Eigen::Isometry3d(Eigen::Translation3d(0.015, 0, 0.05))});
  const auto validator = collision::ValidatorScene::Build(scene).value();
  // A straight curve along z, 4 mm (minus the radii) past the ball.
  const Controls straight{0.01, std::vector<double>(10, 0.0), std::vector<double>(10, 0.0)};
  const auto clear = CheckCurve(*validator, Eigen::Isometry3d::Identity(), straight, 0.001, {});
  ASSERT_TRUE(clear.ok());
  EXPECT_TRUE(clear->collision_free);
  EXPECT_LE(clear->clearance_m, 0.004 + 1e-6);
  EXPECT_GE(clear->clearance_m, 0.004 - 0.001);  // within half the 2 mm step
  EXPECT_EQ(clear->nearest, "ball");
  // Free space is crossed in steps of max_step_m: about 50 points for 10 cm.
  EXPECT_GE(clear->points_checked, 50);
  EXPECT_LE(clear->points_checked, 120);
  // 1 cm further along x it crosses the ball, first about 8.3 mm before its centre.
  Eigen::Isometry3d X0 = Eigen::Isometry3d(Eigen::Translation3d(0.01, 0, 0));
  const auto hit = CheckCurve(*validator, X0, straight, 0.001, {});
  ASSERT_TRUE(hit.ok());
  EXPECT_FALSE(hit->collision_free);
  const double expected = 0.05 - std::sqrt(0.011 * 0.011 - 0.005 * 0.005);
  EXPECT_NEAR(hit->contact_arc_m, expected, 1e-4);
  // Another curve's capsule counts as well.
  const auto other = CheckCurve(
      *validator, Eigen::Isometry3d::Identity(), straight, 0.001,
      {{Eigen::Vector3d(-0.0015, 0, 0.02), Eigen::Vector3d(-0.0015, 0, 0.03), 0.001, "needle"}});
  ASSERT_TRUE(other.ok());
  EXPECT_FALSE(other->collision_free);
  EXPECT_EQ(other->nearest, "needle");
}

}  // namespace
}  // namespace trajopt::needle
