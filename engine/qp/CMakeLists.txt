trajopt_library(trajopt_qp
  SOURCES qp_problem.cc band_ldlt.cc interior_point_solver.cc
  DEPS trajopt_common Eigen3::Eigen)
