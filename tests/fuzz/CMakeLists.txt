# libFuzzer targets, one per kind of untrusted input (README.md here; run by
# deploy/fuzz.sh). Configured only with TRAJOPT_FUZZ, where every library is
# compiled with -fsanitize=fuzzer-no-link,address,undefined.

# The server sources that the wire conversions, RegisterRobot and CreateScene
# run, rather than all of trajopt_server_lib: that one also holds the gRPC
# services, TLS, metrics and the etcd client with its generated stubs, which
# no fuzzer calls and which would lengthen the clang build of every CI run.
add_library(trajopt_fuzz_server STATIC
  ${PROJECT_SOURCE_DIR}/server/convert.cc
  ${PROJECT_SOURCE_DIR}/server/registry.cc
  ${PROJECT_SOURCE_DIR}/server/durable_store.cc
  ${PROJECT_SOURCE_DIR}/server/logging.cc
  ${PROJECT_SOURCE_DIR}/server/mesh_sandbox.cc
  ${PROJECT_SOURCE_DIR}/server/status_mapping.cc)
target_include_directories(trajopt_fuzz_server PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(trajopt_fuzz_server
  PUBLIC trajopt_proto trajopt_io trajopt_planning trajopt_collision trajopt_kinematics
         trajopt_common PkgConfig::SECCOMP OpenSSL::Crypto gRPC::grpc++ spdlog::spdlog fmt::fmt
  PRIVATE trajopt_warnings)

# The invariants every fuzzer asserts and the robot they plan for.
add_library(trajopt_fuzz_support STATIC fuzz_support.cc)
target_link_libraries(trajopt_fuzz_support
  PUBLIC trajopt_planning trajopt_collision trajopt_kinematics trajopt_common fmt::fmt
  PRIVATE trajopt_warnings)

add_custom_target(trajopt_fuzzers)

# trajopt_fuzzer(NAME DEPS ...): bin/NAME from NAME.cc, with libFuzzer's main.
function(trajopt_fuzzer name)
  cmake_parse_arguments(ARG "" "" "DEPS" ${ARGN})
  add_executable(${name} ${name}.cc)
  target_link_libraries(${name} PRIVATE ${ARG_DEPS} trajopt_fuzz_support trajopt_executable)
  target_link_options(${name} PRIVATE -fsanitize=fuzzer)
  add_dependencies(trajopt_fuzzers ${name})
endfunction()

trajopt_fuzzer(urdf_srdf_fuzzer DEPS trajopt_collision trajopt_kinematics)
trajopt_fuzzer(mesh_fuzzer DEPS trajopt_kinematics)
trajopt_fuzzer(moveit_yaml_fuzzer DEPS trajopt_io)
trajopt_fuzzer(trajopt_json_fuzzer DEPS trajopt_io)
trajopt_fuzzer(cell_yaml_fuzzer DEPS trajopt_io)
trajopt_fuzzer(wire_fuzzer DEPS trajopt_fuzz_server)
# Where relative paths in the fuzzed cell.yaml resolve: `scene: scene.yaml`
# is the demo scene.
target_compile_definitions(cell_yaml_fuzzer PRIVATE
  TRAJOPT_FUZZ_CELL_FOLDER="${PROJECT_SOURCE_DIR}/models/demo_arm")
