#include "client/html_export.h"

#include <fmt/format.h>

#include <fstream>

#include "engine/io/moveit_yaml.h"
#include "engine/kinematics/robot_model.h"
#include "server/viewer.h"

namespace trajopt::client {

Status WritePlanHtml(const std::string& path, const PlanFiles& files,
                     const v1::PlanResult& result) {
  TRAJOPT_ASSIGN_OR_RETURN(
      kinematics::RobotSource source,
      kinematics::RobotSourceFromFiles(files.urdf, files.srdf, files.package_paths));
  TRAJOPT_ASSIGN_OR_RETURN(std::shared_ptr<const kinematics::RobotModel> model,
                           kinematics::RobotModel::Load(source));
  TRAJOPT_ASSIGN_OR_RETURN(collision::Scene scene, io::LoadPlanningSceneYaml(files.scene));
  TRAJOPT_ASSIGN_OR_RETURN(
      nlohmann::json motion,
      server::viewer::MotionJson(*model, model->default_configuration(), result.trajectory()));
  const nlohmann::json document = {{"title", fmt::format("{} in {}", model->name(), files.scene)},
                                   {"robot", server::viewer::RobotJson(*model)},
                                   {"scene", server::viewer::SceneJson(scene)},
                                   {"motion", std::move(motion)},
                                   {"plan", {{"result", server::viewer::SummaryJson(result)}}}};
  const std::string page = server::viewer::StandalonePage(document);
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(page.data(), static_cast<std::streamsize>(page.size()));
  out.close();
  if (!out) {
    return WithReason(absl::UnavailableError(fmt::format("--html '{}': cannot write it", path)),
                      "FILE_NOT_WRITABLE");
  }
  return absl::OkStatus();
}

}  // namespace trajopt::client
