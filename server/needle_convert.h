#pragma once
// Wire (trajopt/v1/needle.proto) <-> engine/needle translation, shared by
// the NeedlePlanner service and the CLI's in-process `trajopt needle`.
// Values are checked by needle::ValidateNeedleRequest; errors name the
// PlanNeedlesRequest field at fault.

#include <string>
#include <vector>

#include "engine/collision/scene.h"
#include "engine/common/status.h"
#include "engine/needle/planner.h"
#include "trajopt/v1/needle.pb.h"

namespace trajopt::server {

// A PlanNeedlesRequest as engine curves and options.
struct NeedleProblem {
  bool sequential = false;  // PlanSequentially, else PlanJointly
  std::vector<needle::CurveSpec> curves;
  needle::NeedleOptions options;
};

// The obstacles and entry zone of a built-in scene (engine/needle/scenes.h).
// UNKNOWN_BUILTIN_SCENE naming "builtin_scene".
struct BuiltinNeedleObstacles {
  collision::Scene scene;
  needle::BoxZone entry;
};
StatusOr<BuiltinNeedleObstacles> BuiltinNeedleSceneOf(v1::BuiltinNeedleScene name);

// The problem of `request`, its entry box being `default_entry` when the
// request sets none (a built-in scene's; null: MISSING_ENTRY). Also
// UNKNOWN_PROBLEM_KIND, UNKNOWN_NEEDLE_METHOD, TARGET_COUNT_MISMATCH (a single
// needle with other than one target), DIRECTION_NOT_FOR_NEEDLES and the
// engine's INVALID_NEEDLE_OPTION, INVALID_ZONE, INVALID_DIRECTION, NO_CURVES.
StatusOr<NeedleProblem> FromProto(const v1::PlanNeedlesRequest& request,
                                  const needle::BoxZone* default_entry);

// Plans `problem` in `scene` jointly or sequentially.
StatusOr<needle::NeedlePlan> PlanNeedles(const needle::NeedleScene& scene,
                                         const NeedleProblem& problem);

// The plan's curves, outcome and counts (request_id and timings are the caller's).
void ToProto(const needle::NeedlePlan& plan, v1::PlanNeedlesResponse* out);

}  // namespace trajopt::server
