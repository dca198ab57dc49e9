trajopt_library(trajopt_kinematics
  SOURCES robot_model.cc robot_source.cc kinematics_state.cc center_of_mass.cc mesh_loader.cc
          srdf.cc urdf_structure.cc
  DEPS trajopt_common Eigen3::Eigen urdfdom::urdfdom_model console_bridge::console_bridge
       tinyxml2::tinyxml2 assimp::assimp)
