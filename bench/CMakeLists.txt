# Google Benchmark micro-benchmarks (one binary per layer) and the planning
# benchmark runner. Run them from a Release build; figures go in README.md.

# trajopt_benchmark(NAME SOURCES ... DEPS ...): a Google Benchmark binary in bin/.
function(trajopt_benchmark name)
  cmake_parse_arguments(ARG "" "" "SOURCES;DEPS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR})
  target_link_libraries(${name} PRIVATE ${ARG_DEPS} benchmark::benchmark trajopt_warnings)
endfunction()

# One line per layer below; each owner edits only its own line.
trajopt_benchmark(kinematics_bench SOURCES kinematics_bench.cc DEPS trajopt_kinematics)
trajopt_benchmark(collision_bench SOURCES collision_bench.cc ../tests/collision/mbm_scene.cc DEPS trajopt_collision trajopt_test_support yaml-cpp)
