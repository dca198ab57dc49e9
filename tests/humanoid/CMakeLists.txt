# The walks it plans are the benchmark's (bench/atlas_walks.h).
if(TRAJOPT_BUILD_BENCH)
  trajopt_test(humanoid_test SOURCES humanoid_test.cc DEPS trajopt_atlas_walks tinyxml2::tinyxml2)
endif()
