trajopt_test(kinematics_test
  SOURCES kinematics_test_util.cc forward_kinematics_test.cc robot_model_test.cc
          mesh_loader_test.cc bad_input_test.cc demo_scene_test.cc
  DEPS trajopt_kinematics yaml-cpp)
