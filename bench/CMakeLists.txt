# Google Benchmark micro-benchmarks (one binary per layer) and the planning
# benchmark runner. Run them from a Release build; figures go in README.md.

# trajopt_benchmark(NAME SOURCES ... DEPS ...): a Google Benchmark binary in bin/.
function(trajopt_benchmark name)
  cmake_parse_arguments(ARG "" "" "SOURCES;DEPS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR})
  target_link_libraries(${name} PRIVATE ${ARG_DEPS} benchmark::benchmark trajopt_executable)
endfunction()

# One line per layer below; each owner edits only its own line.
trajopt_benchmark(collision_bench SOURCES collision_bench.cc ../tests/collision/mbm_scene.cc
                  ../tests/collision/terrain.cc DEPS trajopt_collision trajopt_io trajopt_test_support)
# The planning benchmark runner and its OMPL baseline. OMPL's pkg-config
# file adds -std=c++14 and a bogus -L, so only its headers and library are used.
add_library(trajopt_ompl_rrtconnect STATIC ompl_rrtconnect.cc)
target_include_directories(trajopt_ompl_rrtconnect PUBLIC ${PROJECT_SOURCE_DIR})
target_include_directories(trajopt_ompl_rrtconnect SYSTEM PRIVATE ${OMPL_INCLUDE_DIRS})
target_link_libraries(trajopt_ompl_rrtconnect PUBLIC trajopt_planning trajopt_collision
                      PRIVATE ${pkgcfg_lib_OMPL_ompl} trajopt_warnings)
add_executable(trajopt-bench trajopt_bench.cc)
target_compile_definitions(trajopt-bench PRIVATE TRAJOPT_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
target_link_libraries(trajopt-bench PRIVATE trajopt_ompl_rrtconnect trajopt_io CLI11::CLI11
                      nlohmann_json::nlohmann_json trajopt_executable)
add_executable(trajopt-make-cells make_cells.cc)
target_link_libraries(trajopt-make-cells PRIVATE trajopt_io CLI11::CLI11 trajopt_executable)
add_executable(trajopt-make-pr2-problems make_pr2_problems.cc)
target_link_libraries(trajopt-make-pr2-problems PRIVATE trajopt_io CLI11::CLI11 trajopt_executable)
trajopt_benchmark(kinematics_bench SOURCES kinematics_bench.cc DEPS trajopt_kinematics)
trajopt_benchmark(server_bench SOURCES server_bench.cc DEPS trajopt_server_lib trajopt_client trajopt_io)
# It plans the demo robot, which building trajopt-server copies beside the binaries.
add_dependencies(server_bench trajopt-server)
trajopt_benchmark(qp_bench SOURCES qp_bench.cc DEPS trajopt_qp)
trajopt_benchmark(decomposition_bench SOURCES decomposition_bench.cc ../tests/collision/shelf_mesh.cc
                  DEPS trajopt_collision trajopt_kinematics)
# The runner of the Atlas walks of the humanoid planner (paper Sec. VII-A);
# their library, trajopt_atlas_walks, is client/CMakeLists.txt's (`trajopt walk --fig8`).
add_executable(trajopt-humanoid-bench humanoid_bench.cc)
target_compile_definitions(trajopt-humanoid-bench PRIVATE TRAJOPT_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
target_link_libraries(trajopt-humanoid-bench PRIVATE trajopt_atlas_walks CLI11::CLI11
                      nlohmann_json::nlohmann_json trajopt_executable)
# The needle benchmark (engine/needle) and its OMPL control-RRT baseline.
add_executable(trajopt-needle-bench needle_bench.cc ompl_needle_rrt.cc)
target_include_directories(trajopt-needle-bench PRIVATE ${PROJECT_SOURCE_DIR})
target_include_directories(trajopt-needle-bench SYSTEM PRIVATE ${OMPL_INCLUDE_DIRS})
target_link_libraries(trajopt-needle-bench PRIVATE trajopt_needle ${pkgcfg_lib_OMPL_ompl}
                      CLI11::CLI11 trajopt_executable)
