# Ipopt is the independent reference backend of the QP zoo: tests only, never
# linked into the product libraries (it drags in ~70 packages).
pkg_check_modules(IPOPT REQUIRED IMPORTED_TARGET ipopt)
trajopt_test(qp_test
  SOURCES band_ldlt_test.cc qp_solver_test.cc interior_point_solver_test.cc ipopt_reference.cc
  DEPS trajopt_qp PkgConfig::IPOPT)
