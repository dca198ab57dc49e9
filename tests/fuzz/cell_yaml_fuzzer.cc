// io::ParseCellYaml, with relative paths resolved against models/demo_arm of
// this tree, so that `scene: scene.yaml` reads the demo scene. What it
// accepts must hold what CellSpec promises.

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <map>
#include <set>

#include "engine/io/cell_file.h"
#include "tests/fuzz/fuzz_support.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace trajopt;
  using namespace trajopt::fuzz;
  auto cell = io::ParseCellYaml(AsText(data, size), TRAJOPT_FUZZ_CELL_FOLDER, "cell.yaml");
  if (!Accepted(cell, "ParseCellYaml")) return 0;
  if (cell->name.empty() || cell->robots.empty()) Fail("cell without a name or robots", "");
  std::set<std::string> names;
  for (const io::CellRobotSpec& robot : cell->robots) {
    if (robot.name.empty() || robot.name.find('/') != std::string::npos ||
        !names.insert(robot.name).second) {
      Fail("robot name empty, with '/' or given twice", robot.name);
    }
    if (robot.urdf_path.empty()) Fail("robot without a URDF", robot.name);
    // What CellSpec promises of a base pose: finite, a normalised rotation.
    const Eigen::Matrix3d R = robot.X_WB.linear();
    if (!robot.X_WB.matrix().allFinite() ||
        !(R.transpose() * R).isApprox(Eigen::Matrix3d::Identity(), 1e-9)) {
      Fail("base pose not finite or not a rotation", robot.name);
    }
    for (const auto& [joint, value] : robot.start) {
      if (!std::isfinite(value)) Fail("non-finite start kept", joint);
    }
  }
  std::map<std::string, double> last_start;
  for (const io::CellTaskSpec& task : cell->tasks) {
    const auto robot = std::find_if(cell->robots.begin(), cell->robots.end(),
                                    [&](const io::CellRobotSpec& r) { return r.name == task.robot; });
    if (robot == cell->robots.end()) Fail("task of an unknown robot", task.robot);
    if (robot->srdf_path.empty()) Fail("task of a robot without an SRDF", task.robot);
    if (!(task.start_time_s >= 0) || !std::isfinite(task.start_time_s)) {
      Fail("task start time negative or not finite", task.robot);
    }
    if (auto it = last_start.find(task.robot); it != last_start.end() && task.start_time_s <= it->second) {
      Fail("tasks of a robot not in increasing start time", task.robot);
    }
    last_start[task.robot] = task.start_time_s;
    for (const auto& [joint, value] : task.goal) {
      if (!std::isfinite(value)) Fail("non-finite goal kept", joint);
    }
  }
  if (cell->scene) CheckScene(*cell->scene, "cell.yaml: scene");
  return 0;
}
