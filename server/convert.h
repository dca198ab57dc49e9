#pragma once
// Wire (trajopt.v1) <-> engine translation. Every check of a wire value that
// the engine cannot name itself (field paths, joint names, non-finite
// numbers) happens here, so errors name the request field at fault.

#include <memory>
#include <string>
#include <string_view>

#include <Eigen/Geometry>

#include "engine/collision/robot_geometry.h"
#include "engine/collision/scene.h"
#include "engine/common/joint_timeline.h"
#include "engine/common/status.h"
#include "engine/kinematics/robot_model.h"
#include "engine/planning/cell.h"
#include "engine/planning/planner.h"
#include "engine/sco/optimizer.h"
#include "trajopt/v1/trajopt.pb.h"

namespace trajopt::server {

// X_AB from the wire; a zero quaternion is the identity, others are
// normalized. NON_FINITE_VALUE when an entry is NaN or infinite.
StatusOr<Eigen::Isometry3d> FromProto(const v1::Pose& pose, std::string_view field);

// One scene object posed by X_WF (the scene frame in the world).
StatusOr<collision::SceneObject> FromProto(const v1::SceneObject& object,
                                           const Eigen::Isometry3d& X_WF, std::string_view field);

// A scene's objects posed by X_WF, checked as a whole (collision::ValidateScene:
// duplicate ids and the like); `field` prefixes error fields ("scene.").
StatusOr<collision::Scene> SceneFromProto(
    const google::protobuf::RepeatedPtrField<v1::SceneObject>& objects,
    const Eigen::Isometry3d& X_WF, std::string_view field);

// The planning problem without the scene: what only the wire form can get
// wrong, such as joint names checked against `model` (UNKNOWN_GROUP,
// UNKNOWN_JOINT, MISSING_JOINT, DUPLICATE_JOINT, JOINT_COUNT_MISMATCH) and
// numbers for finiteness (NON_FINITE_VALUE). Everything else about the
// request is planning::ValidatePlanRequest's to check. An original-format
// TrajOpt JSON problem goes through engine/io.
// `max_acceleration` is the robot's, per model DOF (NaN: none), for the
// joints the request's timing does not name. With `configuration` (the
// robot's, per model DOF) the start and the joints outside the group are
// where it has them, and the request's start and fixed_joints are not read.
StatusOr<planning::PlanRequest> FromProto(const v1::PlanRequest& request,
                                          const kinematics::RobotModel& model,
                                          const Eigen::VectorXd& max_acceleration,
                                          const Eigen::VectorXd* configuration = nullptr);

// The wire name of an engine PlanRequest field path (FieldOf of an engine
// error: "goal.positions" -> "goal.joint.state.positions").
std::string WireField(const std::string& field, const v1::PlanRequest& request);
// The same for a planning::CellTask field path: robot, start_time and
// end_by as they are, the plan's fields under "plan.".
std::string WireField(const std::string& field, const v1::PlanInCellRequest& request);

// ------------------------------------------------------------------- cells
// Joint values by name go onto a full configuration: a joint not named keeps
// the value it had (UNKNOWN_JOINT, DUPLICATE_JOINT, JOINT_COUNT_MISMATCH,
// NON_FINITE_VALUE otherwise).

// Every DOF of `model` by name, with its value in `q`.
void ToProto(const kinematics::RobotModel& model, const Eigen::VectorXd& q, v1::JointState* out);

// A cell robot placed as `robot` says, `geometry` being that of its
// robot_id: its start is the model's default configuration (zero clamped
// into the limits) with the joints it names. The name is Cell::Create's to
// check.
StatusOr<planning::CellRobot> FromProto(const v1::CellRobot& robot,
                                        std::shared_ptr<const collision::RobotGeometry> geometry,
                                        std::string_view field);

// A motion of `robot` in absolute time (start_time + time_from_start), the
// joints it does not name where `current` (the robot's timeline) has them at
// start_time. Beyond the Durations (INVALID_DURATION) and joint names, the
// first point must be at 0 (FIRST_TIME_NOT_ZERO) and the rest strictly later
// (TIMES_NOT_INCREASING, EMPTY_TRAJECTORY: JointTimeline's). Limits and
// collisions are Cell::CheckCommit's.
StatusOr<JointTimeline> FromProto(const v1::TimedMotion& motion, const planning::CellRobot& robot,
                                  const JointTimeline& current, std::string_view field);
// The wire form of a committed motion: every DOF by name, times relative to
// its start.
void ToProto(const JointTimeline& motion, const planning::CellRobot& robot, v1::TimedMotion* out);

// The CommitMotionRequest field of a CellStore::Commit error: the motion's
// points where Cell::CheckCommit names the motion (START_MISMATCH,
// OUTSIDE_JOINT_LIMITS, VELOCITY_LIMIT_EXCEEDED), its start_time for
// MOTION_IN_PROGRESS; other errors keep theirs (none for a COLLISION).
std::string CommitWireField(const Status& status);

// A PlanInCell request as a task of robot r of `cell`: `plan` read as for
// Plan, starting where the robot is at start_time. plan.robot_id, the scene,
// plan.start and plan.fixed_joints come from the cell and must be unset
// (FIELD_SET_BY_CELL). Errors name PlanInCellRequest fields; the task itself
// is planning::ValidatePlanRequest's and PlanCellTask's to check.
StatusOr<planning::CellTask> FromProto(const v1::PlanInCellRequest& request,
                                       const planning::Cell& cell, int r);

v1::Termination ToProto(sco::Termination termination);
void ToProto(const sco::IterationSummary& summary, v1::IterationProgress* progress);
void ToProto(const planning::PlanResult& result, v1::PlanResult* out);

// What GetRobot reports about a loaded model (id and sizes are the caller's).
void Describe(const kinematics::RobotModel& model, v1::Robot* robot);

}  // namespace trajopt::server
