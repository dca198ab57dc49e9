trajopt_test(common_test SOURCES status_test.cc geometry_test.cc se3_test.cc convex_hull_test.cc
            DEPS trajopt_common)
