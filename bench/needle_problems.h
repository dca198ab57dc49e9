#pragma once
// The needle benchmark's problems (Sec. VIII-A), drawn with bench::Rng so
// that a problem depends only on the seed, its family and its index: the
// scenes are engine/needle/scenes.h's, the targets are drawn here.

#include <cmath>
#include <cstdint>
#include <vector>

#include <Eigen/Core>

#include "bench/problem_files.h"
#include "engine/needle/scenes.h"

namespace trajopt::bench {

enum NeedleFamily { kSingleNeedle = 1, kFiveNeedles = 2, kChannelLayout = 3 };

// `count` targets in the prostate, each at least 3 mm (beyond the target
// sphere) from the urethra and `separation_m` from the others.
inline std::vector<Eigen::Vector3d> PelvisTargets(const needle::PelvisScene& pelvis, uint64_t seed,
                                                  int family, int problem, int count,
                                                  double separation_m) {
  Rng rng(seed, family, problem);
  std::vector<Eigen::Vector3d> targets;
  while (static_cast<int>(targets.size()) < count) {
    const Eigen::Vector3d r = pelvis.prostate_radii_m;
    const Eigen::Vector3d p =
        pelvis.prostate_center_m + Eigen::Vector3d(rng.Uniform(-r.x(), r.x()),
                                                   rng.Uniform(-r.y(), r.y()),
                                                   rng.Uniform(-r.z(), r.z()));
    if (!needle::IsPelvisTarget(pelvis, p, pelvis.target_radius_m + 0.003)) continue;
    bool apart = true;
    for (const auto& q : targets) apart = apart && (p - q).norm() >= separation_m;
    if (apart) targets.push_back(p);
  }
  return targets;
}

// A layout of `channels` channels: targets spread around the implant's axis
// (1.0-1.6 cm from it, 5-8 cm above the base), the catheter arriving at
// each moving along the circumference and 30-60 degrees upwards, so that every
// channel must bend and the channels wind around each other.
inline std::vector<needle::CurveSpec> ChannelLayout(const needle::ImplantScene& implant,
                                                    uint64_t seed, int problem, int channels) {
  Rng rng(seed, kChannelLayout, problem);
  std::vector<needle::CurveSpec> specs;
  for (int k = 0; k < channels; ++k) {
    const double a = 2 * M_PI * (k + rng.Uniform(-0.2, 0.2)) / channels;
    const double radius = rng.Uniform(0.010, 0.016), height = rng.Uniform(0.05, 0.08);
    const double up = rng.Uniform(M_PI / 6, M_PI / 3);
    const Eigen::Vector3d radial(std::cos(a), std::sin(a), 0),
        tangent(-std::sin(a), std::cos(a), 0);
    // The channel leaves its target (planned backwards) opposite to the catheter.
    const Eigen::Vector3d arrival =
        std::cos(up) * tangent + std::sin(up) * Eigen::Vector3d::UnitZ();
    specs.push_back(
        needle::ImplantChannel(implant, radius * radial + Eigen::Vector3d(0, 0, height), -arrival));
  }
  return specs;
}

}  // namespace trajopt::bench
