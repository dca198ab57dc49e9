trajopt_test(kinematics_test
  SOURCES kinematics_test_util.cc forward_kinematics_test.cc
  DEPS trajopt_kinematics)
