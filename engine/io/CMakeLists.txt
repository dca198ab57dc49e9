# Problem files: MoveIt PlanningScene / MotionPlanRequest YAML and the
# original TrajOpt JSON and its OpenRAVE environment XML, multi-robot
# cell.yaml. Sits above planning; nothing in
# engine/ includes it.
trajopt_library(trajopt_io
  SOURCES text_file.cc moveit_yaml.cc trajopt_json.cc openrave_env.cc cell_file.cc
          cell_loader.cc
  DEPS trajopt_planning trajopt_collision trajopt_kinematics trajopt_common yaml-cpp
       nlohmann_json::nlohmann_json tinyxml2::tinyxml2)
