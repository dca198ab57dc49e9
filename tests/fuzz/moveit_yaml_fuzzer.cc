// The MoveIt YAML readers (engine/io/moveit_yaml.h). The first byte picks
// the document ('0' + n, n modulo 3): 0 a PlanningScene, 1 a
// MotionPlanRequest (then mapped onto the fuzz robot as a PlanRequest), 2 a
// joint_limits.yaml of the fuzz robot.

#include <cmath>
#include <cstddef>
#include <cstdint>

#include "engine/io/moveit_yaml.h"
#include "tests/fuzz/fuzz_support.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace trajopt;
  using namespace trajopt::fuzz;
  if (size < 1) return 0;
  const std::string_view yaml = AsText(data + 1, size - 1);
  const auto model = FuzzRobot();
  switch (Digit(data[0]) % 3) {
    case 0: {
      auto scene = io::ParsePlanningSceneYaml(yaml, "scene.yaml");
      if (Accepted(scene, "ParsePlanningSceneYaml")) CheckScene(*scene, "scene.yaml");
      break;
    }
    case 1: {
      auto request = io::ParseMotionPlanRequestYaml(yaml, "request.yaml");
      if (!Accepted(request, "ParseMotionPlanRequestYaml")) break;
      auto plan = io::ToPlanRequest(*request, *model, "request.yaml");
      if (Accepted(plan, "ToPlanRequest")) CheckPlanRequest(*model, *plan, "request.yaml");
      break;
    }
    default: {
      auto limits = io::ParseJointLimitsYaml(yaml, *model, "joint_limits.yaml");
      if (!Accepted(limits, "ParseJointLimitsYaml")) break;
      if (limits->size() != model->num_dofs()) Fail("a limit per DOF expected", "");
      for (double limit : *limits) {
        if (!std::isnan(limit) && !(limit > 0 && std::isfinite(limit))) {
          Fail("an acceleration limit neither NaN nor positive and finite", "");
        }
      }
      break;
    }
  }
  return 0;
}
