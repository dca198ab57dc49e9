trajopt_test(collision_test
  SOURCES narrowphase_test.cc collision_world_test.cc robot_checker_test.cc validator_test.cc
          validator_in_time_test.cc
          fcl_agreement_test.cc convex_hull_shape_test.cc mbm_scene.cc terrain.cc
  DEPS trajopt_collision trajopt_io PkgConfig::FCL)
trajopt_test(convex_decomposition_test
  SOURCES convex_decomposition_test.cc shelf_mesh.cc
  DEPS trajopt_collision)
