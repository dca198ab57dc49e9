#pragma once
// A multi-robot workcell: robots at base poses in one static scene, each
// with the motions committed for it over time, and the planning of one
// robot's task among the others' motions (prioritized planning: what is
// committed is an obstacle that moves in time, resting robots are static
// ones, and later plans must avoid both).
//
// A Cell is immutable: committing a motion makes a new Cell that shares the
// robots and the prepared scenes with the old one, so a plan keeps reading
// the revision it started from while commits go on.

#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <Eigen/Geometry>

#include "engine/collision/robot_geometry.h"
#include "engine/collision/scene.h"
#include "engine/collision/validator.h"
#include "engine/common/joint_timeline.h"
#include "engine/common/status.h"
#include "engine/planning/planner.h"

namespace trajopt::planning {

struct CellRobot {
  std::string name;  // unique in the cell, non-empty, no '/'
  std::shared_ptr<const collision::RobotGeometry> geometry;
  Eigen::Isometry3d X_WB = Eigen::Isometry3d::Identity();  // its root in the scene frame
  Eigen::VectorXd start;                                   // full configuration, within the limits
};

class Cell {
 public:
  // Errors (INVALID_ARGUMENT, naming the robot): EMPTY_CELL, INVALID_ROBOT_NAME,
  // DUPLICATE_ROBOT_NAME, JOINT_COUNT_MISMATCH, NON_FINITE_VALUE,
  // OUTSIDE_JOINT_LIMITS, the scene's errors; START_IN_COLLISION when a start
  // touches the scene, itself or another robot's start.
  static StatusOr<std::shared_ptr<const Cell>> Create(std::vector<CellRobot> robots,
                                                      const collision::Scene& scene);

  const std::vector<CellRobot>& robots() const { return shared_->robots; }
  std::optional<int> FindRobot(std::string_view name) const;
  // Robot r over time: resting at its start, then along its committed motions.
  const JointTimeline& timeline(int r) const { return timelines_[r]; }
  // When the last committed motion of any robot ends (0: none).
  double horizon_s() const;

  // Checks `motion` (absolute times, full configurations) as a commit for
  // robot r: it begins no earlier than the robot's committed motion ends
  // (MOTION_IN_PROGRESS), where the robot is then (START_MISMATCH, 1e-3),
  // keeps the joint and velocity limits (OUTSIDE_JOINT_LIMITS,
  // VELOCITY_LIMIT_EXCEEDED), and touches neither the scene, nor itself, nor
  // another robot at any time until every motion has ended, its rest at the
  // end included (COLLISION: FAILED_PRECONDITION naming the contact). The
  // independent validator decides.
  Status CheckCommit(int r, const JointTimeline& motion) const;
  // The same for motions of several robots that move at once (a coordinated
  // plan): each robot checked against the others where their new motions
  // have them.
  Status CheckCommits(const std::vector<std::pair<int, JointTimeline>>& motions) const;
  // Validates robot r moving along `timeline` (in place of its own) from
  // begin_s until every motion of the cell has ended, against the scene,
  // itself and the other robots where their timelines have them.
  StatusOr<collision::ValidationResult> ValidateTimeline(int r, const JointTimeline& timeline,
                                                         double begin_s) const;
  // This cell with `motion` committed for robot r (after CheckCommit).
  std::shared_ptr<const Cell> WithMotion(int r, const JointTimeline& motion) const;

  // The static scene in robot r's frame, prepared for planning.
  const PreparedScene& scene_for(int r) const { return *shared_->prepared[r]; }
  // The static scene in the cell frame, prepared for planning.
  const PreparedScene& scene() const { return *shared_->world; }
  const collision::ValidatorScene& validator_scene() const { return *shared_->validator; }

 private:
  struct Shared {
    std::vector<CellRobot> robots;
    std::vector<std::shared_ptr<const PreparedScene>> prepared;  // per robot, in its frame
    std::shared_ptr<const PreparedScene> world;                  // in the cell frame
    std::shared_ptr<const collision::ValidatorScene> validator;  // in the scene frame
  };
  // Checks one motion alone (sizes, start, limits, velocity; not collision).
  Status CheckMotion(int r, const JointTimeline& motion) const;
  // Robot r along timelines[r] against the scene, itself and the others
  // along theirs, from begin_s until every timeline has ended.
  StatusOr<collision::ValidationResult> Validate(const std::vector<JointTimeline>& timelines, int r,
                                                 double begin_s) const;

  std::shared_ptr<const Shared> shared_;
  std::vector<JointTimeline> timelines_;
};

// One robot's task in a cell. `request` gives the group, the goal and the
// options; its start and fixed_positions are taken from where the robot is
// at start_time_s, and its `moving` from the cell.
struct CellTask {
  std::string robot;
  PlanRequest request;
  double start_time_s = 0;
  // The motion must end by then (the robot's next task), if given.
  std::optional<double> end_by_s;
};

struct CellTaskResult {
  // The plan; its timed points are relative to start_time_s.
  PlanResult plan;
  double start_time_s = 0;
  // The motion in absolute time, full configurations: what committing the
  // plan adds to the cell. Empty positions when the plan did not succeed.
  std::optional<JointTimeline> motion;
};

// Several robots of a cell planned as one problem, all moving at once from
// start_time_s (hand-overs, tight spaces), each to a joint goal, among the
// other robots' committed motions; they are one robot to the optimizer
// (kinematics::RobotModel::Compose), so every pair of their links is kept
// apart at every step.
struct CoordinatedTask {
  struct Member {
    std::string robot;
    std::string group;
    Eigen::VectorXd goal;  // one value per group DOF
  };
  std::vector<Member> members;  // at least two, distinct robots
  double start_time_s = 0;
  std::optional<double> end_by_s;
  // Costs, collision options, num_steps, sco...; group, start, goal and
  // moving are the task's.
  PlanRequest options;
};

struct CoordinatedResult {
  PlanResult plan;  // joint names "<robot>/<joint>"; timed points relative to start_time_s
  double start_time_s = 0;
  // Per member robot (cell index), its motion in absolute time: what
  // committing the plan adds (Cell::CheckCommits). Empty unless it succeeded.
  std::vector<std::pair<int, JointTimeline>> motions;
};

StatusOr<CoordinatedResult> PlanCoordinated(const Cell& cell, const CoordinatedTask& task,
                                            const ProgressCallback& progress = {});

// Plans `task` among the others' committed motions. The motion is planned on
// a schedule (PlanRequest::moving) whose duration is tried from short to
// long within the task's time: long enough at least to reach the goal within
// the velocity limits, and to arrive only once no other robot will pass
// through the goal later. Bad input is an error; a plan that fails is an OK
// result saying so.
StatusOr<CellTaskResult> PlanCellTask(const Cell& cell, const CellTask& task,
                                      const ProgressCallback& progress = {});

}  // namespace trajopt::planning
