trajopt_test(io_test
  SOURCES test_robot.cc moveit_yaml_test.cc trajopt_json_test.cc openrave_env_test.cc
          cell_file_test.cc
  DEPS trajopt_io fmt::fmt)
# Runs bin/trajopt-bench itself (found through TRAJOPT_BIN_DIR).
trajopt_test(io_bench_smoke_test
  SOURCES bench_smoke_test.cc
  DEPS nlohmann_json::nlohmann_json fmt::fmt)
if(TRAJOPT_BUILD_BENCH)
  add_dependencies(io_bench_smoke_test trajopt-bench)
endif()
