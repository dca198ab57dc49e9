#pragma once
// The independent validator: decides whether a trajectory is really
// collision-free, on the ORIGINAL geometry (link meshes as their triangles,
// primitives as primitives) with FCL, sharing no narrowphase code with the
// optimizer's Bullet checker. The benchmark and the service report its
// answer as `collision_free`.
//
// Each segment is interpolated linearly in joint space so that no DOF moves
// more than max_step between checked states; each state is checked for
// robot-world contact (every link, moving or not) and robot-self contact
// (pairs the SRDF disables, and adjacent links, skipped). Joint limits are
// checked at the waypoints (the interpolated states lie between them).
//
// Limitation: FCL detects mesh-mesh contact through triangle intersection,
// so a link mesh entirely inside a mesh obstacle is not found; primitive
// obstacles (every MotionBenchMaker scene) are solid.

#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "engine/collision/scene.h"
#include "engine/common/status.h"
#include "engine/kinematics/robot_model.h"

namespace trajopt::collision {

struct ValidationOptions {
  // Largest change of any DOF (rad or m) between consecutive checked states.
  double max_step = 0.005;
  // A waypoint within this of a joint limit counts as inside it.
  double joint_limit_tolerance = 1e-6;
  bool check_self_collision = true;
};

// The first contact along the trajectory.
struct TrajectoryContact {
  double time = 0;     // waypoint index + fraction of the segment to the next one
  std::string link;    // robot link
  std::string other;   // obstacle id, or the other link's name
  bool self = false;   // `other` is a link
  double depth_m = 0;  // FCL's penetration depth at that state (0 when it gives none)
};

struct JointLimitViolation {
  int waypoint = 0;
  std::string joint;
  double value = 0;
  double lower = 0;
  double upper = 0;
};

struct ValidationResult {
  bool collision_free = true;
  bool within_limits = true;
  std::optional<TrajectoryContact> first_contact;
  std::optional<JointLimitViolation> first_limit_violation;
  int states_checked = 0;  // configurations checked for contact
};

// The robot's FCL geometry (BVHs of the link meshes), built once per robot
// and shared by every thread: validation is const and thread-safe.
class ValidatorRobot {
 public:
  // Fails (naming the link) on degenerate or malformed link geometry.
  static StatusOr<std::shared_ptr<const ValidatorRobot>> Build(
      std::shared_ptr<const kinematics::RobotModel> model);
  ~ValidatorRobot();

  const kinematics::RobotModel& model() const { return *model_; }

  struct Impl;
  const Impl& impl() const { return *impl_; }

 private:
  ValidatorRobot() = default;
  std::shared_ptr<const kinematics::RobotModel> model_;
  std::unique_ptr<const Impl> impl_;
};

// A scene's obstacles as FCL geometry in FCL's dynamic AABB tree, built once
// per scene: the BVH of a 45,000-triangle mesh takes about 85 ms to build.
// Validation only reads it, so threads share one.
class ValidatorScene {
 public:
  // Fails, naming the object, on an invalid scene (see ValidateScene).
  static StatusOr<std::shared_ptr<const ValidatorScene>> Build(const Scene& scene);
  ~ValidatorScene();

  struct Impl;
  const Impl& impl() const { return *impl_; }

 private:
  ValidatorScene() = default;
  std::unique_ptr<const Impl> impl_;
};

// Validates a trajectory of full configurations (each model.num_dofs() long)
// in `scene`. Bad input (wrong sizes, non-finite values, a non-positive
// max_step) is an error status; a colliding or out-of-limits trajectory is
// an OK result saying so. Stops at the first contact.
StatusOr<ValidationResult> ValidateTrajectory(const ValidatorRobot& robot,
                                              const ValidatorScene& scene,
                                              const std::vector<Eigen::VectorXd>& waypoints,
                                              const ValidationOptions& options = {});

// The same with waypoint t in row t.
StatusOr<ValidationResult> ValidateTrajectory(const ValidatorRobot& robot,
                                              const ValidatorScene& scene,
                                              const Eigen::MatrixXd& waypoints,
                                              const ValidationOptions& options = {});

// Convenience for a single validation: builds the ValidatorScene of `scene`
// (whose errors it returns) and validates against it.
StatusOr<ValidationResult> ValidateTrajectory(const ValidatorRobot& robot, const Scene& scene,
                                              const std::vector<Eigen::VectorXd>& waypoints,
                                              const ValidationOptions& options = {});

}  // namespace trajopt::collision
