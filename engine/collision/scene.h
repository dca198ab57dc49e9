#pragma once
// A scene: the obstacles around a robot, as plain data. The collision layer
// builds its Bullet world from it, the validator its FCL world; importers
// (MoveIt YAML, TrajOpt JSON) and the service produce it.

#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "engine/collision/convex_decomposition.h"
#include "engine/common/geometry.h"
#include "engine/common/status.h"

namespace trajopt::collision {

// The longest id a scene object may have, in bytes; the service holds scene
// and request ids to it too. Ids are echoed in errors, in contact reports and
// in every log line and progress event of a call: a 30 MB request id made one
// plan's log line 30 MB and its stream hold 300 MB.
inline constexpr size_t kMaxIdBytes = 256;

struct SceneObject {
  std::string id;  // unique within the scene
  Shape shape;
  Eigen::Isometry3d X_WO = Eigen::Isometry3d::Identity();  // object pose in the robot's world frame
  // How the optimizer models a Mesh shape (kAuto: its triangles, or its
  // convex pieces when it is far from convex); the validator checks its
  // triangles whatever this says.
  MeshModel mesh_model = MeshModel::kAuto;
};

struct Scene {
  std::vector<SceneObject> objects;
};

// Checks ids are non-empty, at most kMaxIdBytes and unique, shapes and poses
// valid; the error
// names the object ("scene object 'shelf': box size must be positive ...").
Status ValidateScene(const Scene& scene);

}  // namespace trajopt::collision
