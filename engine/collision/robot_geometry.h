#pragma once
// A robot ready to plan with: its kinematic model and the two collision
// models built from its links (the optimizer's convex shapes, the
// validator's FCL geometry). Built once, when a robot is registered or
// loaded, so a link whose geometry cannot be used fails there; immutable, so
// every worker, every plan and every benchmark baseline shares one.

#include <memory>

#include "engine/collision/robot_checker.h"
#include "engine/collision/validator.h"
#include "engine/common/status.h"
#include "engine/kinematics/robot_model.h"

namespace trajopt::collision {

struct RobotGeometryOptions {
  // A robot none of whose links has collision geometry is refused unless
  // this is true: nothing would keep its plans off obstacles, yet each would
  // be reported collision-free.
  bool allow_no_collision_geometry = false;
  // How the optimizer models link meshes (RobotCollisionModel::Build); the
  // validator checks their triangles whatever this says.
  MeshModel link_meshes = MeshModel::kAuto;
};

struct RobotGeometry {
  // Errors: those of RobotCollisionModel::Build and ValidatorRobot::Build
  // (naming the link), NO_COLLISION_GEOMETRY.
  static StatusOr<std::shared_ptr<const RobotGeometry>> Build(
      std::shared_ptr<const kinematics::RobotModel> model, const RobotGeometryOptions& options = {});

  std::shared_ptr<const kinematics::RobotModel> model;
  std::shared_ptr<const RobotCollisionModel> collision;
  std::shared_ptr<const ValidatorRobot> validator;
};

}  // namespace trajopt::collision
