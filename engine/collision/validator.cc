#include "engine/collision/validator.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <exception>
#include <limits>
#include <string_view>
#include <unordered_map>

#include <fcl/fcl.h>
#include <fmt/format.h>

#include "engine/collision/motion_bound.h"
#include "engine/collision/validator_cover.h"
#include "engine/kinematics/kinematics_state.h"

namespace trajopt::collision {
namespace {

using GeometryPtr = std::shared_ptr<fcl::CollisionGeometryd>;

// For collision queries OBB, not OBBRSS: FCL fits a primitive's bounding
// volume anew on every mesh-primitive query, and only for OBB does it have
// closed forms (boxes, spheres, cylinders, capsules, cones); for OBBRSS it runs
// a PCA fit of the primitive's vertices, which took a third of the
// validator's time. FCL measures distances only with RSS-like volumes (its
// OBB has no distance): the distance BVHs are RSS.
template <typename BV>
GeometryPtr MakeBvh(const std::vector<Eigen::Vector3d>& vertices,
                    const std::vector<std::array<int, 3>>& triangles) {
  std::vector<fcl::Vector3d> points(vertices.begin(), vertices.end());
  std::vector<fcl::Triangle> faces;
  faces.reserve(triangles.size());
  for (const auto& t : triangles) faces.emplace_back(t[0], t[1], t[2]);
  auto bvh = std::make_shared<fcl::BVHModel<BV>>();
  bvh->beginModel(static_cast<int>(faces.size()), static_cast<int>(points.size()));
  bvh->addSubModel(points, faces);
  bvh->endModel();
  return bvh;
}

// A convex hull as FCL's solid convex, which GJK measures distances to.
GeometryPtr MakeConvex(const ConvexHull& hull) {
  auto vertices = std::make_shared<std::vector<fcl::Vector3d>>(hull.vertices.begin(),
                                                               hull.vertices.end());
  auto faces = std::make_shared<std::vector<int>>();
  faces->reserve(4 * hull.triangles.size());
  for (const auto& t : hull.triangles) faces->insert(faces->end(), {3, t[0], t[1], t[2]});
  return std::make_shared<fcl::Convexd>(vertices, static_cast<int>(hull.triangles.size()), faces);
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
    return MakeBvh<fcl::OBBd>(mesh->triangles->vertices, mesh->triangles->triangles);
  }
  const auto& hull = *std::get<ConvexMesh>(shape).hull;
  return MakeBvh<fcl::OBBd>(hull.vertices, hull.triangles);
}

// The geometry distances are measured to, for a shape whose collision
// geometry (MakeFclGeometry) is `collision`: a mesh's triangles in an RSS BVH
// (hollow, as FCL's collision queries see them), a convex mesh's solid hull,
// a primitive itself.
GeometryPtr MakeExactDistanceGeometry(const Shape& shape, const GeometryPtr& collision) {
  if (const auto* mesh = std::get_if<Mesh>(&shape)) {
    return MakeBvh<fcl::RSSd>(mesh->triangles->vertices, mesh->triangles->triangles);
  }
  if (const auto* convex = std::get_if<ConvexMesh>(&shape)) return MakeConvex(*convex->hull);
  return collision;
}

// FCL's distance between two posed objects; a failed (non-finite) answer
// counts as touching. FCL's own GJK: the validator spent 40% less time with
// it than with libccd's, whose distance projects onto triangles at length.
double FclDistance(const fcl::CollisionObjectd* a, const fcl::CollisionObjectd* b) {
  fcl::DistanceRequestd request;
  request.gjk_solver_type = fcl::GST_INDEP;
  fcl::DistanceResultd result;
  const double d = fcl::distance(a, b, request, result);
  return std::isfinite(d) ? d : 0.0;
}

double DeepestPenetration(const fcl::CollisionObjectd* a, const fcl::CollisionObjectd* b) {
  fcl::CollisionRequestd request(/*num_max_contacts=*/64, /*enable_contact=*/true);
  fcl::CollisionResultd result;
  fcl::collide(a, b, request, result);
  double depth = 0;
  for (size_t i = 0; i < result.numContacts(); ++i) {
    depth = std::max(depth, result.getContact(i).penetration_depth);
  }
  return depth;
}

Status CheckOptions(const ValidationOptions& options) {
  if (!(std::isfinite(options.contact_distance_m) && options.contact_distance_m > 0)) {
    return InvalidArgument("INVALID_OPTION",
                           fmt::format("ValidationOptions.contact_distance_m = {}; must be positive",
                                       options.contact_distance_m));
  }
  return absl::OkStatus();
}

Status CheckWaypoints(const kinematics::RobotModel& model,
                      const std::vector<Eigen::VectorXd>& waypoints,
                      const ValidationOptions& options) {
  TRAJOPT_RETURN_IF_ERROR(CheckOptions(options));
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
  TRAJOPT_RETURN_IF_ERROR(CheckOptions(options));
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
    // threads copy these objects rather than construct them on the shared
    // geometry. `prototype` is the collision geometry; distances are
    // measured to `hull` (a mesh's convex hull, a lower bound on the
    // distance to its triangles; else the shape itself) and, when the hull
    // touches, to `exact` (a mesh's triangles; null for the others).
    std::unique_ptr<const fcl::CollisionObjectd> prototype, hull, exact;
    Eigen::Isometry3d X_LG = Eigen::Isometry3d::Identity();
    std::vector<CoverSphere> cover;  // in the part's frame (validator_cover.h)
  };
  std::vector<Geometry> geometries;
  std::vector<std::pair<int, int>> self_pairs;  // geometry indices, links not disabled
  MotionBound motion;                           // per geometry
};

