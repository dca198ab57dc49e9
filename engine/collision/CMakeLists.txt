trajopt_library(trajopt_collision
  SOURCES scene.cc narrowphase.cc collision_world.cc
  DEPS trajopt_common PkgConfig::BULLET64 Eigen3::Eigen fmt::fmt)
