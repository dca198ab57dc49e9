#include "engine/collision/validator.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <exception>
#include <string_view>
#include <unordered_map>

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

Status CheckMaxStep(const ValidationOptions& options) {
  if (!(std::isfinite(options.max_step) && options.max_step > 0)) {
    return InvalidArgument(
        "INVALID_OPTION",
        fmt::format("ValidationOptions.max_step = {}; must be positive", options.max_step));
  }
  return absl::OkStatus();
}

Status CheckWaypoints(const kinematics::RobotModel& model,
                      const std::vector<Eigen::VectorXd>& waypoints,
                      const ValidationOptions& options) {
  TRAJOPT_RETURN_IF_ERROR(CheckMaxStep(options));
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

Status CheckInTime(const std::vector<PlacedRobot>& robots, int moving, double begin_s, double end_s,
                   const ValidationOptions& options) {
  TRAJOPT_RETURN_IF_ERROR(CheckMaxStep(options));
  if (!(options.max_time_step_s > 0)) {
    return InvalidArgument("INVALID_OPTION",
                           fmt::format("ValidationOptions.max_time_step_s = {}; must be positive",
                                       options.max_time_step_s));
  }
  if (moving < 0 || moving >= static_cast<int>(robots.size())) {
    return InvalidArgument("INVALID_ROBOT_INDEX",
                           fmt::format("moving = {}; robots has {}", moving, robots.size()));
  }
  if (!std::isfinite(begin_s) || !std::isfinite(end_s)) {
    return InvalidArgument("NON_FINITE_VALUE",
                           fmt::format("begin_s = {}, end_s = {}; must be finite", begin_s, end_s));
  }
  if (end_s < begin_s) {
    return InvalidArgument("INVALID_TIME_INTERVAL",
                           fmt::format("end_s = {} is before begin_s = {}", end_s, begin_s));
  }
  std::unordered_map<std::string_view, size_t> seen;
  for (size_t i = 0; i < robots.size(); ++i) {
    const PlacedRobot& r = robots[i];
    if (r.name.empty() || r.name.find('/') != std::string::npos) {
      return InvalidArgument(
          "INVALID_ROBOT_NAME",
          fmt::format("robots[{}].name = '{}'; must be non-empty and without '/'", i, r.name));
    }
    if (auto [it, added] = seen.emplace(r.name, i); !added) {
      return InvalidArgument(
          "DUPLICATE_NAME",
          fmt::format("robots[{}].name = '{}'; robots[{}] has it too", i, r.name, it->second));
    }
    if (r.robot == nullptr) {
      return InvalidArgument("MISSING_ROBOT",
                             fmt::format("robots[{}].robot ('{}') is null", i, r.name));
    }
    if (r.motion == nullptr) {
      return InvalidArgument("MISSING_MOTION",
                             fmt::format("robots[{}].motion ('{}') is null", i, r.name));
    }
    TRAJOPT_RETURN_IF_ERROR(ValidatePose(r.X_WB, fmt::format("robots[{}].X_WB ('{}')", i, r.name)));
    const kinematics::RobotModel& model = r.robot->model();
    if (r.motion->num_dofs() != model.num_dofs()) {
      return InvalidArgument(
          "TRAJECTORY_SIZE_MISMATCH",
          fmt::format("robots[{}].motion ('{}'): has {} values, robot '{}' has {} DOFs", i, r.name,
                      r.motion->num_dofs(), model.name(), model.num_dofs()));
    }
    // JointTimeline::Resting takes any configuration.
    const auto& positions = r.motion->positions();
    for (size_t p = 0; p < positions.size(); ++p) {
      if (!positions[p].allFinite()) {
        return InvalidArgument(
            "NON_FINITE_VALUE",
            fmt::format("robots[{}].motion ('{}') point {}: non-finite value", i, r.name, p));
      }
    }
  }
  return absl::OkStatus();
}

// The first DOF of q outside the model's limits by more than `tolerance`.
std::optional<JointLimitViolation> LimitViolation(const kinematics::RobotModel& model,
                                                  const Eigen::VectorXd& q, double tolerance,
                                                  int waypoint, double time) {
  for (int d = 0; d < model.num_dofs(); ++d) {
    const double lo = model.lower_limits()(d), hi = model.upper_limits()(d);
    if (q(d) < lo - tolerance || q(d) > hi + tolerance) {
      return JointLimitViolation{waypoint, model.dof_name(d), q(d), lo, hi, time};
    }
  }
  return std::nullopt;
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

namespace {

// One validation's own FCL objects for a robot's geometry, posed state by
// state: copies of the prototypes (see Impl::Geometry).
class PosedRobot {
 public:
  explicit PosedRobot(const ValidatorRobot& robot) : robot_(&robot), state_(robot.model()) {
    for (const auto& g : robot.impl().geometries) {
      parts_.push_back(std::make_unique<fcl::CollisionObjectd>(*g.prototype));
    }
  }

  // Poses the parts at configuration q with the root at *X_WB. nullptr poses
  // them in the robot's own frame with no product by an identity, which could
  // flip the sign of a zero and so change ValidateTrajectory's answers. Does
  // nothing and returns false when the robot is already posed at q.
  bool Pose(const Eigen::VectorXd& q, const Eigen::Isometry3d* X_WB) {
    if (posed_ && q == state_.q()) return false;
    posed_ = true;
    kinematics::ForwardKinematics(robot_->model(), q, &state_);
    const auto& geometries = robot_->impl().geometries;
    bound_ = fcl::AABBd();
    for (size_t g = 0; g < parts_.size(); ++g) {
      Eigen::Isometry3d X_WG = state_.X_WL(geometries[g].link) * geometries[g].X_LG;
      if (X_WB != nullptr) X_WG = *X_WB * X_WG;
      parts_[g]->setTransform(X_WG);
      parts_[g]->computeAABB();
      bound_ += parts_[g]->getAABB();
    }
    return true;
  }

  const ValidatorRobot& robot() const { return *robot_; }
  fcl::CollisionObjectd* part(int g) const { return parts_[g].get(); }
  int num_parts() const { return static_cast<int>(parts_.size()); }
  const fcl::AABBd& bound() const { return bound_; }  // of every part
  const std::string& link_name(int g) const {
    return robot_->model().links()[robot_->impl().geometries[g].link].name;
  }

 private:
  const ValidatorRobot* robot_;
  std::vector<std::unique_ptr<fcl::CollisionObjectd>> parts_;
  kinematics::KinematicsState state_;
  fcl::AABBd bound_;
  bool posed_ = false;
};

// The first contact of `robot` as posed with the scene, then (when
// check_self) with itself; `prefix` goes before its link names.
std::optional<TrajectoryContact> SceneOrSelfContact(const PosedRobot& robot,
                                                    const ValidatorScene& scene, bool check_self,
                                                    const std::string& prefix, double time) {
  const fcl::DynamicAABBTreeCollisionManagerd& manager = scene.impl().manager;
  for (int g = 0; g < robot.num_parts(); ++g) {
    WorldHit hit{robot.part(g), nullptr};
    manager.collide(robot.part(g), &hit, FirstWorldHit);
    if (hit.obstacle != nullptr) {
      return TrajectoryContact{
          .time = time,
          .link = prefix + robot.link_name(g),
          .other = scene.impl().ids[reinterpret_cast<size_t>(hit.obstacle->getUserData())],
          .depth_m = DeepestPenetration(robot.part(g), hit.obstacle)};
    }
  }
  if (!check_self) return std::nullopt;
  for (auto [a, b] : robot.robot().impl().self_pairs) {
    if (!robot.part(a)->getAABB().overlap(robot.part(b)->getAABB())) continue;
    fcl::CollisionRequestd request;
    fcl::CollisionResultd contact;
    if (fcl::collide(robot.part(a), robot.part(b), request, contact) == 0) continue;
    return TrajectoryContact{.time = time,
                             .link = prefix + robot.link_name(a),
                             .other = prefix + robot.link_name(b),
                             .self = true,
                             .depth_m = DeepestPenetration(robot.part(a), robot.part(b))};
  }
  return std::nullopt;
}

// The first contact between any link of `robot` and any link of `other`.
std::optional<TrajectoryContact> RobotContact(const PosedRobot& robot, const std::string& name,
                                              const PosedRobot& other,
                                              const std::string& other_name, double time) {
  if (!robot.bound().overlap(other.bound())) return std::nullopt;
  for (int a = 0; a < robot.num_parts(); ++a) {
    const fcl::AABBd& box = robot.part(a)->getAABB();
    if (!box.overlap(other.bound())) continue;
    for (int b = 0; b < other.num_parts(); ++b) {
      if (!box.overlap(other.part(b)->getAABB())) continue;
      fcl::CollisionRequestd request;
      fcl::CollisionResultd contact;
      if (fcl::collide(robot.part(a), other.part(b), request, contact) == 0) continue;
      return TrajectoryContact{.time = time,
                               .link = name + "/" + robot.link_name(a),
                               .other = other_name + "/" + other.link_name(b),
                               .other_robot = other_name,
                               .depth_m = DeepestPenetration(robot.part(a), other.part(b))};
    }
  }
  return std::nullopt;
}

// The index of the timeline point whose configuration `motion` has at t, or
// -1 when t lies strictly between two points.
int PointAt(const JointTimeline& motion, double t) {
  const std::vector<double>& times = motion.times_s();
  if (t <= times.front()) return 0;
  if (t >= times.back()) return static_cast<int>(times.size()) - 1;
  const auto it = std::lower_bound(times.begin(), times.end(), t);
  return *it == t ? static_cast<int>(it - times.begin()) : -1;
}

}  // namespace

StatusOr<ValidationResult> ValidateTrajectory(const ValidatorRobot& robot,
                                              const ValidatorScene& scene,
                                              const std::vector<Eigen::VectorXd>& waypoints,
                                              const ValidationOptions& options) {
  const kinematics::RobotModel& model = robot.model();
  TRAJOPT_RETURN_IF_ERROR(CheckWaypoints(model, waypoints, options));

  ValidationResult result;
  for (size_t t = 0; t < waypoints.size() && !result.first_limit_violation; ++t) {
    result.first_limit_violation =
        LimitViolation(model, waypoints[t], options.joint_limit_tolerance, static_cast<int>(t),
                       static_cast<double>(t));
  }
  result.within_limits = !result.first_limit_violation;

  try {
    PosedRobot posed(robot);
    // Checks configuration q; records the first contact at `time`.
    auto collides = [&](const Eigen::VectorXd& q, double time) {
      ++result.states_checked;
      posed.Pose(q, nullptr);
      result.first_contact =
          SceneOrSelfContact(posed, scene, options.check_self_collision, "", time);
      return result.first_contact.has_value();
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

StatusOr<ValidationResult> ValidateInTime(const std::vector<PlacedRobot>& robots, int moving,
                                          const ValidatorScene& scene, double begin_s, double end_s,
                                          const ValidationOptions& options) {
  TRAJOPT_RETURN_IF_ERROR(CheckInTime(robots, moving, begin_s, end_s, options));
  const PlacedRobot& me = robots[moving];
  const kinematics::RobotModel& model = me.robot->model();
  const JointTimeline& mine = *me.motion;

  ValidationResult result;
  auto check_limits = [&](int point, double t, const Eigen::VectorXd& q) {
    if (!result.first_limit_violation) {
      result.first_limit_violation =
          LimitViolation(model, q, options.joint_limit_tolerance, point, t);
    }
  };
  check_limits(PointAt(mine, begin_s), begin_s, mine.At(begin_s));
  for (size_t i = 0; i < mine.times_s().size(); ++i) {
    const double t = mine.times_s()[i];
    if (t > begin_s && t < end_s) check_limits(static_cast<int>(i), t, mine.positions()[i]);
  }
  if (end_s > begin_s) check_limits(PointAt(mine, end_s), end_s, mine.At(end_s));
  result.within_limits = !result.first_limit_violation;

  // Between two consecutive breakpoints every robot moves linearly.
  std::vector<double> breakpoints = {begin_s, end_s};
  for (const PlacedRobot& r : robots) {
    const std::vector<double> inside = r.motion->BreakpointsIn(begin_s, end_s);
    breakpoints.insert(breakpoints.end(), inside.begin(), inside.end());
  }
  std::sort(breakpoints.begin(), breakpoints.end());
  breakpoints.erase(std::unique(breakpoints.begin(), breakpoints.end()), breakpoints.end());

  const size_t n = robots.size();
  try {
    std::vector<PosedRobot> posed;
    posed.reserve(n);
    for (const PlacedRobot& r : robots) posed.emplace_back(*r.robot);
    const std::string prefix = me.name + "/";
    std::vector<Eigen::VectorXd> q(n);

    // Checks the robots at configurations q; records the first contact at t.
    // A robot still where the last state had it is not posed again, and
    // robots[moving] not checked against the scene and itself again: that
    // state was clear of them.
    auto collides = [&](double t) {
      ++result.states_checked;
      if (posed[moving].Pose(q[moving], &me.X_WB)) {
        result.first_contact =
            SceneOrSelfContact(posed[moving], scene, options.check_self_collision, prefix, t);
        if (result.first_contact) return true;
      }
      for (size_t r = 0; r < n; ++r) {
        if (static_cast<int>(r) == moving) continue;
        posed[r].Pose(q[r], &robots[r].X_WB);
        result.first_contact = RobotContact(posed[moving], me.name, posed[r], robots[r].name, t);
        if (result.first_contact) return true;
      }
      return false;
    };

    std::vector<Eigen::VectorXd> from(n), delta(n);
    for (size_t k = 0; k + 1 < breakpoints.size(); ++k) {
      const double t0 = breakpoints[k], dt = breakpoints[k + 1] - t0;
      double largest = 0;
      for (size_t r = 0; r < n; ++r) {
        from[r] = robots[r].motion->At(t0);
        delta[r] = robots[r].motion->At(breakpoints[k + 1]) - from[r];
        if (delta[r].size() > 0) largest = std::max(largest, delta[r].cwiseAbs().maxCoeff());
      }
      const int64_t steps =
          largest == 0
              ? 1
              : std::max<int64_t>({1, static_cast<int64_t>(std::ceil(largest / options.max_step)),
                                   static_cast<int64_t>(std::ceil(dt / options.max_time_step_s))});
      for (int64_t i = 0; i < steps; ++i) {
        const double f = static_cast<double>(i) / static_cast<double>(steps);
        for (size_t r = 0; r < n; ++r) q[r] = from[r] + f * delta[r];
        if (collides(t0 + f * dt)) {
          result.collision_free = false;
          return result;
        }
      }
    }
    for (size_t r = 0; r < n; ++r) q[r] = robots[r].motion->At(end_s);
    if (collides(end_s)) result.collision_free = false;
  } catch (const std::exception& e) {
    return absl::InternalError(fmt::format("validation in time: FCL: {}", e.what()));
  }
  return result;
}

}  // namespace trajopt::collision
