#pragma once
// The stop-and-turn kinematics of the needle and channel model (Schulman et
// al. IJRR 2014, Sec. VIII, Eq. 34 and Fig. 11): at step t the tip frame X_t
// turns by the twist phi_t about its z axis, then moves along an arc of
// length Delta in its y-z plane, bending about its x axis by theta_t =
// kappa_t Delta (towards its -y axis):
//
//   X_t+1 = X_t exp(w_t^) exp(v_t^),  w_t = [0 0 0 0 0 phi_t],
//                                     v_t = [0 0 Delta theta_t 0 0].
//
// Unit-agnostic: lengths come out in the unit Delta and X_0 are given in.

#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace trajopt::needle {

// One curve's controls over T steps.
struct Controls {
  double step = 0;            // Delta, the same for every step (Eq. 34)
  std::vector<double> twist;  // phi_t (rad), T of them
  std::vector<double> turn;   // theta_t = kappa_t Delta (rad), T of them
};

// exp(w^) exp(v^) of Eq. 34 for one step (through Se3Exp).
Eigen::Isometry3d StepTransform(double twist, double turn, double step);

// The tip pose a fraction s in [0, 1] along a step from X: X exp(w^) exp(s v^).
Eigen::Isometry3d AlongStep(const Eigen::Isometry3d& X, double twist, double turn, double step,
                            double s);

// X_0 .. X_T from X_0 and the controls (shooting, Eq. 34 integrated).
std::vector<Eigen::Isometry3d> Rollout(const Eigen::Isometry3d& X0, const Controls& u);

// The translation of exp(v^) for v = [0 0 step turn 0 0], in the frame after
// the twist: step (0, -(1 - cos turn) / turn, sin turn / turn), and its
// derivatives with respect to turn and step.
struct ArcOffset {
  Eigen::Vector3d a = Eigen::Vector3d::Zero();
  Eigen::Vector3d da_dturn = Eigen::Vector3d::Zero();
  Eigen::Vector3d da_dstep = Eigen::Vector3d::Zero();
};
ArcOffset ArcOffsetOf(double turn, double step);

// The largest distance of an arc of length `step` turning by `turn` from its
// chord: its sagitta (step / turn)(1 - cos(turn / 2)) <= step turn / 8, the
// paper's d_arc = r phi^2 / 8 (Eq. 27) with r = step / turn.
double ArcSagitta(double turn, double step);

}  // namespace trajopt::needle
