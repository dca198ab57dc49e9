trajopt_library(trajopt_qp
  SOURCES qp_problem.cc qp_solver.cc presolve.cc kkt_system.cc band_ldlt.cc
          interior_point_solver.cc
  DEPS trajopt_common Eigen3::Eigen)
