# HACD (Sec. VI-A's convex decomposition): libbullet-extras-dev ships it
# without pkg-config or CMake files; its float64 build matches bullet-float64.
find_library(HACD64_LIBRARY HACD-float64 REQUIRED)
trajopt_library(trajopt_collision
  SOURCES scene.cc narrowphase.cc convex_hull_shape.cc collision_world.cc robot_checker.cc validator.cc
          validator_cover.cc motion_bound.cc robot_geometry.cc convex_decomposition.cc
  DEPS trajopt_common trajopt_kinematics PkgConfig::BULLET64 PkgConfig::FCL
       ${HACD64_LIBRARY} Eigen3::Eigen fmt::fmt)
