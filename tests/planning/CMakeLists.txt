trajopt_test(planner_test SOURCES planner_test.cc DEPS trajopt_planning trajopt_io)
