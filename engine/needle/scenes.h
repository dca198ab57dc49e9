#pragma once
// The scenes of the paper's Sec. VIII-A, authored here from the sizes it
// gives (deterministic: no randomness; bench/needle_problems.h draws the
// targets with seeds).
//
// Pelvis: a synthetic male pelvis, needles inserted along +z through a
// 0.1 cm (z) x 5 cm (x) x 2.5 cm (y) entry zone on the perineum centred at
// the origin, to targets in a prostate ellipsoid 10 cm above it (+y is
// anterior). Obstacles as triangle meshes: the pubic arch (a bar bent over
// the prostate's front), the urethra (a tube through the prostate that
// turns anteriorly below it), the bladder above and the rectum behind.
//
// Implant: a cylinder 7 cm high and 2.5 cm in radius under a hemisphere of
// 2.5 cm, its surface (open at the base, z = 0) the obstacle the channels
// stay inside; channels end on its base.

#include <vector>

#include <Eigen/Core>

#include "engine/collision/scene.h"
#include "engine/needle/planner.h"

namespace trajopt::needle {

struct PelvisScene {
  collision::Scene scene;
  BoxZone entry;
  Eigen::Vector3d prostate_center_m = Eigen::Vector3d::Zero();
  Eigen::Vector3d prostate_radii_m = Eigen::Vector3d::Zero();
  std::vector<Eigen::Vector3d> urethra_m;  // its axis
  double urethra_radius_m = 0;
  double target_radius_m = 0.0025;  // the paper's target spheres
};

PelvisScene MakePelvisScene();

// Whether p lies in the prostate and at least margin_m from the urethra.
bool IsPelvisTarget(const PelvisScene& pelvis, const Eigen::Vector3d& p, double margin_m);

// The paper's needle: kappa = 0.125 /cm, T = 10, alpha_Delta = alpha_phi = 1.
NeedleOptions PelvisNeedleOptions();

// A needle from the entry zone to the target sphere around `target_m`.
CurveSpec PelvisNeedle(const PelvisScene& pelvis, const Eigen::Vector3d& target_m);

struct ImplantScene {
  collision::Scene scene;
  BoxZone base;  // where channels end: a square on the base, 1 cm inside the rim
  double radius_m = 0.025;
  double cylinder_height_m = 0.07;
};

ImplantScene MakeImplantScene();

// The paper's channels: curvature <= 1 /cm, total curvature <= 1.57 rad,
// no clearance term.
NeedleOptions ChannelOptions();

// A channel planned backwards from a 1 mm sphere around target_m, leaving
// it along `direction` (the catheter arrives along -direction), to the base.
CurveSpec ImplantChannel(const ImplantScene& implant, const Eigen::Vector3d& target_m,
                         const Eigen::Vector3d& direction);

}  // namespace trajopt::needle
