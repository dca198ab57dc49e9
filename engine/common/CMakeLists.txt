trajopt_library(trajopt_common
  SOURCES status.cc geometry.cc se3.cc convex_hull.cc joint_timeline.cc
  DEPS Eigen3::Eigen absl::status absl::statusor absl::strings fmt::fmt Qhull::qhull_r)
