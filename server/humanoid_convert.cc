#include "server/humanoid_convert.h"

#include <fmt/format.h>
#include <google/protobuf/util/time_util.h>

#include <chrono>
#include <cmath>
#include <limits>
#include <regex>
#include <set>

#include "server/convert.h"

namespace trajopt::server {
namespace {

using google::protobuf::util::TimeUtil;

google::protobuf::Duration ToDuration(std::chrono::duration<double> d) {
  return TimeUtil::NanosecondsToDuration(
      std::chrono::duration_cast<std::chrono::nanoseconds>(d).count());
}

// The walk's shared settings as the PlanRequest whose fields they mirror:
// converted and named as Plan converts and names them. Its goal is the
// start, which the engine puts in place of a goal anyway.
v1::PlanRequest SharedSettings(const v1::PlanWalkRequest& request) {
  v1::PlanRequest plan;
  plan.set_robot_id(request.robot_id());
  plan.set_group(request.group());
  *plan.mutable_start() = request.start();
  *plan.mutable_fixed_joints() = request.fixed_joints();
  *plan.mutable_goal()->mutable_joint()->mutable_state() = request.start();
  plan.set_num_steps(request.num_steps());
  *plan.mutable_costs() = request.costs();
  *plan.mutable_collision() = request.collision();
  *plan.mutable_sco() = request.sco();
  *plan.mutable_timing() = request.timing();
  if (request.has_workspace()) *plan.mutable_workspace() = request.workspace();
  plan.set_init_strategy(v1::INIT_STRATEGY_STATIONARY);
  return plan;
}

Status AboveLimit(const std::string& field, int value) {
  return InvalidField(field, "ABOVE_SERVER_LIMIT",
                      fmt::format("{} has {}; this server takes at most {} per phase", field, value,
                                  kMaxWalkLinksPerPhase));
}

// Unset weights are all ones; their range (NaN included) is the engine's to check.
Eigen::Vector3d Weights(bool has, const v1::Vector3& v) {
  return has ? Eigen::Vector3d(v.x(), v.y(), v.z()) : Eigen::Vector3d::Ones();
}

// nominal_posture over the group's DOFs, NaN where it names none. Without
// names the positions are in the group's order (the engine checks their
// count and finiteness).
StatusOr<Eigen::VectorXd> NominalPosture(const v1::JointState& wire,
                                         const kinematics::RobotModel& model,
                                         const kinematics::Group& group) {
  const int K = static_cast<int>(group.dofs.size());
  if (wire.joint_names().empty()) {
    return Eigen::Map<const Eigen::VectorXd>(wire.positions().data(), wire.positions_size()).eval();
  }
  if (wire.joint_names_size() != wire.positions_size()) {
    return InvalidField("nominal_posture.positions", "JOINT_COUNT_MISMATCH",
                        fmt::format("nominal_posture has {} joint_names and {} positions",
                                    wire.joint_names_size(), wire.positions_size()));
  }
  Eigen::VectorXd posture = Eigen::VectorXd::Constant(K, std::numeric_limits<double>::quiet_NaN());
  std::set<std::string> named;
  for (int i = 0; i < wire.joint_names_size(); ++i) {
    const std::string& name = wire.joint_names(i);
    const std::string field = fmt::format("nominal_posture.joint_names[{}]", i);
    if (!named.insert(name).second) {
      return InvalidField(field, "DUPLICATE_JOINT",
                          fmt::format("{}: joint '{}' is listed twice", field, name));
    }
    int slot = -1;
    for (int k = 0; k < K; ++k) {
      if (model.dof_name(group.dofs[k]) == name) slot = k;
    }
    if (slot < 0) {
      return InvalidField(field, "UNKNOWN_JOINT",
                          fmt::format("{} = '{}' is not a joint of group '{}'", field, name,
                                      group.name));
    }
    if (!std::isfinite(wire.positions(i))) {
      const std::string positions = fmt::format("nominal_posture.positions[{}]", i);
      return InvalidField(positions, "NON_FINITE_VALUE",
                          fmt::format("{} = {}; must be finite", positions, wire.positions(i)));
    }
    posture(slot) = wire.positions(i);
  }
  return posture;
}

// The target of phase `i` an engine error names without its index
// ("phases[i].targets.step"): the first one with which the walk, cut after
// it, fails with that field. -1: none (not expected).
int TargetAtFault(const kinematics::RobotModel& model, const planning::HumanoidRequest& walk,
                  int i, const std::string& field) {
  planning::HumanoidRequest probe = walk;
  const std::vector<planning::PoseTarget>& targets = walk.phases[i].targets;
  for (size_t j = 0; j < targets.size(); ++j) {
    probe.phases[i].targets.assign(targets.begin(), targets.begin() + j + 1);
    if (FieldOf(planning::ValidateHumanoidRequest(model, probe)) == field) {
      return static_cast<int>(j);
    }
  }
  return -1;
}

bool WithinWeights(const Eigen::Vector3d& w) {
  return w.minCoeff() >= 0 && w.maxCoeff() <= planning::kMaxWeight;
}

}  // namespace

StatusOr<planning::HumanoidRequest> FromProto(const v1::PlanWalkRequest& request,
                                              const kinematics::RobotModel& model,
                                              const Eigen::VectorXd& max_acceleration) {
  planning::HumanoidRequest walk;
  TRAJOPT_ASSIGN_OR_RETURN(walk.plan, FromProto(SharedSettings(request), model, max_acceleration));
  for (int i = 0; i < request.phases_size(); ++i) {
    const v1::WalkPhase& wire = request.phases(i);
    const std::string prefix = fmt::format("phases[{}].", i);
    for (const auto& [count, name] :
         {std::pair{wire.support_links_size(), "support_links"},
          std::pair{wire.final_support_links_size(), "final_support_links"},
          std::pair{wire.targets_size(), "targets"}}) {
      if (count > kMaxWalkLinksPerPhase) return AboveLimit(prefix + name, count);
    }
    planning::HumanoidPhase& phase = walk.phases.emplace_back();
    phase.name = wire.name();
    phase.support_links.assign(wire.support_links().begin(), wire.support_links().end());
    phase.final_support_links.assign(wire.final_support_links().begin(),
                                     wire.final_support_links().end());
    for (int j = 0; j < wire.targets_size(); ++j) {
      const v1::WalkTarget& t = wire.targets(j);
      planning::PoseTarget& target = phase.targets.emplace_back();
      target.pose.link = t.link();
      TRAJOPT_ASSIGN_OR_RETURN(target.pose.X_WT,
                               FromProto(t.pose(), fmt::format("{}targets[{}].pose", prefix, j)));
      target.pose.position_weights = Weights(t.has_position_weights(), t.position_weights());
      target.pose.rotation_weights = Weights(t.has_rotation_weights(), t.rotation_weights());
      target.step = t.step() == 0 ? -1 : t.step();
    }
  }
  if (request.has_stability_margin_m()) {
    walk.stability_margin_m = request.stability_margin_m().value();
  }
  const kinematics::Group& group = *model.FindGroup(walk.plan.group);
  TRAJOPT_ASSIGN_OR_RETURN(walk.nominal_posture,
                           NominalPosture(request.nominal_posture(), model, group));
  walk.posture_coeff = request.posture_coeff();
  return walk;
}

Status ValidateWalk(const kinematics::RobotModel& model, const planning::HumanoidRequest& walk,
                    const v1::PlanWalkRequest& request) {
  const Status valid = planning::ValidateHumanoidRequest(model, walk);
  if (valid.ok()) return valid;
  const std::string field = FieldOf(valid);
  if (field.rfind("plan.", 0) == 0) {
    return WithField(valid, WireField(field.substr(5), SharedSettings(request)));
  }
  if (field == "nominal_posture") return WithField(valid, "nominal_posture.positions");
  static const std::regex target(R"(phases\[(\d+)\]\.targets\.(link|step|X_WT|weights))");
  std::smatch m;
  if (!std::regex_match(field, m, target)) return valid;  // phases[i].* and the rest as they are
  const int i = std::stoi(m[1].str());
  const int j = TargetAtFault(model, walk, i, field);
  if (j < 0) return WithField(valid, fmt::format("phases[{}].targets", i));
  const planning::PoseGoal& pose = walk.phases[i].targets[j].pose;
  std::string name = m[2].str();
  if (name == "X_WT") name = "pose";
  if (name == "weights") {
    name = WithinWeights(pose.position_weights) ? "rotation_weights" : "position_weights";
  }
  return WithField(valid, fmt::format("phases[{}].targets[{}].{}", i, j, name));
}

void ToProto(const planning::HumanoidResult& result, v1::PlanWalkResponse* out) {
  // The timed motion and the phases' outcomes as Plan sends its own.
  planning::PlanResult timed;
  timed.joint_names = result.joint_names;
  timed.timed = result.timed;
  timed.duration_s = result.duration_s;
  v1::PlanResult wire;
  ToProto(timed, &wire);
  out->mutable_trajectory()->Swap(wire.mutable_trajectory());
  *out->mutable_duration() = wire.duration();

  v1::JointTrajectory* waypoints = out->mutable_waypoints();
  for (const std::string& name : result.joint_names) waypoints->add_joint_names(name);
  for (int t = 0; t < result.trajectory.rows(); ++t) {
    v1::TrajectoryPoint* point = waypoints->add_points();
    for (int k = 0; k < result.trajectory.cols(); ++k) point->add_positions(result.trajectory(t, k));
  }
  out->set_success(result.success);
  for (const planning::HumanoidPhaseResult& phase : result.phases) {
    planning::PlanResult outcome;
    outcome.first_contact = phase.first_contact;
    outcome.violations = phase.violations;
    v1::PlanResult outcome_wire;
    ToProto(outcome, &outcome_wire);

    v1::WalkPhaseResult* p = out->add_phases();
    p->set_name(phase.name);
    p->set_first_waypoint(phase.first_waypoint);
    p->set_first_point(phase.first_point);
    p->set_success(phase.success);
    p->set_collision_free(phase.collision_free);
    p->set_within_limits(phase.within_limits);
    if (outcome_wire.has_first_contact()) {
      p->mutable_first_contact()->Swap(outcome_wire.mutable_first_contact());
    }
    p->set_hold_error_m(phase.hold_error_m);
    p->set_hold_error_rad(phase.hold_error_rad);
    p->set_min_stability_depth_m(phase.min_stability_depth_m);
    p->set_target_error(phase.target_error);
    p->set_termination(ToProto(phase.termination));
    p->set_message(phase.message);
    p->set_iteration_count(phase.iterations);
    p->mutable_violations()->Swap(outcome_wire.mutable_violations());
    *p->mutable_wall_time() = ToDuration(phase.wall_time);
    *p->mutable_cpu_time() = ToDuration(phase.cpu_time);
    *p->mutable_start_time() = ToDuration(std::chrono::duration<double>(phase.start_time_s));
    *p->mutable_duration() = ToDuration(std::chrono::duration<double>(phase.duration_s));
  }
  v1::WalkTimings* timings = out->mutable_timings();
  *timings->mutable_total_time() = ToDuration(result.wall_time);
  *timings->mutable_timing_time() = ToDuration(result.timing_time);
  *timings->mutable_cpu_time() = ToDuration(result.cpu_time);
}

}  // namespace trajopt::server
