trajopt_test(io_test
  SOURCES test_robot.cc moveit_yaml_test.cc trajopt_json_test.cc
  DEPS trajopt_io fmt::fmt)
