trajopt_library(trajopt_qp
  SOURCES qp_problem.cc admm_solver.cc
  DEPS trajopt_common Eigen3::Eigen)
