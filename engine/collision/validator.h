#pragma once
// The independent validator: decides whether a trajectory is really
// collision-free, on the ORIGINAL geometry (link meshes as their triangles,
// primitives as primitives) with FCL, sharing no narrowphase code with the
// optimizer's Bullet checker. The benchmark and the service report its
// answer as `collision_free`.
//
// Between waypoints the robot moves along the straight joint-space segment,
// and the whole of it is checked, not samples of it, by conservative
// advancement: at a checked state the validator takes a lower bound d on the
// distance between each link and the scene (and between each pair of links
// checked for self contact: the pairs the SRDF disables, and adjacent links,
// are skipped), bounds how far the two can close along the path from there
// (MotionBound, motion_bound.h: for a straight segment, the sum over the
// chain's joints of |dq_j| times the link's largest distance from joint j's
// axis), and checks that pair again only where that bound reaches
// d - contact_distance_m / 2. Bodies closer than contact_distance_m count as
// touching. So a trajectory it accepts keeps every checked pair at least
// contact_distance_m / 2 apart everywhere along it, as far as FCL's distances
// are exact. d is the distance of the link's convex hull (GJK), or of its
// triangles when the hull touches; or, where that is cheaper and gives a
// step at least about half as long, the distance of spheres that contain the
// link (validator_cover.h), which is never more. The FK is the only work
// done for every part at every state: a part is posed, and a pair measured,
// only where its own certificate runs out, and a self pair's motion bound
// is first taken as the sum of its two links' (MotionBound::Pair only for
// the pairs that need it). Joint limits are checked at the waypoints (the
// states between lie between them).
//
// In a cell (ValidateInTime), several robots move along timed motions; one
// of them is checked the same way over time, and also against every link of
// the others where their motions have them, each pair advanced by the sum of
// both robots' motion bounds.
//
// Limitation: FCL measures a mesh by its triangles, so a body entirely
// inside a mesh obstacle (or a link mesh) it never crossed into, at the
// first state, is not found; primitive obstacles (every MotionBenchMaker
// scene) and convex meshes are solid.

#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "engine/collision/scene.h"
#include "engine/common/joint_timeline.h"
#include "engine/common/status.h"
#include "engine/kinematics/robot_model.h"

namespace trajopt::collision {

struct ValidationOptions {
  // Bodies closer than this (m) count as touching. The advancement certifies
  // a pair until the bound on their closing reaches their distance less half
  // of this, so that half covers FCL's distance error (GJK converges to 1e-6)
  // and every step is at least that long.
  double contact_distance_m = 1e-5;
  // A waypoint within this of a joint limit counts as inside it.
  double joint_limit_tolerance = 1e-6;
  bool check_self_collision = true;
};

// The first contact along the trajectory.
struct TrajectoryContact {
  // ValidateTrajectory: waypoint index + fraction of the segment to the next
  // one; ValidateInTime: the time in seconds.
  double time = 0;
  std::string link;   // robot link; ValidateInTime: "robot/link"
  std::string other;  // obstacle id, or the other link's name; ValidateInTime: "robot/link"
  // ValidateInTime: the robot `other` belongs to when it is another robot's
  // link, else empty (an obstacle id may contain '/' too). The initializer
  // lets the other contacts leave it out under -Wmissing-field-initializers.
  std::string other_robot = {};
  bool self = false;   // `other` is a link of the same robot
  double depth_m = 0;  // FCL's penetration depth at that state (0 when it gives none)
};

struct JointLimitViolation {
  // The waypoint (ValidateInTime: the timeline point) whose configuration it
  // is; -1 for ValidateInTime's state at begin_s or end_s between two points.
  int waypoint = 0;
  std::string joint;
  double value = 0;
  double lower = 0;
  double upper = 0;
  double time = 0;  // as TrajectoryContact::time
};

struct ValidationResult {
  bool collision_free = true;
  bool within_limits = true;
  std::optional<TrajectoryContact> first_contact;
  std::optional<JointLimitViolation> first_limit_violation;
  int states_checked = 0;  // configurations at which distances were measured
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

// The distance (m) from the ball of radius_m (> 0) centred at p_W to the
// nearest obstacle of `scene`, measured as the validator measures (mesh
// triangles, solid primitives and convex hulls); negative or 0 when they
// touch, infinity for an empty scene. For callers that advance their own
// curves through a scene (engine/needle); `nearest`, when given, gets the
// obstacle's id.
double BallDistance(const ValidatorScene& scene, const Eigen::Vector3d& p_W, double radius_m,
                    std::string* nearest = nullptr);

// Validates a trajectory of full configurations (each model.num_dofs() long)
// in `scene`. Bad input (wrong sizes, non-finite values, a non-positive
// contact_distance_m) is an error status; a colliding or out-of-limits trajectory is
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

// A robot of a cell, placed in the scene frame, moving along `motion`.
struct PlacedRobot {
  std::string name;  // unique in the cell, non-empty, no '/'; contacts name its links "name/link"
  const ValidatorRobot* robot = nullptr;
  Eigen::Isometry3d X_WB = Eigen::Isometry3d::Identity();  // its root link in the scene frame
  const JointTimeline* motion = nullptr;  // full configurations (robot->model().num_dofs())
};

// Validates robots[moving] over [begin_s, end_s] (seconds): against the
// scene, against itself (as ValidateTrajectory) and against every link of
// every other robot, each placed where its motion has it at the same time.
// The other robots are not checked against the scene or each other.
//
// Between begin_s, end_s and every point of any robot's timeline between
// them, every robot moves linearly in joint space; the advancement checks
// all of [begin_s, end_s] (one state when nobody moves). Joint limits of robots[moving] are checked at its timeline points inside
// the interval and at begin_s and end_s.
//
// Errors (INVALID_ARGUMENT, naming the field): INVALID_OPTION,
// INVALID_ROBOT_INDEX, MISSING_ROBOT, MISSING_MOTION, INVALID_ROBOT_NAME,
// DUPLICATE_NAME, TRAJECTORY_SIZE_MISMATCH, NON_FINITE_VALUE,
// INVALID_TIME_INTERVAL, and ValidatePose's for X_WB. Stops at the first
// contact.
StatusOr<ValidationResult> ValidateInTime(const std::vector<PlacedRobot>& robots, int moving,
                                          const ValidatorScene& scene, double begin_s, double end_s,
                                          const ValidationOptions& options = {});

}  // namespace trajopt::collision
