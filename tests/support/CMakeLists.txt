# Locating ../shared and the source tree, small mesh files, ports and child
# processes; used by the tests and by the benchmarks, which load the same
# problems.
add_library(trajopt_test_support STATIC shared_data.cc mesh_files.cc free_port.cc
            child_process.cc)
target_include_directories(trajopt_test_support PUBLIC ${PROJECT_SOURCE_DIR})
target_compile_definitions(trajopt_test_support PRIVATE
  TRAJOPT_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
target_link_libraries(trajopt_test_support PUBLIC GTest::gtest PRIVATE fmt::fmt trajopt_warnings)
