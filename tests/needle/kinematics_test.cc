#include "engine/needle/kinematics.h"

#include <cmath>

#include <gtest/gtest.h>

#include "engine/common/se3.h"
#include "engine/needle/curve_check.h"

namespace trajopt::needle {
namespace {

TEST(NeedleKinematics, ArcOffsetIsTheTranslationOfTheStepAndItsDerivatives) {
  for (const double turn : {0.0, 1e-6, 0.125, 1.0, 2.5}) {
    const double step = 1.3;
    const ArcOffset o = ArcOffsetOf(turn, step);
    EXPECT_LT((o.a - StepTransform(0, turn, step).translation()).norm(), 1e-12) << "turn " << turn;
    constexpr double h = 1e-6;
    const Eigen::Vector3d dturn =
        (ArcOffsetOf(turn + h, step).a - ArcOffsetOf(turn - h, step).a) / (2 * h);
    const Eigen::Vector3d dstep =
        (ArcOffsetOf(turn, step + h).a - ArcOffsetOf(turn, step - h).a) / (2 * h);
    EXPECT_LT((dturn - o.da_dturn).norm(), 1e-7) << "turn " << turn;
    EXPECT_LT((dstep - o.da_dstep).norm(), 1e-7) << "turn " << turn;
  }
}

TEST(NeedleKinematics, ConstantCurvatureStepsStayOnOneCircle) {
  // Ten steps of kappa = 0.125 without twist: every pose on the circle of
  // radius 8 in the start frame's y-z plane, centred at (0, -8, 0).
  Controls u{1.0, std::vector<double>(10, 0.0), std::vector<double>(10, 0.125)};
  const auto X = Rollout(Eigen::Isometry3d::Identity(), u);
  ASSERT_EQ(X.size(), 11u);
  for (const auto& pose : X) {
    EXPECT_NEAR((pose.translation() - Eigen::Vector3d(0, -8, 0)).norm(), 8.0, 1e-12);
    EXPECT_NEAR(pose.translation().x(), 0.0, 1e-12);
  }
  // The tangent turned by the total turn.
  EXPECT_NEAR(std::acos(X.back().linear().col(2).z()), 1.25, 1e-12);
}

TEST(NeedleKinematics, SagittaIsBoundedByThePapersArcCorrection) {
  for (const double turn : {0.0, 0.01, 0.125, 1.0}) {
    const double step = 0.01;
    const double sagitta = ArcSagitta(turn, step);
    EXPECT_LE(sagitta, turn * step / 8 + 1e-18);
    // The midpoint of the arc is that far from the chord.
    const Eigen::Vector3d end = StepTransform(0, turn, step).translation();
    const Eigen::Vector3d mid =
        AlongStep(Eigen::Isometry3d::Identity(), 0, turn, step, 0.5).translation();
    const double from_chord = (mid - mid.dot(end.normalized()) * end.normalized()).norm();
    EXPECT_NEAR(from_chord, sagitta, 1e-15);
  }
}

}  // namespace
}  // namespace trajopt::needle
