#include "engine/io/cell_loader.h"

#include <cmath>
#include <map>
#include <utility>

#include <fmt/format.h>

#include "engine/kinematics/robot_model.h"

namespace trajopt::io {
namespace {

// Values by joint name onto `q`: DOFs get them, fixed and mimic joints are
// skipped with a warning, other names are an error.
Status AssignJoints(const kinematics::RobotModel& model,
                    const std::vector<std::pair<std::string, double>>& values,
                    const std::string& field, Eigen::VectorXd* q,
                    std::vector<std::string>* warnings) {
  for (const auto& [joint, value] : values) {
    if (const std::optional<int> dof = model.FindDof(joint)) {
      (*q)(*dof) = value;
      continue;
    }
    bool exists = false;
    for (const kinematics::Joint& j : model.joints()) exists = exists || j.name == joint;
    if (!exists) {
      return InvalidField(
          field, "UNKNOWN_JOINT",
          fmt::format("{}: robot '{}' has no joint '{}'", field, model.name(), joint));
    }
    warnings->push_back(fmt::format("{}: joint '{}' does not move; ignored", field, joint));
  }
  return absl::OkStatus();
}

}  // namespace

StatusOr<LoadedCell> BuildCell(const CellSpec& spec) {
  LoadedCell out;
  out.name = spec.name;
  out.warnings = spec.warnings;
  std::map<std::pair<std::string, std::string>, std::shared_ptr<const collision::RobotGeometry>>
      loaded;
  std::vector<planning::CellRobot> robots;
  for (size_t r = 0; r < spec.robots.size(); ++r) {
    const CellRobotSpec& robot = spec.robots[r];
    auto& geometry = loaded[{robot.urdf_path, robot.srdf_path}];
    if (geometry == nullptr) {
      TRAJOPT_ASSIGN_OR_RETURN(kinematics::RobotSource source,
                               kinematics::RobotSourceFromFiles(robot.urdf_path, robot.srdf_path));
      TRAJOPT_ASSIGN_OR_RETURN(std::shared_ptr<const kinematics::RobotModel> model,
                               kinematics::RobotModel::Load(source));
      TRAJOPT_ASSIGN_OR_RETURN(geometry, collision::RobotGeometry::Build(std::move(model)));
    }
    Eigen::VectorXd start = geometry->model->default_configuration();
    TRAJOPT_RETURN_IF_ERROR(AssignJoints(
        *geometry->model, robot.start, fmt::format("robots[{}].start", r), &start, &out.warnings));
    robots.push_back({robot.name, geometry, robot.X_WB, std::move(start)});
  }
  const std::vector<planning::CellRobot> placed = robots;
  TRAJOPT_ASSIGN_OR_RETURN(
      out.cell, planning::Cell::Create(std::move(robots), spec.scene.value_or(collision::Scene{})));
  for (size_t i = 0; i < spec.tasks.size(); ++i) {
    const CellTaskSpec& task = spec.tasks[i];
    const std::string field = fmt::format("tasks[{}]", i);
    const std::optional<int> r = out.cell->FindRobot(task.robot);
    if (!r) {
      return InvalidField(field + ".robot", "UNKNOWN_ROBOT",
                          fmt::format("{}: no robot '{}'", field, task.robot));
    }
    const kinematics::RobotModel& model = *placed[*r].geometry->model;
    const kinematics::Group* group = model.FindGroup(task.group);
    if (group == nullptr) {
      return InvalidField(
          field + ".group", "UNKNOWN_GROUP",
          fmt::format("{}: robot '{}' has no group '{}'", field, task.robot, task.group));
    }
    // Exactly the group's joints: a goal that names others, or misses one,
    // says something other than what would be planned.
    Eigen::VectorXd goal = Eigen::VectorXd::Constant(static_cast<int>(group->dofs.size()), NAN);
    for (const auto& [joint, value] : task.goal) {
      const std::optional<int> dof = model.FindDof(joint);
      int k = -1;
      for (size_t j = 0; dof && j < group->dofs.size(); ++j) {
        if (group->dofs[j] == *dof) k = static_cast<int>(j);
      }
      if (k < 0) {
        return InvalidField(
            field + ".goal", "JOINT_NOT_IN_GROUP",
            fmt::format("{}.goal: '{}' is not a joint of group '{}'", field, joint, task.group));
      }
      goal(k) = value;
    }
    for (size_t k = 0; k < group->dofs.size(); ++k) {
      if (std::isnan(goal(static_cast<int>(k)))) {
        return InvalidField(field + ".goal", "JOINT_COUNT_MISMATCH",
                            fmt::format("{}.goal: joint '{}' of group '{}' is missing", field,
                                        model.dof_name(group->dofs[k]), task.group));
      }
    }
    planning::CellTask planned;
    planned.robot = task.robot;
    planned.request.group = task.group;
    planned.request.goal = planning::JointGoal{goal};
    planned.start_time_s = task.start_time_s;
    for (size_t j = i + 1; j < spec.tasks.size() && !planned.end_by_s; ++j) {
      if (spec.tasks[j].robot == task.robot) planned.end_by_s = spec.tasks[j].start_time_s;
    }
    out.tasks.push_back(std::move(planned));
  }
  return out;
}

StatusOr<std::vector<planning::CellTaskResult>> PlanCellTasks(
    LoadedCell* cell, const std::function<void(int, const planning::CellTaskResult&)>& on_task) {
  std::vector<planning::CellTaskResult> results;
  for (size_t i = 0; i < cell->tasks.size(); ++i) {
    TRAJOPT_ASSIGN_OR_RETURN(planning::CellTaskResult result,
                             planning::PlanCellTask(*cell->cell, cell->tasks[i]));
    if (result.motion) {
      const int r = *cell->cell->FindRobot(cell->tasks[i].robot);
      // The plan was validated against this very cell; the commit's own
      // check is the one a server makes, run here too so that both paths
      // accept exactly the same motions.
      const Status commit = cell->cell->CheckCommit(r, *result.motion);
      if (commit.ok()) {
        cell->cell = cell->cell->WithMotion(r, *result.motion);
      } else {
        result.plan.success = false;
        result.plan.message = std::string(commit.message());
        result.motion.reset();
      }
    }
    if (on_task) on_task(static_cast<int>(i), result);
    results.push_back(std::move(result));
  }
  return results;
}

}  // namespace trajopt::io
