trajopt_library(trajopt_needle
  SOURCES kinematics.cc formulation.cc planner.cc curve_check.cc scenes.cc
  DEPS trajopt_sco trajopt_collision trajopt_common Eigen3::Eigen fmt::fmt)
