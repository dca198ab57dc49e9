#include "engine/planning/cell.h"

#include <algorithm>
#include <cmath>
#include <optional>

#include <fmt/format.h>

namespace trajopt::planning {
namespace {

// Start agreement of a committed motion (rad, or m), as the cell format's.
constexpr double kStartTolerance = 1e-3;
// Joint limits of a committed motion are kept to this, as the cell format's.
constexpr double kLimitTolerance = 1e-9;
// A goal still crossed by another robot at time t is tried again for an
// arrival this much later, at most kMaxArrivalProbes times.
constexpr double kArrivalProbeStep_s = 0.1;
constexpr int kMaxArrivalProbes = 200;

Status BadRobot(int r, const std::string& name, std::string_view reason,
                const std::string& message) {
  return InvalidField(fmt::format("robots[{}]", r), reason,
                      fmt::format("cell robot '{}': {}", name, message));
}

// The velocity limit of each DOF (the default where the URDF gives none).
Eigen::VectorXd VelocityLimits(const kinematics::RobotModel& model) {
  Eigen::VectorXd v = model.velocity_limits();
  for (int d = 0; d < v.size(); ++d) {
    if (!std::isfinite(v(d))) v(d) = kDefaultMaxVelocity;
  }
  return v;
}

// The validator names the links of a cell's robots "robot/link".
std::string Describe(const collision::TrajectoryContact& c) {
  return fmt::format("'{}' touches '{}' at t = {:.3f} s", c.link, c.other, c.time);
}

}  // namespace

StatusOr<std::shared_ptr<const Cell>> Cell::Create(std::vector<CellRobot> robots,
                                                   const collision::Scene& scene) {
  if (robots.empty()) return InvalidField("robots", "EMPTY_CELL", "a cell needs a robot");
  auto shared = std::make_shared<Shared>();
  for (int r = 0; r < static_cast<int>(robots.size()); ++r) {
    const CellRobot& robot = robots[r];
    if (robot.name.empty() || robot.name.find('/') != std::string::npos ||
        robot.name.size() > collision::kMaxIdBytes) {
      return BadRobot(r, robot.name, "INVALID_ROBOT_NAME",
                      "a name must be non-empty, without '/', and at most 256 bytes");
    }
    for (int o = 0; o < r; ++o) {
      if (robots[o].name == robot.name) {
        return BadRobot(r, robot.name, "DUPLICATE_ROBOT_NAME", "two robots have this name");
      }
    }
    const kinematics::RobotModel& model = *robot.geometry->model;
    if (robot.start.size() != model.num_dofs()) {
      return BadRobot(r, robot.name, "JOINT_COUNT_MISMATCH",
                      fmt::format("start has {} values; the robot has {} DOFs", robot.start.size(),
                                  model.num_dofs()));
    }
    if (!robot.start.allFinite() || !robot.X_WB.matrix().allFinite()) {
      return BadRobot(r, robot.name, "NON_FINITE_VALUE", "a non-finite start or base pose");
    }
    for (int d = 0; d < model.num_dofs(); ++d) {
      const double q = robot.start(d);
      if (q < model.lower_limits()(d) - kLimitTolerance ||
          q > model.upper_limits()(d) + kLimitTolerance) {
        return BadRobot(r, robot.name, "OUTSIDE_JOINT_LIMITS",
                        fmt::format("start joint '{}' = {} is outside [{}, {}]", model.dof_name(d),
                                    q, model.lower_limits()(d), model.upper_limits()(d)));
      }
    }
    // The optimizer plans in the robot's own frame: the scene comes to it.
    collision::Scene local = scene;
    for (collision::SceneObject& object : local.objects) {
      object.X_WO = robot.X_WB.inverse() * object.X_WO;
    }
    TRAJOPT_ASSIGN_OR_RETURN(std::shared_ptr<const PreparedScene> prepared,
                             PreparedScene::Build(local));
    shared->prepared.push_back(std::move(prepared));
  }
  TRAJOPT_ASSIGN_OR_RETURN(shared->validator, collision::ValidatorScene::Build(scene));
  TRAJOPT_ASSIGN_OR_RETURN(shared->world, PreparedScene::Build(scene));
  shared->robots = std::move(robots);

  std::shared_ptr<Cell> cell(new Cell());
  cell->shared_ = std::move(shared);
  for (const CellRobot& robot : cell->robots()) {
    cell->timelines_.push_back(JointTimeline::Resting(robot.start));
  }
  for (int r = 0; r < static_cast<int>(cell->robots().size()); ++r) {
    TRAJOPT_ASSIGN_OR_RETURN(collision::ValidationResult v,
                             cell->ValidateTimeline(r, cell->timelines_[r], 0.0));
    if (!v.collision_free) {
      return BadRobot(r, cell->robots()[r].name, "START_IN_COLLISION",
                      "at its start, " + Describe(*v.first_contact));
    }
  }
  return std::shared_ptr<const Cell>(std::move(cell));
}

std::optional<int> Cell::FindRobot(std::string_view name) const {
  for (int r = 0; r < static_cast<int>(robots().size()); ++r) {
    if (robots()[r].name == name) return r;
  }
  return std::nullopt;
}

double Cell::horizon_s() const {
  double end = 0;
  for (const JointTimeline& t : timelines_) end = std::max(end, t.end_s());
  return end;
}

StatusOr<collision::ValidationResult> Cell::ValidateTimeline(int r, const JointTimeline& mine,
                                                             double begin_s) const {
  std::vector<JointTimeline> timelines = timelines_;
  timelines[r] = mine;
  return Validate(timelines, r, begin_s);
}

StatusOr<collision::ValidationResult> Cell::Validate(const std::vector<JointTimeline>& timelines,
                                                     int r, double begin_s) const {
  std::vector<collision::PlacedRobot> placed;
  double end_s = begin_s;
  for (int o = 0; o < static_cast<int>(robots().size()); ++o) {
    const CellRobot& robot = robots()[o];
    placed.push_back({robot.name, robot.geometry->validator.get(), robot.X_WB, &timelines[o]});
    end_s = std::max(end_s, timelines[o].end_s());
  }
  return collision::ValidateInTime(placed, r, validator_scene(), begin_s, end_s);
}

Status Cell::CheckMotion(int r, const JointTimeline& motion) const {
  const CellRobot& robot = robots()[r];
  const kinematics::RobotModel& model = *robot.geometry->model;
  if (motion.num_dofs() != model.num_dofs()) {
    return InvalidField("motion", "JOINT_COUNT_MISMATCH",
                        fmt::format("the motion has {} values per point; robot '{}' has {} DOFs",
                                    motion.num_dofs(), robot.name, model.num_dofs()));
  }
  if (motion.begin_s() < timelines_[r].end_s()) {
    return FailedPrecondition(
        "MOTION_IN_PROGRESS",
        fmt::format("robot '{}' moves until {} s; a motion starting at {} s would overlap it",
                    robot.name, timelines_[r].end_s(), motion.begin_s()));
  }
  const double start_error =
      (motion.positions().front() - timelines_[r].At(motion.begin_s())).cwiseAbs().maxCoeff();
  if (start_error > kStartTolerance) {
    return InvalidField("motion", "START_MISMATCH",
                        fmt::format("robot '{}' is {} rad away from the motion's first point at "
                                    "{} s",
                                    robot.name, start_error, motion.begin_s()));
  }
  const Eigen::VectorXd v_max = VelocityLimits(model);
  const auto& q = motion.positions();
  const auto& t = motion.times_s();
  for (size_t i = 0; i < q.size(); ++i) {
    for (int d = 0; d < model.num_dofs(); ++d) {
      if (q[i](d) < model.lower_limits()(d) - kLimitTolerance ||
          q[i](d) > model.upper_limits()(d) + kLimitTolerance) {
        return InvalidField(
            "motion", "OUTSIDE_JOINT_LIMITS",
            fmt::format("point {}: joint '{}' = {} is outside [{}, {}]", i, model.dof_name(d),
                        q[i](d), model.lower_limits()(d), model.upper_limits()(d)));
      }
      if (i > 0 && std::abs(q[i](d) - q[i - 1](d)) > v_max(d) * (t[i] - t[i - 1]) * (1 + 1e-9)) {
        return InvalidField("motion", "VELOCITY_LIMIT_EXCEEDED",
                            fmt::format("joint '{}' moves {} in {} s before point {}; its limit "
                                        "is {} per s",
                                        model.dof_name(d), std::abs(q[i](d) - q[i - 1](d)),
                                        t[i] - t[i - 1], i, v_max(d)));
      }
    }
  }
  return absl::OkStatus();
}

Status Cell::CheckCommit(int r, const JointTimeline& motion) const {
  return CheckCommits({{r, motion}});
}

Status Cell::CheckCommits(const std::vector<std::pair<int, JointTimeline>>& motions) const {
  std::vector<JointTimeline> timelines = timelines_;
  for (const auto& [r, motion] : motions) {
    TRAJOPT_RETURN_IF_ERROR(CheckMotion(r, motion));
    timelines[r] = timelines_[r].Then(motion.begin_s(), motion);
  }
  for (const auto& [r, motion] : motions) {
    TRAJOPT_ASSIGN_OR_RETURN(collision::ValidationResult v,
                             Validate(timelines, r, motion.begin_s()));
    if (!v.collision_free) {
      return FailedPrecondition("COLLISION", "the motion collides: " + Describe(*v.first_contact));
    }
  }
  return absl::OkStatus();
}

std::shared_ptr<const Cell> Cell::WithMotion(int r, const JointTimeline& motion) const {
  auto next = std::make_shared<Cell>(*this);
  next->timelines_[r] = timelines_[r].Then(motion.begin_s(), motion);
  return next;
}

namespace {

Status CheckTaskTimes(double start_time_s, const std::optional<double>& end_by_s) {
  if (!(std::isfinite(start_time_s) && start_time_s >= 0)) {
    return InvalidField("start_time", "INVALID_START_TIME",
                        fmt::format("= {} s; must be finite and >= 0", start_time_s));
  }
  if (end_by_s && !(*end_by_s > start_time_s && std::isfinite(*end_by_s))) {
    return InvalidField("end_by", "INVALID_END_TIME",
                        fmt::format("= {} s; must be finite and after the start time {} s",
                                    *end_by_s, start_time_s));
  }
  return absl::OkStatus();
}

Status CheckAtRest(const Cell& cell, int r, double start_time_s) {
  if (start_time_s < cell.timeline(r).end_s()) {
    return FailedPrecondition(
        "MOTION_IN_PROGRESS",
        fmt::format("robot '{}' moves until {} s; a task at {} s would overlap it",
                    cell.robots()[r].name, cell.timeline(r).end_s(), start_time_s));
  }
  return absl::OkStatus();
}

// The robots of the cell other than `planned`, moving as committed, seen
// from a planner whose world frame is X_WP in the cell frame.
std::shared_ptr<MovingObstacles> OthersOf(const Cell& cell, const std::vector<int>& planned,
                                          const Eigen::Isometry3d& X_WP, std::string name,
                                          double start_time_s) {
  auto moving = std::make_shared<MovingObstacles>();
  moving->name = std::move(name);
  moving->start_time_s = start_time_s;
  for (int o = 0; o < static_cast<int>(cell.robots().size()); ++o) {
    if (std::find(planned.begin(), planned.end(), o) != planned.end()) continue;
    const CellRobot& other = cell.robots()[o];
    moving->robots.push_back(
        {other.name, other.geometry, X_WP.inverse() * other.X_WB, cell.timeline(o)});
  }
  moving->rest_until_s = std::max(start_time_s, cell.horizon_s());
  return moving;
}

// Plans `request` on schedules of the given durations, from quick (less in
// the others' way) to slow (room to wait and detour), within `budget` s,
// until one succeeds; a message says why when none could be tried.
StatusOr<PlanResult> PlanOnSchedules(const Planner& planner, const PreparedScene& scene,
                                     PlanRequest request, MovingObstacles* moving,
                                     double min_duration, double budget,
                                     const ProgressCallback& progress) {
  std::vector<double> durations;
  for (double d : {std::max(1.5 * min_duration, min_duration + 0.5), 2 * min_duration + 1.5,
                   3 * min_duration + 3}) {
    d = std::min(d, budget);
    if (d >= min_duration && (durations.empty() || d > durations.back())) durations.push_back(d);
  }
  PlanResult plan;
  if (durations.empty()) {
    plan.message =
        fmt::format("the task needs at least {:.3f} s; it has {:.3f} s", min_duration, budget);
    return plan;
  }
  for (double duration : durations) {
    moving->step_s = duration / (request.num_steps - 1);
    TRAJOPT_ASSIGN_OR_RETURN(plan, planner.Plan(scene, request, progress));
    if (plan.success || plan.termination == sco::Termination::kCancelled ||
        plan.termination == sco::Termination::kTimeLimit) {
      break;
    }
  }
  return plan;
}

// The time the straight line from q0 to `goal` (group DOFs `dofs`) takes at
// the velocity limits.
double StraightLineTime(const kinematics::RobotModel& model, const std::vector<int>& dofs,
                        const Eigen::VectorXd& q0, const Eigen::VectorXd& goal,
                        double velocity_scaling) {
  const Eigen::VectorXd v_max = VelocityLimits(model) * velocity_scaling;
  double time = 0;
  for (size_t k = 0; k < dofs.size(); ++k) {
    time = std::max(time, std::abs(goal(static_cast<int>(k)) - q0(dofs[k])) / v_max(dofs[k]));
  }
  return time;
}

// The timed points of `plan` (group DOFs `dofs`) as full configurations
// around q0, in absolute time.
StatusOr<JointTimeline> MotionOf(const PlanResult& plan, const std::vector<int>& dofs,
                                 const Eigen::VectorXd& q0, double start_time_s) {
  std::vector<double> times;
  std::vector<Eigen::VectorXd> positions;
  const TimedPoints& timed = plan.timed;
  for (size_t i = 0; i < timed.time_from_start_s.size(); ++i) {
    times.push_back(start_time_s + timed.time_from_start_s[i]);
    Eigen::VectorXd q = q0;
    for (size_t k = 0; k < dofs.size(); ++k) q(dofs[k]) = timed.positions(i, k);
    positions.push_back(std::move(q));
  }
  return JointTimeline::Create(std::move(times), std::move(positions));
}

}  // namespace

StatusOr<CellTaskResult> PlanCellTask(const Cell& cell, const CellTask& task,
                                      const ProgressCallback& progress) {
  const std::optional<int> found = cell.FindRobot(task.robot);
  if (!found) {
    return InvalidField("robot", "UNKNOWN_ROBOT",
                        fmt::format("the cell has no robot '{}'", task.robot));
  }
  const int r = *found;
  TRAJOPT_RETURN_IF_ERROR(CheckTaskTimes(task.start_time_s, task.end_by_s));
  TRAJOPT_RETURN_IF_ERROR(CheckAtRest(cell, r, task.start_time_s));
  const CellRobot& me = cell.robots()[r];
  const kinematics::RobotModel& model = *me.geometry->model;
  const Eigen::VectorXd q0 = cell.timeline(r).At(task.start_time_s);
  PlanRequest request = task.request;
  const kinematics::Group* group = model.FindGroup(request.group);
  if (group != nullptr) {
    request.fixed_positions = q0;
    request.start.resize(static_cast<int>(group->dofs.size()));
    for (size_t k = 0; k < group->dofs.size(); ++k) request.start(k) = q0(group->dofs[k]);
  }
  // The schedule is chosen below; the rest of the request is checked first.
  TRAJOPT_RETURN_IF_ERROR(ValidatePlanRequest(model, request));
  auto moving = OthersOf(cell, {r}, me.X_WB, me.name, task.start_time_s);
  request.moving = moving;

  CellTaskResult out;
  out.start_time_s = task.start_time_s;
  // The shortest duration: the straight line at the velocity limits, and for
  // a fixed goal no arrival while another robot will still pass through it.
  double min_duration = 0;
  if (const auto* goal = std::get_if<JointGoal>(&request.goal)) {
    min_duration =
        StraightLineTime(model, group->dofs, q0, goal->positions, request.timing.velocity_scaling);
    Eigen::VectorXd q_goal = q0;
    for (size_t k = 0; k < group->dofs.size(); ++k) q_goal(group->dofs[k]) = goal->positions(k);
    double arrival = task.start_time_s + min_duration;
    const JointTimeline parked = JointTimeline::Resting(q_goal);
    for (int probe = 0;; ++probe) {
      TRAJOPT_ASSIGN_OR_RETURN(collision::ValidationResult v,
                               cell.ValidateTimeline(r, parked, arrival));
      if (v.collision_free) break;
      const collision::TrajectoryContact& c = *v.first_contact;
      // The scene, itself, or a robot that will not move away: blocked for good.
      if (c.other_robot.empty() || c.time >= cell.horizon_s() || probe == kMaxArrivalProbes) {
        out.plan.message = "the goal is blocked: " + Describe(c);
        return out;
      }
      arrival = std::max(arrival, c.time) + kArrivalProbeStep_s;
    }
    min_duration = arrival - task.start_time_s;
  }
  const double budget = task.end_by_s ? *task.end_by_s - task.start_time_s : 1e9;
  TRAJOPT_ASSIGN_OR_RETURN(
      out.plan, PlanOnSchedules(Planner(me.geometry), cell.scene_for(r), request, moving.get(),
                                min_duration, budget, progress));
  if (!out.plan.success) return out;
  TRAJOPT_ASSIGN_OR_RETURN(out.motion, MotionOf(out.plan, group->dofs, q0, task.start_time_s));
  return out;
}

StatusOr<CoordinatedResult> PlanCoordinated(const Cell& cell, const CoordinatedTask& task,
                                            const ProgressCallback& progress) {
  if (task.members.size() < 2) {
    return InvalidField("members", "TOO_FEW_MEMBERS",
                        "a coordinated plan needs at least two robots");
  }
  TRAJOPT_RETURN_IF_ERROR(CheckTaskTimes(task.start_time_s, task.end_by_s));
  std::vector<int> robots;
  std::vector<kinematics::RobotModel::Part> parts;
  std::vector<std::string> groups;
  std::string name;
  for (size_t i = 0; i < task.members.size(); ++i) {
    const CoordinatedTask::Member& member = task.members[i];
    const std::string field = fmt::format("members[{}]", i);
    const std::optional<int> r = cell.FindRobot(member.robot);
    if (!r) {
      return InvalidField(field + ".robot", "UNKNOWN_ROBOT",
                          fmt::format("the cell has no robot '{}'", member.robot));
    }
    if (std::find(robots.begin(), robots.end(), *r) != robots.end()) {
      return InvalidField(field + ".robot", "DUPLICATE_MEMBER",
                          fmt::format("robot '{}' is a member twice", member.robot));
    }
    TRAJOPT_RETURN_IF_ERROR(CheckAtRest(cell, *r, task.start_time_s));
    const CellRobot& robot = cell.robots()[*r];
    robots.push_back(*r);
    parts.push_back({robot.name, robot.geometry->model, robot.X_WB});
    groups.push_back(robot.name + "/" + member.group);
    name += (name.empty() ? "" : "+") + robot.name;
  }
  // One robot of them all: every pair of their links is the composite's
  // self-collision, checked by the optimizer and the validator alike.
  TRAJOPT_ASSIGN_OR_RETURN(std::shared_ptr<const kinematics::RobotModel> model,
                           kinematics::RobotModel::Compose(name, parts, "together", groups));
  TRAJOPT_ASSIGN_OR_RETURN(std::shared_ptr<const collision::RobotGeometry> geometry,
                           collision::RobotGeometry::Build(model));
  // Each part's DOFs follow the previous part's.
  Eigen::VectorXd q0(model->num_dofs());
  std::vector<int> offsets;
  for (int offset = 0; int r : robots) {
    offsets.push_back(offset);
    const Eigen::VectorXd q = cell.timeline(r).At(task.start_time_s);
    q0.segment(offset, q.size()) = q;
    offset += static_cast<int>(q.size());
  }
  const kinematics::Group& together = *model->FindGroup("together");
  Eigen::VectorXd goal(static_cast<int>(together.dofs.size()));
  int k = 0;
  for (size_t i = 0; i < task.members.size(); ++i) {
    const kinematics::Group* group = model->FindGroup(groups[i]);
    if (task.members[i].goal.size() != static_cast<int>(group->dofs.size())) {
      return InvalidField(
          fmt::format("members[{}].goal", i), "JOINT_COUNT_MISMATCH",
          fmt::format("has {} values; group '{}' has {} joints", task.members[i].goal.size(),
                      task.members[i].group, group->dofs.size()));
    }
    goal.segment(k, task.members[i].goal.size()) = task.members[i].goal;
    k += static_cast<int>(task.members[i].goal.size());
  }
  PlanRequest request = task.options;
  request.group = "together";
  request.fixed_positions = q0;
  request.start.resize(static_cast<int>(together.dofs.size()));
  for (size_t k = 0; k < together.dofs.size(); ++k) request.start(k) = q0(together.dofs[k]);
  request.goal = JointGoal{goal};
  request.moving.reset();
  TRAJOPT_RETURN_IF_ERROR(ValidatePlanRequest(*model, request));
  auto moving = OthersOf(cell, robots, Eigen::Isometry3d::Identity(), name, task.start_time_s);
  request.moving = moving;

  CoordinatedResult out;
  out.start_time_s = task.start_time_s;
  const double min_duration =
      StraightLineTime(*model, together.dofs, q0, goal, request.timing.velocity_scaling);
  const double budget = task.end_by_s ? *task.end_by_s - task.start_time_s : 1e9;
  TRAJOPT_ASSIGN_OR_RETURN(out.plan, PlanOnSchedules(Planner(geometry), cell.scene(), request,
                                                     moving.get(), min_duration, budget, progress));
  if (!out.plan.success) return out;
  TRAJOPT_ASSIGN_OR_RETURN(JointTimeline all,
                           MotionOf(out.plan, together.dofs, q0, task.start_time_s));
  for (size_t i = 0; i < robots.size(); ++i) {
    const int n = cell.robots()[robots[i]].geometry->model->num_dofs();
    std::vector<Eigen::VectorXd> positions;
    for (const Eigen::VectorXd& q : all.positions()) positions.push_back(q.segment(offsets[i], n));
    TRAJOPT_ASSIGN_OR_RETURN(JointTimeline motion,
                             JointTimeline::Create(all.times_s(), std::move(positions)));
    out.motions.emplace_back(robots[i], std::move(motion));
  }
  return out;
}

}  // namespace trajopt::planning
