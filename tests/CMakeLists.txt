# Tests mirror the tree: tests/<folder>/<name>_test.cc tests engine/<folder>/.
# Data-dependent tests find ../shared through TRAJOPT_SHARED_DIR (set below to
# the folder beside the checkout) and skip with a message when it is absent.

# trajopt_test(NAME SOURCES ... DEPS ...): one GoogleTest binary in bin/.
function(trajopt_test name)
  cmake_parse_arguments(ARG "" "" "SOURCES;DEPS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_DEPS} trajopt_test_support GTest::gtest_main
                        GTest::gmock trajopt_executable)
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60
                       PROPERTIES ENVIRONMENT "TRAJOPT_BIN_DIR=${CMAKE_BINARY_DIR}/bin")
endfunction()

add_subdirectory(common)
add_subdirectory(kinematics)
add_subdirectory(collision)
add_subdirectory(qp)
add_subdirectory(sco)
add_subdirectory(planning)
add_subdirectory(needle)
add_subdirectory(humanoid)
add_subdirectory(io)
add_subdirectory(server)
add_subdirectory(deploy)
add_subdirectory(python)
add_subdirectory(viewer)
