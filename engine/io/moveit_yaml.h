#pragma once
// MoveIt problem files as MotionBenchMaker writes them: a PlanningScene YAML
// (the obstacles) and a MotionPlanRequest YAML (group, start state and a
// joint-space goal).
//
// Errors are InvalidArgument with reason MOVEIT_YAML_PARSE_ERROR (not YAML)
// or MOVEIT_YAML_INVALID_FIELD and name the file and the YAML path, e.g.
//   "scene0001.yaml: world.collision_objects[3].primitives[0].dimensions:
//    expected 3 numbers"

#include <map>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include <Eigen/Geometry>

#include "engine/collision/scene.h"
#include "engine/common/status.h"
#include "engine/kinematics/robot_model.h"
#include "engine/planning/planner.h"

namespace trajopt::io {

// PlanningScene -> Scene. Each entry of world.collision_objects[] becomes one
// SceneObject per primitive (box: full side lengths [x, y, z]; cylinder:
// [height, radius]; sphere: [radius]) and per mesh (shape_msgs/Mesh:
// vertices[] {x, y, z}, triangles[] {vertex_indices}), posed by the object's
// `pose` (identity when absent) times primitive_poses[k] / mesh_poses[k]
// (position [x, y, z], orientation [x, y, z, w]). Ids: "<id>" for an object
// with a single shape, else "<id>/<k>" (primitives first, then meshes).
//
// Robot-side fields (robot_state, allowed_collision_matrix, ...) are skipped:
// the request carries the start state and the SRDF the collision matrix.
// Fields that would change the obstacles and are not supported (octomaps,
// planes, cones, object headers naming another frame) are rejected by name.
// `source` names the document in errors (usually the file name).
StatusOr<collision::Scene> ParsePlanningSceneYaml(std::string_view yaml, std::string_view source);
StatusOr<collision::Scene> LoadPlanningSceneYaml(const std::string& path);

// The parts of a MotionPlanRequest a joint-space plan needs.
struct MotionPlanRequest {
  std::string group_name;
  // start_state.joint_state name[] / position[], in file order.
  std::vector<std::pair<std::string, double>> start;
  // start_state.multi_dof_joint_state joint_names[] / transforms[]
  // ({translation: [x, y, z], rotation: [x, y, z, w]}): the pose of each
  // virtual joint's child in its parent frame.
  std::vector<std::pair<std::string, Eigen::Isometry3d>> start_multi_dof = {};
  // goal_constraints[0].joint_constraints[] joint_name -> position.
  std::map<std::string, double> goal;
  // workspace_parameters min_corner / max_corner ([x, y, z]); absent when
  // not given or of no volume (all zero, MoveIt's default message).
  std::optional<Eigen::AlignedBox3d> workspace = {};
  // max_velocity_scaling_factor, max_acceleration_scaling_factor; 0 or
  // absent means 1, as in MoveIt.
  double velocity_scaling = 1.0;
  double acceleration_scaling = 1.0;
};

// A robot's acceleration limits from MoveIt's joint_limits.yaml
// (joint_limits: NAME: {has_acceleration_limits: true, max_acceleration: A}),
// one per model DOF in rad/s^2 (m/s^2), NaN where none is given. Joints the
// model has but does not move (fixed, mimic) are passed over; a joint the
// model does not have, a limit that is not positive, or an unknown key is
// MOVEIT_YAML_INVALID_FIELD. The other limits (velocity, position, jerk,
// effort) are read past: the URDF's velocities time the motion.
StatusOr<Eigen::VectorXd> ParseJointLimitsYaml(std::string_view yaml,
                                               const kinematics::RobotModel& model,
                                               std::string_view source);

// Rejects path/trajectory constraints and pose (position/orientation)
// goals by field name; tolerances and planner settings (planner_id,
// allowed_planning_time, ...) are read past, as they configure MoveIt's
// planners, not the problem.
StatusOr<MotionPlanRequest> ParseMotionPlanRequestYaml(std::string_view yaml,
                                                       std::string_view source);
StatusOr<MotionPlanRequest> LoadMotionPlanRequestYaml(const std::string& path);

// Maps `request` onto `model`: start and goal in the group's DOF order (every
// group joint must appear in both; a base's variables may come from the
// start's multi_dof_joint_state, see kinematics::BaseJoint for their names);
// a multi-DOF joint that is not an SRDF virtual joint of the model, a pose a
// planar base cannot take, or a pose other than the identity for a virtual
// joint without a base (the robot stands at the world origin) is rejected; start values of model DOFs outside the
// group become `fixed_positions` (others at the model default); joints the
// model does not move (the Panda's fixed fingers) are ignored. A goal for a
// DOF outside the group is rejected unless it equals the held value. The
// other PlanRequest fields keep their defaults.
StatusOr<planning::PlanRequest> ToPlanRequest(const MotionPlanRequest& request,
                                              const kinematics::RobotModel& model,
                                              std::string_view source);

}  // namespace trajopt::io
