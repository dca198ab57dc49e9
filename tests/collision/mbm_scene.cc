#include "tests/collision/mbm_scene.h"

#include <variant>

#include "engine/io/moveit_yaml.h"

namespace trajopt::testing {
namespace {

// The full configuration of a request's start (or joint goal): the group's
// values over the held DOFs.
StatusOr<Eigen::VectorXd> ReadMbmConfiguration(const kinematics::RobotModel& model,
                                               const std::string& path, bool goal) {
  TRAJOPT_ASSIGN_OR_RETURN(io::MotionPlanRequest mpr, io::LoadMotionPlanRequestYaml(path));
  TRAJOPT_ASSIGN_OR_RETURN(planning::PlanRequest request, io::ToPlanRequest(mpr, model, path));
  Eigen::VectorXd q = request.fixed_positions.size() == model.num_dofs()
                          ? request.fixed_positions
                          : model.default_configuration();
  const Eigen::VectorXd& values =
      goal ? std::get<planning::JointGoal>(request.goal).positions : request.start;
  const kinematics::Group* group = model.FindGroup(request.group);
  for (size_t k = 0; k < group->dofs.size(); ++k) q(group->dofs[k]) = values(k);
  return q;
}

}  // namespace

StatusOr<collision::Scene> ReadMbmScene(const std::string& path) {
  return io::LoadPlanningSceneYaml(path);
}

StatusOr<Eigen::VectorXd> ReadMbmStart(const kinematics::RobotModel& model,
                                       const std::string& path) {
  return ReadMbmConfiguration(model, path, false);
}

StatusOr<Eigen::VectorXd> ReadMbmGoal(const kinematics::RobotModel& model,
                                      const std::string& path) {
  return ReadMbmConfiguration(model, path, true);
}

StatusOr<std::shared_ptr<const kinematics::RobotModel>> LoadPanda(const std::string& shared_dir) {
  const std::string dir = shared_dir + "/robots/panda/";
  TRAJOPT_ASSIGN_OR_RETURN(
      auto source, kinematics::RobotSourceFromFiles(dir + "panda.urdf", dir + "panda.srdf"));
  return kinematics::RobotModel::Load(source);
}

}  // namespace trajopt::testing
