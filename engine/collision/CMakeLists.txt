trajopt_library(trajopt_collision
  SOURCES scene.cc narrowphase.cc convex_hull_shape.cc collision_world.cc robot_checker.cc validator.cc
          motion_bound.cc robot_geometry.cc
  DEPS trajopt_common trajopt_kinematics PkgConfig::BULLET64 PkgConfig::FCL
       Eigen3::Eigen fmt::fmt)