ValidatorRobot::~ValidatorRobot() = default;

StatusOr<std::shared_ptr<const ValidatorRobot>> ValidatorRobot::Build(
    std::shared_ptr<const kinematics::RobotModel> model) {
  auto impl = std::make_unique<Impl>();
  std::vector<PartPlacement> placements;
  try {
    const auto& links = model->links();
    for (int l = 0; l < static_cast<int>(links.size()); ++l) {
      for (size_t i = 0; i < links[l].collision.size(); ++i) {
        const kinematics::CollisionGeometry& part = links[l].collision[i];
        const std::string what = fmt::format("link '{}' collision #{}", links[l].name, i);
        TRAJOPT_RETURN_IF_ERROR(ValidatePose(part.X_LG, what));
        TRAJOPT_ASSIGN_OR_RETURN(GeometryPtr geometry, MakeFclGeometry(part.shape, what));
        const auto* mesh = std::get_if<Mesh>(&part.shape);
        GeometryPtr exact = MakeExactDistanceGeometry(part.shape, geometry);
        GeometryPtr hull = mesh != nullptr ? MakeConvex(*mesh->hull) : exact;
        impl->geometries.push_back(
            {l, std::make_unique<const fcl::CollisionObjectd>(geometry),
             std::make_unique<const fcl::CollisionObjectd>(hull),
             mesh != nullptr ? std::make_unique<const fcl::CollisionObjectd>(exact) : nullptr,
             part.X_LG, CoverShape(part.shape)});
        placements.push_back({l, part.X_LG, &part.shape});
      }
    }
  } catch (const std::exception& e) {
    return absl::InternalError(fmt::format("robot '{}': FCL: {}", model->name(), e.what()));
  }
  impl->motion = MotionBound(*model, placements);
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
  // Per obstacle, what distances are measured to (MakeExactDistanceGeometry):
  // null when it is the obstacle itself.
  std::vector<std::unique_ptr<fcl::CollisionObjectd>> distance_objects;
  std::vector<std::string> ids;  // per obstacle
  std::vector<PointBound> bounds;  // per obstacle (validator_cover.h)
  fcl::DynamicAABBTreeCollisionManagerd manager;

  const fcl::CollisionObjectd* DistanceObject(size_t i) const {
    return distance_objects[i] ? distance_objects[i].get() : obstacles[i].get();
  }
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
      GeometryPtr exact = MakeExactDistanceGeometry(object.shape, geometry);
      impl->obstacles.push_back(std::make_unique<fcl::CollisionObjectd>(geometry, object.X_WO));
      impl->obstacles.back()->setUserData(reinterpret_cast<void*>(impl->ids.size()));
      impl->distance_objects.push_back(
          exact == geometry ? nullptr : std::make_unique<fcl::CollisionObjectd>(exact, object.X_WO));
      impl->ids.push_back(object.id);
      impl->bounds.emplace_back(object.shape, object.X_WO);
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

double BallDistance(const ValidatorScene& scene, const Eigen::Vector3d& p_W, double radius_m,
                    std::string* nearest) {
  const ValidatorScene::Impl& impl = scene.impl();
  const fcl::CollisionObjectd ball(std::make_shared<fcl::Sphered>(radius_m),
                                   Eigen::Isometry3d(Eigen::Translation3d(p_W)));
  double best = std::numeric_limits<double>::infinity();
  for (size_t i = 0; i < impl.obstacles.size(); ++i) {
    // The gap to the obstacle's AABB bounds its distance from below.
    const fcl::AABBd& box = impl.obstacles[i]->getAABB();
    if ((p_W.cwiseMax(box.min_).cwiseMin(box.max_) - p_W).norm() - radius_m >= best) continue;
    const double d = FclDistance(&ball, impl.DistanceObject(i));
    if (d < best) {
      best = d;
      if (nearest != nullptr) *nearest = impl.ids[i];
    }
  }
  return best;
}

namespace {

// One validation's own FCL objects for a robot's geometry, posed state by
// state: copies of the prototypes (see Impl::Geometry).
class PosedRobot {
 public:
  explicit PosedRobot(const ValidatorRobot& robot) : robot_(&robot), state_(robot.model()) {
    for (const auto& g : robot.impl().geometries) {
      parts_.push_back(std::make_unique<fcl::CollisionObjectd>(*g.prototype));
      hulls_.push_back(std::make_unique<fcl::CollisionObjectd>(*g.hull));
      exacts_.push_back(g.exact ? std::make_unique<fcl::CollisionObjectd>(*g.exact) : nullptr);
      cover_begin_.push_back(static_cast<int>(centers_W_.size()));
      centers_W_.resize(centers_W_.size() + g.cover.size());
    }
    cover_begin_.push_back(static_cast<int>(centers_W_.size()));
    stale_.assign(parts_.size(), true);
  }

  // Poses the parts at configuration q with the root at *X_WB. nullptr poses
  // them in the robot's own frame with no product by an identity, which could
  // flip the sign of a zero. Does nothing when the robot is already posed at q.
  // A part is posed (its FCL objects and cover) when first asked for at this
  // state.
  void Pose(const Eigen::VectorXd& q, const Eigen::Isometry3d* X_WB) {
    if (posed_ && q == state_.q()) return;
    posed_ = true;
    kinematics::ForwardKinematics(robot_->model(), q, &state_);
    X_WB_ = X_WB;
    stale_.assign(parts_.size(), true);
  }

  // Lower bounds on distances from the parts' sphere covers
  // (validator_cover.h): from part g to an obstacle, and from part a of
  // `one` to part b of `other`.
  double CoverDistance(int g, const PointBound& obstacle) const {
    Posed(g);
    const std::vector<CoverSphere>& cover = robot_->impl().geometries[g].cover;
    double d = std::numeric_limits<double>::infinity();
    for (size_t i = 0; i < cover.size(); ++i) {
      d = std::min(d, obstacle.Distance(centers_W_[cover_begin_[g] + i]) - cover[i].radius_m);
    }
    return d;
  }
  static double CoverDistance(const PosedRobot& one, int a, const PosedRobot& other, int b) {
    one.Posed(a);
    other.Posed(b);
    const std::vector<CoverSphere>& ca = one.robot_->impl().geometries[a].cover;
    const std::vector<CoverSphere>& cb = other.robot_->impl().geometries[b].cover;
    double d = std::numeric_limits<double>::infinity();
    for (size_t i = 0; i < ca.size(); ++i) {
      const Eigen::Vector3d& pa = one.centers_W_[one.cover_begin_[a] + i];
      for (size_t j = 0; j < cb.size(); ++j) {
        d = std::min(d, (pa - other.centers_W_[other.cover_begin_[b] + j]).norm() -
                            ca[i].radius_m - cb[j].radius_m);
      }
    }
    return d;
  }

  const ValidatorRobot& robot() const { return *robot_; }
  fcl::CollisionObjectd* part(int g) const { return Posed(g).parts_[g].get(); }
  fcl::CollisionObjectd* hull(int g) const { return Posed(g).hulls_[g].get(); }
  // The mesh's triangles, or the hull when the part is no mesh.
  fcl::CollisionObjectd* exact(int g) const {
    return exacts_[g] ? Posed(g).exacts_[g].get() : hull(g);
  }
  bool has_exact(int g) const { return exacts_[g] != nullptr; }
  const std::string& link_name(int g) const {
    return robot_->model().links()[robot_->impl().geometries[g].link].name;
  }

 private:
  const PosedRobot& Posed(int g) const {
    if (stale_[g]) {
      stale_[g] = false;
      const ValidatorRobot::Impl::Geometry& geometry = robot_->impl().geometries[g];
      Eigen::Isometry3d X_WG = state_.X_WL(geometry.link) * geometry.X_LG;
      if (X_WB_ != nullptr) X_WG = *X_WB_ * X_WG;
      parts_[g]->setTransform(X_WG);
      hulls_[g]->setTransform(X_WG);
      hulls_[g]->computeAABB();
      if (exacts_[g]) exacts_[g]->setTransform(X_WG);
      for (size_t i = 0; i < geometry.cover.size(); ++i) {
        centers_W_[cover_begin_[g] + i] = X_WG * geometry.cover[i].center;
      }
    }
    return *this;
  }

  const ValidatorRobot* robot_;
  std::vector<std::unique_ptr<fcl::CollisionObjectd>> parts_, hulls_, exacts_;
  // The cover spheres' centres in the world, part g's from cover_begin_[g].
  mutable std::vector<Eigen::Vector3d> centers_W_;
  std::vector<int> cover_begin_;
  // Per part: not yet posed at state_ (Posed poses it).
  mutable std::vector<bool> stale_;
  const Eigen::Isometry3d* X_WB_ = nullptr;
  kinematics::KinematicsState state_;
  bool posed_ = false;
};

// A lower bound on the distance between part g of `robot` and `other`
// (posed distance geometry, exact): the hull's distance, or, when the hull
// is closer than `contact`, the triangles'.
double PartDistance(const PosedRobot& robot, int g, const fcl::CollisionObjectd* other,
                    double contact) {
  const double d = FclDistance(robot.hull(g), other);
  if (d >= contact || !robot.has_exact(g)) return d;
  return FclDistance(robot.exact(g), other);
}

// The same between part a of `robot` and part b of `other`.
double PairDistance(const PosedRobot& robot, int a, const PosedRobot& other, int b,
                    double contact) {
  const double d = FclDistance(robot.hull(a), other.hull(b));
  if (d >= contact || !(robot.has_exact(a) || other.has_exact(b))) return d;
  return FclDistance(robot.exact(a), other.exact(b));
}

// When a lower bound from the sphere covers (validator_cover.h) may stand in
// for FCL's distance: it must be at least `contact` (a contact is only ever
// found by FCL) and at least this many times what the cover fell short of
// FCL's distance the last time the item measured both (`shortfall`, infinite
// before that). Then the step it gives is about half FCL's or more, and the
// cover costs a few dozen flops a sphere against a GJK on hundreds of hull
// vertices (40-90 thousand instructions). On 28 MotionBenchMaker problems
// under callgrind, 1 took 9% fewer instructions than 3 and the same as 1.5
// within 3%; 16 spheres a part rather than 8 did no better.
constexpr double kTrustCover = 1;

bool CoverSuffices(double bound, double contact, double shortfall) {
  return bound >= contact && bound >= kTrustCover * shortfall;
}

// A part's distance to the scene through the broadphase: obstacles whose
// AABB, or cover bound, is farther than the closest distance found so far
// (at first `cap`, beyond which distances do not matter) are passed over.
struct SceneDistance {
  const PosedRobot* robot = nullptr;
  int part = -1;
  const ValidatorScene::Impl* scene = nullptr;
  double contact = 0;
  double closest = 0;  // in: the cap; out: a lower bound, at most the cap
  double* shortfall = nullptr;  // the part's, see kTrustCover
  const fcl::CollisionObjectd* touching = nullptr;  // out: an obstacle closer than `contact`
};

bool NearestObstacle(fcl::CollisionObjectd* o1, fcl::CollisionObjectd* o2, void* data,
                     double& dist) {
  auto* query = static_cast<SceneDistance*>(data);
  const fcl::CollisionObjectd* obstacle = o1 == query->robot->hull(query->part) ? o2 : o1;
  if (obstacle->getAABB().distance(query->robot->hull(query->part)->getAABB()) < query->closest) {
    const size_t i = reinterpret_cast<size_t>(obstacle->getUserData());
    const double bound = query->robot->CoverDistance(query->part, query->scene->bounds[i]);
    if (bound < query->closest) {
      if (CoverSuffices(bound, query->contact, *query->shortfall)) {
        query->closest = bound;
      } else {
        const double d = PartDistance(*query->robot, query->part,
                                      query->scene->DistanceObject(i), query->contact);
        *query->shortfall = std::max(0.0, d - bound);
        if (d < query->contact) {
          query->touching = obstacle;
          query->closest = d;
          return true;
        }
        query->closest = std::min(query->closest, d);
      }
    }
  }
  dist = query->closest;
  return false;
}

// What the advancement checks: a part of the validated robot against the
// scene, a pair of its parts, or one of its parts against a part of another
// robot.
struct Item {
  enum class Kind { kScene, kSelf, kRobot } kind;
  int a = -1;      // part of the validated robot
  int b = -1;      // kSelf: its other part; kRobot: the other robot's part
  int robot = -1;  // kRobot: the other robot
};

// A straight-line joint-space motion of every robot between consecutive
// knots u[k] (waypoint index, or time in seconds), validated by conservative
// advancement.
//
// Each item holds a certificate: at the last state it was checked, its bodies
// were d apart, and the bound on how far they can close over the motion since
// then (MotionBound, summed over the intervals, both robots' for kRobot) is
// below d - contact/2. It is checked again where that bound reaches it; the
// next state checked is the earliest such place. A distance below `contact`
// is a contact.
class Advancement {
 public:
  Advancement(std::vector<double> knots, std::vector<std::vector<Eigen::VectorXd>> q,
              std::vector<const Eigen::Isometry3d*> X_WB, std::vector<PosedRobot>* posed,
              const ValidatorScene& scene, const ValidationOptions& options)
      : knots_(std::move(knots)),
        q_(std::move(q)),
        X_WB_(std::move(X_WB)),
        posed_(*posed),
        scene_(scene.impl()),
        contact_(options.contact_distance_m) {
    const PosedRobot& me = posed_[0];
    for (int g = 0; g < static_cast<int>(me.robot().impl().geometries.size()); ++g) {
      items_.push_back({Item::Kind::kScene, g});
    }
    if (options.check_self_collision) {
      for (auto [a, b] : me.robot().impl().self_pairs) items_.push_back({Item::Kind::kSelf, a, b});
    }
    for (int r = 1; r < static_cast<int>(posed_.size()); ++r) {
      const int others = static_cast<int>(posed_[r].robot().impl().geometries.size());
      for (int a = 0; a < static_cast<int>(me.robot().impl().geometries.size()); ++a) {
        for (int b = 0; b < others; ++b) items_.push_back({Item::Kind::kRobot, a, b, r});
      }
    }
    shortfall_.assign(items_.size(), std::numeric_limits<double>::infinity());
    // closing_[i][k]: how much item i's bodies can close over interval k;
    // after_[i][k]: the same summed over intervals k and after. Item g < the
    // number of parts is part g against the scene: its row is the part's
    // motion. A self pair's row is at first the sum of its two parts' rows,
    // which bounds it too; Tighten replaces it by MotionBound::Pair's, which
    // leaves out the joints moving both, once a check needs more (most pairs
    // are certified for the whole trajectory by their first check).
    const size_t intervals = knots_.size() - 1;
    closing_.assign(items_.size(), std::vector<double>(intervals));
    after_.assign(items_.size(), std::vector<double>(intervals + 1, 0.0));
    loose_.assign(items_.size(), false);
    std::vector<kinematics::KinematicsState> at;  // per robot, at the interval's start
    for (const PosedRobot& r : posed_) at.emplace_back(r.robot().model());
    knot_states_.reserve(intervals);
    for (size_t k = 0; k < intervals; ++k) {
      for (size_t r = 0; r < posed_.size(); ++r) {
        kinematics::ForwardKinematics(posed_[r].robot().model(), q_[r][k], &at[r]);
      }
      knot_states_.push_back(at[0]);
      const MotionBound& mine = me.robot().impl().motion;
      const Eigen::VectorXd& qb = q_[0][k + 1];
      for (size_t i = 0; i < items_.size(); ++i) {
        const Item& item = items_[i];
        switch (item.kind) {
          case Item::Kind::kScene:
            closing_[i][k] = mine.Part(item.a, at[0], qb);
            break;
          case Item::Kind::kSelf:
            closing_[i][k] = closing_[item.a][k] + closing_[item.b][k];
            loose_[i] = true;
            break;
          case Item::Kind::kRobot:
            closing_[i][k] = closing_[item.a][k] +
                             posed_[item.robot].robot().impl().motion.Part(
                                 item.b, at[item.robot], q_[item.robot][k + 1]);
            break;
        }
      }
    }
    for (size_t i = 0; i < items_.size(); ++i) Accumulate(i);
  }

  // Runs the advancement; returns the first contact (at time `u`, the
  // robots' names prefixed by the caller) or nothing, and counts the states.
  struct Touch {
    double u = 0;
    const Item* item = nullptr;
    const fcl::CollisionObjectd* obstacle = nullptr;  // kScene
  };
  std::optional<Touch> Run(int* states_checked) {
    if (items_.empty()) return std::nullopt;  // nothing with geometry to check
    std::vector<double> due(items_.size(), knots_.front());
    double u = knots_.front();
    while (true) {
      ++*states_checked;
      PoseAt(u);
      for (size_t i = 0; i < items_.size(); ++i) {
        if (due[i] > u) continue;
        const fcl::CollisionObjectd* obstacle = nullptr;
        const double d = Distance(i, u, &obstacle);
        if (!(d >= contact_)) return Touch{u, &items_[i], obstacle};
        const double needed = Remaining(i, u) + contact_ / 2;  // Distance may tighten it
        due[i] = d >= needed ? kNever : Expiry(i, u, d - contact_ / 2);
      }
      u = *std::min_element(due.begin(), due.end());
      if (u == kNever) return std::nullopt;
    }
  }

 private:
  static constexpr double kNever = std::numeric_limits<double>::infinity();

  void Accumulate(size_t i) {
    for (size_t k = closing_[i].size(); k-- > 0;) after_[i][k] = after_[i][k + 1] + closing_[i][k];
  }

  // Self pair i's rows from MotionBound::Pair.
  void Tighten(size_t i) {
    const MotionBound& mine = posed_[0].robot().impl().motion;
    for (size_t k = 0; k < closing_[i].size(); ++k) {
      closing_[i][k] = mine.Pair(items_[i].a, items_[i].b, knot_states_[k], q_[0][k + 1]);
    }
    Accumulate(i);
    loose_[i] = false;
  }

  // The interval u lies in (the last one at the end).
  size_t Interval(double u) const {
    const auto it = std::upper_bound(knots_.begin(), knots_.end(), u);
    return std::min<size_t>(std::max<std::ptrdiff_t>(it - knots_.begin(), 1) - 1,
                            knots_.size() - 2);
  }

  void PoseAt(double u) {
    for (size_t r = 0; r < posed_.size(); ++r) {
      if (knots_.size() == 1) {
        posed_[r].Pose(q_[r][0], X_WB_[r]);
        continue;
      }
      const size_t k = Interval(u);
      const double f = (u - knots_[k]) / (knots_[k + 1] - knots_[k]);
      if (f == 0) {
        posed_[r].Pose(q_[r][k], X_WB_[r]);
      } else {
        posed_[r].Pose(q_[r][k] + f * (q_[r][k + 1] - q_[r][k]), X_WB_[r]);
      }
    }
  }

  // How much item i's bodies can close from u to the end.
  double Remaining(size_t i, double u) const {
    if (knots_.size() == 1) return 0;
    const size_t k = Interval(u);
    return closing_[i][k] * (knots_[k + 1] - u) / (knots_[k + 1] - knots_[k]) + after_[i][k + 1];
  }

  // Where, after u, item i's bodies may have closed by `budget` (less than
  // Remaining(i, u)).
  double Expiry(size_t i, double u, double budget) const {
    size_t k = Interval(u);
    double from = u;
    while (true) {
      const double length = knots_[k + 1] - knots_[k];
      const double rest = closing_[i][k] * (knots_[k + 1] - from) / length;
      if (budget < rest) {
        // The earliest place the budget may run out; never u itself.
        return std::max(from + budget / closing_[i][k] * length, std::nextafter(u, kNever));
      }
      // Rounding may leave a budget past the last knot: check there.
      if (k + 2 == knots_.size()) return std::max(knots_.back(), std::nextafter(u, kNever));
      budget -= rest;
      from = knots_[++k];
    }
  }

  // A lower bound on item i's distance at u, capped where it certifies the
  // item for the rest of the trajectory: below `contact_`, they touch (and
  // *obstacle is the obstacle for kScene).
  double Distance(size_t i, double u, const fcl::CollisionObjectd** obstacle) {
    const Item& item = items_[i];
    auto cap_at = [&] { return std::max(Remaining(i, u) + contact_ / 2, contact_); };
    double cap = cap_at();
    const PosedRobot& me = posed_[0];
    if (item.kind == Item::Kind::kScene) {
      SceneDistance query{&me, item.a, &scene_, contact_, cap, &shortfall_[i]};
      scene_.manager.distance(me.hull(item.a), &query, NearestObstacle);
      *obstacle = query.touching;
      return query.closest;
    }
    const PosedRobot& other = item.kind == Item::Kind::kSelf ? me : posed_[item.robot];
    // AABBs and covers are farther apart than the bodies in them.
    const double boxes = me.hull(item.a)->getAABB().distance(other.hull(item.b)->getAABB());
    if (boxes >= cap) return cap;
    const double bound = PosedRobot::CoverDistance(me, item.a, other, item.b);
    if (bound >= cap) return cap;
    if (loose_[i]) {
      Tighten(i);
      cap = cap_at();
      if (bound >= cap) return cap;
    }
    if (CoverSuffices(bound, contact_, shortfall_[i])) return bound;
    const double d = PairDistance(me, item.a, other, item.b, contact_);
    shortfall_[i] = std::max(0.0, d - bound);
    return std::min(cap, d);
  }

  const std::vector<double> knots_;
  const std::vector<std::vector<Eigen::VectorXd>> q_;  // [robot][knot], robot 0 validated
  const std::vector<const Eigen::Isometry3d*> X_WB_;
  std::vector<PosedRobot>& posed_;
  const ValidatorScene::Impl& scene_;
  const double contact_;
  std::vector<Item> items_;
  std::vector<double> shortfall_;  // per item, see kTrustCover
  std::vector<std::vector<double>> closing_, after_;
  std::vector<bool> loose_;  // per item: a self pair's rows are its parts' sums
  std::vector<kinematics::KinematicsState> knot_states_;  // robot 0's, per interval's start
};

// The contact of `touch`, with FCL's penetration depth at that state.
TrajectoryContact ContactOf(const Advancement::Touch& touch, const std::vector<PosedRobot>& posed,
                            const ValidatorScene& scene, const std::vector<std::string>& names) {
  const PosedRobot& me = posed[0];
  const Item& item = *touch.item;
  const std::string prefix = names.empty() ? "" : names[0] + "/";
  TrajectoryContact contact{.time = touch.u, .link = prefix + me.link_name(item.a), .other = ""};
  const fcl::CollisionObjectd* other = nullptr;
  switch (item.kind) {
    case Item::Kind::kScene:
      contact.other = scene.impl().ids[reinterpret_cast<size_t>(touch.obstacle->getUserData())];
      other = touch.obstacle;
      break;
    case Item::Kind::kSelf:
      contact.other = prefix + me.link_name(item.b);
      contact.self = true;
      other = me.part(item.b);
      break;
    case Item::Kind::kRobot:
      contact.other = names[item.robot] + "/" + posed[item.robot].link_name(item.b);
      contact.other_robot = names[item.robot];
      other = posed[item.robot].part(item.b);
      break;
  }
  contact.depth_m = DeepestPenetration(me.part(item.a), other);
  return contact;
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
    std::vector<PosedRobot> posed;
    posed.emplace_back(robot);
    std::vector<double> knots(waypoints.size());
    for (size_t t = 0; t < knots.size(); ++t) knots[t] = static_cast<double>(t);
    Advancement advancement(std::move(knots), {waypoints}, {nullptr}, &posed, scene, options);
    if (auto touch = advancement.Run(&result.states_checked)) {
      result.collision_free = false;
      result.first_contact = ContactOf(*touch, posed, scene, {});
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

  // The validated robot first.
  std::vector<int> order = {moving};
  for (int r = 0; r < static_cast<int>(robots.size()); ++r) {
    if (r != moving) order.push_back(r);
  }
  try {
    std::vector<PosedRobot> posed;
    std::vector<std::vector<Eigen::VectorXd>> q;
    std::vector<const Eigen::Isometry3d*> X_WB;
    std::vector<std::string> names;
    posed.reserve(order.size());
    for (int r : order) {
      posed.emplace_back(*robots[r].robot);
      auto& path = q.emplace_back();
      for (double t : breakpoints) path.push_back(robots[r].motion->At(t));
      X_WB.push_back(&robots[r].X_WB);
      names.push_back(robots[r].name);
    }
    Advancement advancement(std::move(breakpoints), std::move(q), std::move(X_WB), &posed, scene,
                            options);
    if (auto touch = advancement.Run(&result.states_checked)) {
      result.collision_free = false;
      result.first_contact = ContactOf(*touch, posed, scene, names);
    }
  } catch (const std::exception& e) {
    return absl::InternalError(fmt::format("validation in time: FCL: {}", e.what()));
  }
  return result;
}

}  // namespace trajopt::collision
