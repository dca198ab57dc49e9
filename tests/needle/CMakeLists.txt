trajopt_test(needle_test SOURCES kinematics_test.cc formulation_test.cc planner_test.cc
  DEPS trajopt_needle)
