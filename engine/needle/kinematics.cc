#include "engine/needle/kinematics.h"

#include <cmath>

#include "engine/common/se3.h"

namespace trajopt::needle {
namespace {

// Below this turn the closed forms divide by ~0; their series are exact.
constexpr double kSmallTurn = 1e-4;

Vector6d ArcTwist(double turn, double step) {
  Vector6d v;
  v << 0, 0, step, turn, 0, 0;
  return v;
}

Eigen::Isometry3d Twist(double twist) {
  Vector6d w;
  w << 0, 0, 0, 0, 0, twist;
  return Se3Exp(w);
}

}  // namespace

Eigen::Isometry3d StepTransform(double twist, double turn, double step) {
  return Twist(twist) * Se3Exp(ArcTwist(turn, step));
}

Eigen::Isometry3d AlongStep(const Eigen::Isometry3d& X, double twist, double turn, double step,
                            double s) {
  return X * Twist(twist) * Se3Exp(s * ArcTwist(turn, step));
}

std::vector<Eigen::Isometry3d> Rollout(const Eigen::Isometry3d& X0, const Controls& u) {
  std::vector<Eigen::Isometry3d> X{X0};
  for (size_t t = 0; t < u.twist.size(); ++t) {
    X.push_back(X.back() * StepTransform(u.twist[t], u.turn[t], u.step));
  }
  return X;
}

ArcOffset ArcOffsetOf(double turn, double step) {
  // f = sin(turn) / turn, g = (1 - cos(turn)) / turn and their derivatives.
  double f, g, df, dg;
  if (std::abs(turn) < kSmallTurn) {
    const double t2 = turn * turn;
    f = 1 - t2 / 6;
    g = turn / 2 - t2 * turn / 24;
    df = -turn / 3;
    dg = 0.5 - t2 / 8;
  } else {
    const double s = std::sin(turn), c = std::cos(turn);
    f = s / turn;
    g = (1 - c) / turn;
    df = (turn * c - s) / (turn * turn);
    dg = (turn * s - (1 - c)) / (turn * turn);
  }
  ArcOffset o;
  o.a = step * Eigen::Vector3d(0, -g, f);
  o.da_dturn = step * Eigen::Vector3d(0, -dg, df);
  o.da_dstep = Eigen::Vector3d(0, -g, f);
  return o;
}

double ArcSagitta(double turn, double step) {
  const double t = std::abs(turn);
  if (t < kSmallTurn) return step * t / 8;
  return step / t * (1 - std::cos(t / 2));
}

}  // namespace trajopt::needle
