#pragma once
// Atlas walking problems for the humanoid planner (paper Sec. VII-A),
// authored here: the DRC Atlas of ../shared/robots/atlas_v3 with
// models/atlas/atlas.srdf walks forward along world x through a room, in
// footsteps of 2 phases each (both feet planted with the weight shifting
// onto the stance foot, then the stance foot planted and the swing foot
// stepping), with a door frame to pass, possibly a low beam to duck under,
// and a button to press with the right hand at the end.
//
// A walk depends only on the seed and its index (mt19937_64 through
// bench::Rng), so walk 7 is the same whatever the count.

#include <cstdint>
#include <memory>
#include <string>

#include "engine/collision/scene.h"
#include "engine/kinematics/robot_model.h"
#include "engine/planning/humanoid_planner.h"

namespace trajopt::bench {

// The seed of the benchmark walks (bench/README.md records their figures).
inline constexpr uint64_t kAtlasWalkSeed = 24'2026;

struct AtlasWalk {
  std::string name;  // "walk0007", "fig8"
  collision::Scene scene;
  planning::HumanoidRequest request;
  int footsteps = 0;
  std::string description;  // the room, e.g. "door 1.20 m at x 0.45, beam 1.52 m at x 0.60"
};

// The Atlas with a floating base and the authored SRDF.
StatusOr<std::shared_ptr<const kinematics::RobotModel>> LoadAtlas(const std::string& urdf_path,
                                                                  const std::string& srdf_path);

// Walk `index` of `seed`: 3-6 footsteps of 0.12-0.2 m through a door frame
// (an opening of 1.1-1.3 m), a beam 1.45-1.6 m above the floor in half of
// them, and a button on a post beyond the last footstep.
AtlasWalk MakeAtlasWalk(const kinematics::RobotModel& atlas, uint64_t seed, int index);

// The paper's Fig. 8: walk across the room through a door and press a
// button on the far side.
AtlasWalk Fig8Walk(const kinematics::RobotModel& atlas);

}  // namespace trajopt::bench
