#include "engine/collision/validator.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <exception>

#include <fcl/fcl.h>
#include <fmt/format.h>

#include "engine/kinematics/kinematics_state.h"

namespace trajopt::collision {
namespace {

using GeometryPtr = std::shared_ptr<fcl::CollisionGeometryd>;

// OBB, not OBBRSS: FCL fits a primitive's bounding volume anew on every
// mesh-primitive query, and only for OBB does it have closed forms (boxes,
// spheres, cylinders, capsules, cones); for OBBRSS it runs a PCA fit of the
// primitive's vertices, which took a third of the validator's time. Collision
// queries (no distances are asked) use only the OBB part of an OBBRSS anyway.
GeometryPtr MakeBvh(const std::vector<Eigen::Vector3d>& vertices,
                    const std::vector<std::array<int, 3>>& triangles) {
  std::vector<fcl::Vector3d> points(vertices.begin(), vertices.end());
  std::vector<fcl::Triangle> faces;
  faces.reserve(triangles.size());
  for (const auto& t : triangles) faces.emplace_back(t[0], t[1], t[2]);
  auto bvh = std::make_shared<fcl::BVHModel<fcl::OBBd>>();
  bvh->beginModel(static_cast<int>(faces.size()), static_cast<int>(points.size()));
  bvh->addSubModel(points, faces);
  bvh->endModel();
  return bvh;
}

// FCL geometry on the original shape: primitives as FCL primitives, meshes as
// a BVH of their triangles, convex meshes as a BVH of their hull's triangles.
StatusOr<GeometryPtr> MakeFclGeometry(const Shape& shape, std::string_view what) {
  TRAJOPT_RETURN_IF_ERROR(ValidateShape(shape, what));
  if (const auto* box = std::get_if<Box>(&shape)) {
    return GeometryPtr(
        std::make_shared<fcl::Boxd>(box->size_m.x(), box->size_m.y(), box->size_m.z()));
  }
  if (const auto* sphere = std::get_if<Sphere>(&shape)) {
    return GeometryPtr(std::make_shared<fcl::Sphered>(sphere->radius_m));
  }
  if (const auto* cyl = std::get_if<Cylinder>(&shape)) {
    return GeometryPtr(std::make_shared<fcl::Cylinderd>(cyl->radius_m, cyl->length_m));
  }
  if (const auto* cap = std::get_if<Capsule>(&shape)) {
    return GeometryPtr(std::make_shared<fcl::Capsuled>(cap->radius_m, cap->length_m));
  }
  if (const auto* mesh = std::get_if<Mesh>(&shape)) {
    return MakeBvh(mesh->triangles->vertices, mesh->triangles->triangles);
  }
  const auto& hull = *std::get<ConvexMesh>(shape).hull;
  return MakeBvh(hull.vertices, hull.triangles);
}

double DeepestPenetration(fcl::CollisionObjectd* a, fcl::CollisionObjectd* b) {
  fcl::CollisionRequestd request(/*num_max_contacts=*/64, /*enable_contact=*/true);
  fcl::CollisionResultd result;
  fcl::collide(a, b, request, result);
  double depth = 0;
  for (size_t i = 0; i < result.numContacts(); ++i) {
    depth = std::max(depth, result.getContact(i).penetration_depth);
  }
  return depth;
}

struct WorldHit {
  fcl::CollisionObjectd* robot = nullptr;
  fcl::CollisionObjectd* obstacle = nullptr;
};

// Broadphase callback: stops (returns true) at the first touching pair.
bool FirstWorldHit(fcl::CollisionObjectd* o1, fcl::CollisionObjectd* o2, void* data) {
  auto* hit = static_cast<WorldHit*>(data);
  fcl::CollisionRequestd request;
  fcl::CollisionResultd result;
  if (fcl::collide(o1, o2, request, result) == 0) return false;
  hit->obstacle = o1 == hit->robot ? o2 : o1;
  return true;
}

Status CheckWaypoints(const kinematics::RobotModel& model,
                      const std::vector<Eigen::VectorXd>& waypoints,
                      const ValidationOptions& options) {
  if (!(std::isfinite(options.max_step) && options.max_step > 0)) {
    return InvalidArgument(
        "INVALID_OPTION",
        fmt::format("ValidationOptions.max_step = {}; must be positive", options.max_step));
  }
  if (waypoints.empty()) {
    return InvalidArgument("EMPTY_TRAJECTORY", "trajectory: no waypoints");
  }
  for (size_t t = 0; t < waypoints.size(); ++t) {
    if (waypoints[t].size() != model.num_dofs()) {
      return InvalidArgument(
          "TRAJECTORY_SIZE_MISMATCH",
          fmt::format("trajectory waypoint {}: has {} values, robot '{}' has {} DOFs", t,
                      waypoints[t].size(), model.name(), model.num_dofs()));
    }
    if (!waypoints[t].allFinite()) {
      return InvalidArgument("NON_FINITE_VALUE",
                             fmt::format("trajectory waypoint {}: non-finite value", t));
    }
  }
  return absl::OkStatus();
}

}  // namespace

struct ValidatorRobot::Impl {
  struct Geometry {
    int link = -1;
    // Built here, once: FCL's CollisionObject constructor writes its
    // geometry's local AABB, so validations running at once on different
    // threads copy this object rather than construct one on the shared
    // geometry.
    std::unique_ptr<const fcl::CollisionObjectd> prototype;
    Eigen::Isometry3d X_LG = Eigen::Isometry3d::Identity();
  };
  std::vector<Geometry> geometries;
  std::vector<std::pair<int, int>> self_pairs;  // geometry indices, links not disabled
};

ValidatorRobot::~ValidatorRobot() = default;

StatusOr<std::shared_ptr<const ValidatorRobot>> ValidatorRobot::Build(
    std::shared_ptr<const kinematics::RobotModel> model) {
  auto impl = std::make_unique<Impl>();
  try {
    const auto& links = model->links();
    for (int l = 0; l < static_cast<int>(links.size()); ++l) {
      for (size_t i = 0; i < links[l].collision.size(); ++i) {
        const std::string what = fmt::format("link '{}' collision #{}", links[l].name, i);
        TRAJOPT_RETURN_IF_ERROR(ValidatePose(links[l].collision[i].X_LG, what));
        TRAJOPT_ASSIGN_OR_RETURN(GeometryPtr geometry,
                                 MakeFclGeometry(links[l].collision[i].shape, what));
        impl->geometries.push_back({l, std::make_unique<const fcl::CollisionObjectd>(geometry),
                                    links[l].collision[i].X_LG});
      }
    }
  } catch (const std::exception& e) {
    return absl::InternalError(fmt::format("robot '{}': FCL: {}", model->name(), e.what()));
  }
  const int n = static_cast<int>(impl->geometries.size());
  for (int a = 0; a < n; ++a) {
    for (int b = a + 1; b < n; ++b) {
      const int la = impl->geometries[a].link, lb = impl->geometries[b].link;
      if (la != lb && !model->SelfCollisionDisabled(la, lb)) impl->self_pairs.emplace_back(a, b);
    }
  }
  std::shared_ptr<ValidatorRobot> robot(new ValidatorRobot());
  robot->model_ = std::move(model);
  robot->impl_ = std::move(impl);
  return std::shared_ptr<const ValidatorRobot>(std::move(robot));
}

struct ValidatorScene::Impl {
  std::vector<std::unique_ptr<fcl::CollisionObjectd>> obstacles;  // user data: the index
  std::vector<std::string> ids;                                   // per obstacle
  fcl::DynamicAABBTreeCollisionManagerd manager;
};

ValidatorScene::~ValidatorScene() = default;

StatusOr<std::shared_ptr<const ValidatorScene>> ValidatorScene::Build(const Scene& scene) {
  TRAJOPT_RETURN_IF_ERROR(ValidateScene(scene));
  auto impl = std::make_unique<Impl>();
  try {
    std::vector<fcl::CollisionObjectd*> obstacle_ptrs;
    for (const SceneObject& object : scene.objects) {
      TRAJOPT_ASSIGN_OR_RETURN(
          GeometryPtr geometry,
          MakeFclGeometry(object.shape, fmt::format("scene object '{}'", object.id)));
      impl->obstacles.push_back(std::make_unique<fcl::CollisionObjectd>(geometry, object.X_WO));
      impl->obstacles.back()->setUserData(reinterpret_cast<void*>(impl->ids.size()));
      impl->ids.push_back(object.id);
      obstacle_ptrs.push_back(impl->obstacles.back().get());
    }
    impl->manager.registerObjects(obstacle_ptrs);
    impl->manager.setup();
  } catch (const std::exception& e) {
    return absl::InternalError(fmt::format("validator scene: FCL: {}", e.what()));
  }
  std::shared_ptr<ValidatorScene> built(new ValidatorScene());
  built->impl_ = std::move(impl);
  return std::shared_ptr<const ValidatorScene>(std::move(built));
}

StatusOr<ValidationResult> ValidateTrajectory(const ValidatorRobot& robot,
                                              const ValidatorScene& scene,
                                              const std::vector<Eigen::VectorXd>& waypoints,
                                              const ValidationOptions& options) {
  const kinematics::RobotModel& model = robot.model();
  const ValidatorRobot::Impl& impl = robot.impl();
  const fcl::DynamicAABBTreeCollisionManagerd& manager = scene.impl().manager;
  TRAJOPT_RETURN_IF_ERROR(CheckWaypoints(model, waypoints, options));

  ValidationResult result;
  for (size_t t = 0; t < waypoints.size() && !result.first_limit_violation; ++t) {
    for (int d = 0; d < model.num_dofs(); ++d) {
      const double q = waypoints[t](d);
      const double lo = model.lower_limits()(d), hi = model.upper_limits()(d);
      if (q < lo - options.joint_limit_tolerance || q > hi + options.joint_limit_tolerance) {
        result.within_limits = false;
        result.first_limit_violation =
            JointLimitViolation{static_cast<int>(t), model.dof_name(d), q, lo, hi};
        break;
      }
    }
  }

  try {
    std::vector<std::unique_ptr<fcl::CollisionObjectd>> parts;
    for (const auto& g : impl.geometries) {
      parts.push_back(std::make_unique<fcl::CollisionObjectd>(*g.prototype));
    }
    kinematics::KinematicsState state(model);
    const auto& links = model.links();

    // Checks configuration q; records the first contact at `time`.
    auto collides = [&](const Eigen::VectorXd& q, double time) {
      ++result.states_checked;
      kinematics::ForwardKinematics(model, q, &state);
      for (size_t g = 0; g < parts.size(); ++g) {
        parts[g]->setTransform(state.X_WL(impl.geometries[g].link) * impl.geometries[g].X_LG);
        parts[g]->computeAABB();
      }
      for (size_t g = 0; g < parts.size(); ++g) {
        WorldHit hit{parts[g].get(), nullptr};
        manager.collide(parts[g].get(), &hit, FirstWorldHit);
        if (hit.obstacle != nullptr) {
          result.first_contact = TrajectoryContact{
              time, links[impl.geometries[g].link].name,
              scene.impl().ids[reinterpret_cast<size_t>(hit.obstacle->getUserData())], false,
              DeepestPenetration(parts[g].get(), hit.obstacle)};
          return true;
        }
      }
      if (!options.check_self_collision) return false;
      for (auto [a, b] : impl.self_pairs) {
        if (!parts[a]->getAABB().overlap(parts[b]->getAABB())) continue;
        fcl::CollisionRequestd request;
        fcl::CollisionResultd contact;
        if (fcl::collide(parts[a].get(), parts[b].get(), request, contact) == 0) continue;
        result.first_contact = TrajectoryContact{
            time, links[impl.geometries[a].link].name, links[impl.geometries[b].link].name, true,
            DeepestPenetration(parts[a].get(), parts[b].get())};
        return true;
      }
      return false;
    };

    Eigen::VectorXd q(model.num_dofs());
    for (size_t t = 0; t + 1 < waypoints.size(); ++t) {
      const Eigen::VectorXd delta = waypoints[t + 1] - waypoints[t];
      const int steps =
          std::max(1, static_cast<int>(std::ceil(delta.cwiseAbs().maxCoeff() / options.max_step)));
      for (int k = 0; k < steps; ++k) {
        const double f = static_cast<double>(k) / steps;
        q = waypoints[t] + f * delta;
        if (collides(q, static_cast<double>(t) + f)) {
          result.collision_free = false;
          return result;
        }
      }
    }
    if (collides(waypoints.back(), static_cast<double>(waypoints.size() - 1))) {
      result.collision_free = false;
    }
  } catch (const std::exception& e) {
    return absl::InternalError(fmt::format("trajectory validation: FCL: {}", e.what()));
  }
  return result;
}

StatusOr<ValidationResult> ValidateTrajectory(const ValidatorRobot& robot,
                                              const ValidatorScene& scene,
                                              const Eigen::MatrixXd& waypoints,
                                              const ValidationOptions& options) {
  std::vector<Eigen::VectorXd> rows;
  rows.reserve(waypoints.rows());
  for (Eigen::Index t = 0; t < waypoints.rows(); ++t) rows.emplace_back(waypoints.row(t));
  return ValidateTrajectory(robot, scene, rows, options);
}

StatusOr<ValidationResult> ValidateTrajectory(const ValidatorRobot& robot, const Scene& scene,
                                              const std::vector<Eigen::VectorXd>& waypoints,
                                              const ValidationOptions& options) {
  TRAJOPT_ASSIGN_OR_RETURN(std::shared_ptr<const ValidatorScene> built,
                           ValidatorScene::Build(scene));
  return ValidateTrajectory(robot, *built, waypoints, options);
}

}  // namespace trajopt::collision
