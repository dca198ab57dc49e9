trajopt_test(planner_test SOURCES planner_test.cc ../collision/shelf_mesh.cc
  DEPS trajopt_planning trajopt_io)
trajopt_test(time_parameterization_test SOURCES time_parameterization_test.cc DEPS trajopt_planning)
trajopt_test(term_gradient_test SOURCES term_gradient_test.cc DEPS trajopt_planning trajopt_io)
trajopt_test(cell_test SOURCES cell_test.cc DEPS trajopt_planning trajopt_io)
trajopt_test(length_scale_test SOURCES length_scale_test.cc DEPS trajopt_planning)
