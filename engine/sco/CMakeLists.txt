trajopt_library(trajopt_sco
  SOURCES problem.cc optimizer.cc
  DEPS trajopt_qp trajopt_common Eigen3::Eigen)
