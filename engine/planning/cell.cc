#include "engine/planning/cell.h"

#include <algorithm>
#include <cmath>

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
  std::vector<collision::PlacedRobot> placed;
  for (int o = 0; o < static_cast<int>(robots().size()); ++o) {
    const CellRobot& robot = robots()[o];
    placed.push_back(
        {robot.name, robot.geometry->validator.get(), robot.X_WB, o == r ? &mine : &timelines_[o]});
  }
  return collision::ValidateInTime(placed, r, validator_scene(), begin_s,
                                   std::max({begin_s, mine.end_s(), horizon_s()}));
}

Status Cell::CheckCommit(int r, const JointTimeline& motion) const {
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
  TRAJOPT_ASSIGN_OR_RETURN(
      collision::ValidationResult v,
      ValidateTimeline(r, timelines_[r].Then(motion.begin_s(), motion), motion.begin_s()));
  if (!v.collision_free) {
    return FailedPrecondition("COLLISION", "the motion collides: " + Describe(*v.first_contact));
  }
  return absl::OkStatus();
}

std::shared_ptr<const Cell> Cell::WithMotion(int r, const JointTimeline& motion) const {
  auto next = std::make_shared<Cell>(*this);
  next->timelines_[r] = timelines_[r].Then(motion.begin_s(), motion);
  return next;
}

StatusOr<CellTaskResult> PlanCellTask(const Cell& cell, const CellTask& task,
                                      const ProgressCallback& progress) {
  const std::optional<int> found = cell.FindRobot(task.robot);
  if (!found) {
    return InvalidField("robot", "UNKNOWN_ROBOT",
                        fmt::format("the cell has no robot '{}'", task.robot));
  }
  const int r = *found;
  if (!(std::isfinite(task.start_time_s) && task.start_time_s >= 0)) {
    return InvalidField("start_time", "INVALID_START_TIME",
                        fmt::format("= {} s; must be finite and >= 0", task.start_time_s));
  }
  if (task.end_by_s && !(*task.end_by_s > task.start_time_s && std::isfinite(*task.end_by_s))) {
    return InvalidField("end_by", "INVALID_END_TIME",
                        fmt::format("= {} s; must be finite and after the start time {} s",
                                    *task.end_by_s, task.start_time_s));
  }
  const CellRobot& me = cell.robots()[r];
  const kinematics::RobotModel& model = *me.geometry->model;
  if (task.start_time_s < cell.timeline(r).end_s()) {
    return FailedPrecondition(
        "MOTION_IN_PROGRESS",
        fmt::format("robot '{}' moves until {} s; a task at {} s would overlap it", me.name,
                    cell.timeline(r).end_s(), task.start_time_s));
  }
  const Eigen::VectorXd q0 = cell.timeline(r).At(task.start_time_s);
  PlanRequest request = task.request;
  const kinematics::Group* group = model.FindGroup(request.group);
  if (group != nullptr) {
    request.fixed_positions = q0;
    request.start.resize(static_cast<int>(group->dofs.size()));
    for (size_t k = 0; k < group->dofs.size(); ++k) request.start(k) = q0(group->dofs[k]);
  }
  auto moving = std::make_shared<MovingObstacles>();
  moving->name = me.name;
  moving->start_time_s = task.start_time_s;
  for (int o = 0; o < static_cast<int>(cell.robots().size()); ++o) {
    if (o == r) continue;
    const CellRobot& other = cell.robots()[o];
    moving->robots.push_back(
        {other.name, other.geometry, me.X_WB.inverse() * other.X_WB, cell.timeline(o)});
  }
  moving->rest_until_s = std::max(task.start_time_s, cell.horizon_s());
  // The schedule is chosen below; the rest of the request is checked first.
  TRAJOPT_RETURN_IF_ERROR(ValidatePlanRequest(model, request));
  request.moving = moving;

  CellTaskResult out;
  out.start_time_s = task.start_time_s;
  // The shortest duration: the straight line at the velocity limits, and for
  // a fixed goal no arrival while another robot will still pass through it.
  double min_duration = 0;
  const Planner planner(me.geometry);
  if (const auto* goal = std::get_if<JointGoal>(&request.goal)) {
    const Eigen::VectorXd v_max = VelocityLimits(model) * request.timing.velocity_scaling;
    Eigen::VectorXd q_goal = q0;
    for (size_t k = 0; k < group->dofs.size(); ++k) {
      const int d = group->dofs[k];
      q_goal(d) = goal->positions(k);
      min_duration = std::max(min_duration, std::abs(goal->positions(k) - q0(d)) / v_max(d));
    }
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
  // From quick (less in the others' way) to slow (room to wait and detour).
  std::vector<double> durations;
  const double budget = task.end_by_s ? *task.end_by_s - task.start_time_s : 1e9;
  for (double d : {std::max(1.5 * min_duration, min_duration + 0.5), 2 * min_duration + 1.5,
                   3 * min_duration + 3}) {
    d = std::min(d, budget);
    if (d >= min_duration && (durations.empty() || d > durations.back())) durations.push_back(d);
  }
  if (durations.empty()) {
    out.plan.message =
        fmt::format("the task needs at least {:.3f} s; it has {:.3f} s", min_duration, budget);
    return out;
  }
  for (double duration : durations) {
    moving->step_s = duration / (request.num_steps - 1);
    TRAJOPT_ASSIGN_OR_RETURN(out.plan, planner.Plan(cell.scene_for(r), request, progress));
    if (out.plan.success || out.plan.termination == sco::Termination::kCancelled ||
        out.plan.termination == sco::Termination::kTimeLimit) {
      break;
    }
  }
  if (!out.plan.success) return out;
  std::vector<double> times;
  std::vector<Eigen::VectorXd> positions;
  const TimedPoints& timed = out.plan.timed;
  for (size_t i = 0; i < timed.time_from_start_s.size(); ++i) {
    times.push_back(task.start_time_s + timed.time_from_start_s[i]);
    Eigen::VectorXd q = q0;
    for (size_t k = 0; k < group->dofs.size(); ++k) q(group->dofs[k]) = timed.positions(i, k);
    positions.push_back(std::move(q));
  }
  TRAJOPT_ASSIGN_OR_RETURN(out.motion,
                           JointTimeline::Create(std::move(times), std::move(positions)));
  return out;
}

}  // namespace trajopt::planning
