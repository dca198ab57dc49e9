trajopt_test(collision_test
  SOURCES narrowphase_test.cc collision_world_test.cc
  DEPS trajopt_collision)
