#include "tests/collision/mbm_scene.h"

#include <exception>

#include <fmt/format.h>
#include <yaml-cpp/yaml.h>

namespace trajopt::testing {

StatusOr<collision::Scene> ReadMbmScene(const std::string& path) {
  collision::Scene scene;
  try {
    const YAML::Node root = YAML::LoadFile(path);
    for (const YAML::Node& object : root["world"]["collision_objects"]) {
      const std::string id = object["id"].as<std::string>();
      const YAML::Node primitives = object["primitives"];
      for (size_t i = 0; i < primitives.size(); ++i) {
        collision::SceneObject out;
        out.id = primitives.size() == 1 ? id : fmt::format("{}#{}", id, i);
        const std::string type = primitives[i]["type"].as<std::string>();
        const auto dims = primitives[i]["dimensions"].as<std::vector<double>>();
        if (type == "box" && dims.size() == 3) {
          out.shape = Box{Eigen::Vector3d(dims[0], dims[1], dims[2])};
        } else if (type == "cylinder" && dims.size() == 2) {
          out.shape = Cylinder{.radius_m = dims[1], .length_m = dims[0]};
        } else {
          return absl::InvalidArgumentError(
              fmt::format("{}: object '{}': unsupported primitive '{}'", path, id, type));
        }
        const YAML::Node pose = object["primitive_poses"][i];
        const auto p = pose["position"].as<std::vector<double>>();
        const auto q = pose["orientation"].as<std::vector<double>>();
        out.X_WO.linear() = Eigen::Quaterniond(q[3], q[0], q[1], q[2]).normalized().matrix();
        out.X_WO.translation() = Eigen::Vector3d(p[0], p[1], p[2]);
        scene.objects.push_back(std::move(out));
      }
    }
  } catch (const std::exception& e) {
    return absl::InvalidArgumentError(fmt::format("{}: {}", path, e.what()));
  }
  return scene;
}

StatusOr<Eigen::VectorXd> ReadMbmStart(const kinematics::RobotModel& model,
                                       const std::string& path) {
  Eigen::VectorXd q = model.default_configuration();
  try {
    const YAML::Node state = YAML::LoadFile(path)["start_state"]["joint_state"];
    const auto names = state["name"].as<std::vector<std::string>>();
    const auto positions = state["position"].as<std::vector<double>>();
    for (size_t i = 0; i < names.size() && i < positions.size(); ++i) {
      if (auto dof = model.FindDof(names[i])) q(*dof) = positions[i];
    }
  } catch (const std::exception& e) {
    return absl::InvalidArgumentError(fmt::format("{}: {}", path, e.what()));
  }
  return q;
}

StatusOr<Eigen::VectorXd> ReadMbmGoal(const kinematics::RobotModel& model,
                                      const std::string& path) {
  Eigen::VectorXd q = model.default_configuration();
  try {
    const YAML::Node goal = YAML::LoadFile(path)["goal_constraints"][0]["joint_constraints"];
    for (const YAML::Node& joint : goal) {
      if (auto dof = model.FindDof(joint["joint_name"].as<std::string>())) {
        q(*dof) = joint["position"].as<double>();
      }
    }
  } catch (const std::exception& e) {
    return absl::InvalidArgumentError(fmt::format("{}: {}", path, e.what()));
  }
  return q;
}

StatusOr<std::shared_ptr<const kinematics::RobotModel>> LoadPanda(const std::string& shared_dir) {
  const std::string dir = shared_dir + "/robots/panda/";
  TRAJOPT_ASSIGN_OR_RETURN(
      auto source, kinematics::RobotSourceFromFiles(dir + "panda.urdf", dir + "panda.srdf"));
  return kinematics::RobotModel::Load(source);
}

}  // namespace trajopt::testing
