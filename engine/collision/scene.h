#pragma once
// A scene: the obstacles around a robot, as plain data. The collision layer
// builds its Bullet world from it, the validator its FCL world; importers
// (MoveIt YAML, TrajOpt JSON) and the service produce it.

#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "engine/common/geometry.h"
#include "engine/common/status.h"

namespace trajopt::collision {

struct SceneObject {
  std::string id;  // unique within the scene
  Shape shape;
  Eigen::Isometry3d X_WO = Eigen::Isometry3d::Identity();  // object pose in the robot's world frame
};

struct Scene {
  std::vector<SceneObject> objects;
};

// Checks ids are non-empty and unique, shapes and poses valid; the error
// names the object ("scene object 'shelf': box size must be positive ...").
Status ValidateScene(const Scene& scene);

}  // namespace trajopt::collision
