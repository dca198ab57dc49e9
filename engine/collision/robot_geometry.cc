#include "engine/collision/robot_geometry.h"

#include <algorithm>

#include <fmt/format.h>

namespace trajopt::collision {

StatusOr<std::shared_ptr<const RobotGeometry>> RobotGeometry::Build(
    std::shared_ptr<const kinematics::RobotModel> model, const RobotGeometryOptions& options) {
  const auto& links = model->links();
  if (!options.allow_no_collision_geometry &&
      std::all_of(links.begin(), links.end(),
                  [](const kinematics::Link& link) { return link.collision.empty(); })) {
    return InvalidArgument(
        "NO_COLLISION_GEOMETRY",
        fmt::format("robot '{}': no link has collision geometry, so nothing would keep a plan "
                    "off an obstacle; allow_no_collision_geometry accepts it anyway",
                    model->name()));
  }
  auto geometry = std::make_shared<RobotGeometry>();
  TRAJOPT_ASSIGN_OR_RETURN(geometry->collision, RobotCollisionModel::Build(model, options.link_meshes));
  TRAJOPT_ASSIGN_OR_RETURN(geometry->validator, ValidatorRobot::Build(model));
  geometry->model = std::move(model);
  return std::shared_ptr<const RobotGeometry>(std::move(geometry));
}

}  // namespace trajopt::collision
