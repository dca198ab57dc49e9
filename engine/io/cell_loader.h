#pragma once
// A cell file (cell_file.h) made ready to plan: its robots loaded (each
// distinct URDF and SRDF once), the cell built, and its tasks in planning
// terms. What `trajopt cell plan` and `trajopt-bench --cells` run.

#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "engine/common/status.h"
#include "engine/io/cell_file.h"
#include "engine/planning/cell.h"

namespace trajopt::io {

struct LoadedCell {
  std::string name;
  std::shared_ptr<const planning::Cell> cell;
  // In the file's order (the planning order). Each task's end_by_s is its
  // robot's next task's start time; its request has the file's group and
  // joint goal and the planner's defaults otherwise.
  std::vector<planning::CellTask> tasks;
  std::vector<std::string> warnings;  // the file's, and joints the starts name that do not move
};

// Joint names are checked against each robot: a start naming an unknown
// joint, or a goal not naming exactly the group's joints, is
// INVALID_ARGUMENT naming the task or robot.
StatusOr<LoadedCell> BuildCell(const CellSpec& spec);

// Plans the tasks in order and commits each that succeeds, so later tasks
// avoid it (prioritized planning; a failed task is not executed and its
// robot stays where it was). `on_task(i, result)` sees each result as it
// comes; the cell ends with every successful motion committed.
StatusOr<std::vector<planning::CellTaskResult>> PlanCellTasks(
    LoadedCell* cell, const std::function<void(int, const planning::CellTaskResult&)>& on_task = {});

}  // namespace trajopt::io
