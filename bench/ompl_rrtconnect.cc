#include "bench/ompl_rrtconnect.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <vector>

#include <fmt/format.h>
#include <ompl/base/spaces/RealVectorStateSpace.h>
#include <ompl/base/spaces/SO2StateSpace.h>
#include <ompl/geometric/PathSimplifier.h>
#include <ompl/geometric/SimpleSetup.h>
#include <ompl/geometric/planners/rrt/RRTConnect.h>
#include <ompl/util/Console.h>
#include <ompl/util/RandomNumbers.h>

#include "engine/kinematics/kinematics_state.h"
#include "engine/planning/resolved_request.h"
#include "engine/planning/trajectory.h"

namespace trajopt::bench {
namespace {

namespace ob = ompl::base;
namespace og = ompl::geometric;
using Clock = std::chrono::steady_clock;

double Seconds(Clock::duration d) { return std::chrono::duration<double>(d).count(); }

}  // namespace

RrtConnectPlanner::RrtConnectPlanner(std::shared_ptr<const collision::RobotGeometry> robot)
    : robot_(std::move(robot)) {
  // OMPL logs every solve on stdout, and an error each time the seed is
  // reset (which Plan does on purpose); outcomes are in RrtConnectResult.
  ompl::msg::setLogLevel(ompl::msg::LOG_NONE);
}

StatusOr<RrtConnectResult> RrtConnectPlanner::Plan(const collision::Scene& scene,
                                                   const planning::PlanRequest& request,
                                                   const RrtConnectOptions& options) const {
  const Clock::time_point start_time = Clock::now();
  const kinematics::RobotModel& model = *robot_->model;
  // The request checked and its bounds resolved as TrajOpt's are (a base's
  // x and y from the workspace), the goal of a continuous joint the turn
  // nearest the start.
  TRAJOPT_ASSIGN_OR_RETURN(const planning::Resolved r, planning::Resolve(model, request));
  if (!r.goal) {
    return InvalidArgument("UNSUPPORTED_GOAL",
                           "PlanRequest.goal: RRTConnect plans to joint goals only");
  }
  const kinematics::Group* group = r.group;
  const int K = static_cast<int>(group->dofs.size());
  Eigen::VectorXd q = r.fixed_q;

  // The bounded joints as one box (its L2 metric, as for an arm), then a
  // circle (SO(2), angles in [-pi, pi)) per continuous joint.
  std::vector<bool> continuous(K);
  std::vector<int> bounded;  // group indices of the box's coordinates
  for (int k = 0; k < K; ++k) {
    const int dof = group->dofs[k];
    continuous[k] = model.joints()[model.dof_joint(dof)].type == kinematics::JointType::kContinuous;
    if (continuous[k]) continue;
    if (!std::isfinite(r.lower(k)) || !std::isfinite(r.upper(k))) {
      return InvalidArgument("UNBOUNDED_JOINT",
                             fmt::format("joint '{}' has no limits to sample within (a base's x "
                                         "and y take them from PlanRequest.workspace)",
                                         model.dof_name(dof)));
    }
    bounded.push_back(k);
  }
  auto space = std::make_shared<ob::CompoundStateSpace>();
  std::vector<std::pair<int, int>> where(K);  // group index -> (subspace, coordinate)
  if (!bounded.empty()) {
    auto box = std::make_shared<ob::RealVectorStateSpace>(static_cast<unsigned>(bounded.size()));
    ob::RealVectorBounds bounds(static_cast<unsigned>(bounded.size()));
    for (size_t i = 0; i < bounded.size(); ++i) {
      bounds.setLow(static_cast<unsigned>(i), r.lower(bounded[i]));
      bounds.setHigh(static_cast<unsigned>(i), r.upper(bounded[i]));
      where[bounded[i]] = {0, static_cast<int>(i)};
    }
    box->setBounds(bounds);
    space->addSubspace(box, 1.0);
  }
  for (int k = 0; k < K; ++k) {
    if (!continuous[k]) continue;
    where[k] = {static_cast<int>(space->getSubspaceCount()), 0};
    space->addSubspace(std::make_shared<ob::SO2StateSpace>(), 1.0);
  }
  auto value = [&](const ob::State* s, int k) {
    const auto* c = s->as<ob::CompoundStateSpace::StateType>();
    const auto [sub, i] = where[k];
    return continuous[k] ? c->as<ob::SO2StateSpace::StateType>(sub)->value
                         : c->as<ob::RealVectorStateSpace::StateType>(sub)->values[i];
  };
  auto set_value = [&](ob::State* s, int k, double v) {
    auto* c = s->as<ob::CompoundStateSpace::StateType>();
    const auto [sub, i] = where[k];
    if (continuous[k]) {
      c->as<ob::SO2StateSpace::StateType>(sub)->value = std::remainder(v, 2 * M_PI);
    } else {
      c->as<ob::RealVectorStateSpace::StateType>(sub)->values[i] = v;
    }
  };

  TRAJOPT_ASSIGN_OR_RETURN(collision::CollisionWorld world,
                           collision::CollisionWorld::FromScene(scene));
  collision::RobotCollisionChecker checker(robot_->collision, &world);
  checker.SetActiveLinks(collision::LinksMovedBy(model, group->dofs));
  kinematics::KinematicsState state(model);
  collision::ContactQuery query;
  query.check_distance_m = 0;  // only penetration makes a state invalid
  query.self = request.collision.self_collision;

  long long states_checked = 0;
  // Before OMPL makes any RNG for this plan (setup, sampler, simplifier).
  ompl::RNG::setSeed(options.seed);
  og::SimpleSetup setup(space);
  setup.setStateValidityChecker([&](const ob::State* s) {
    ++states_checked;
    for (int k = 0; k < K; ++k) q[group->dofs[k]] = value(s, k);
    kinematics::ForwardKinematics(model, q, &state);
    return !checker.InCollision(state, query);
  });
  const ob::SpaceInformationPtr& si = setup.getSpaceInformation();
  si->setStateValidityCheckingResolution(options.motion_resolution_rad / space->getMaximumExtent());
  ob::ScopedState<> start(space), goal(space);
  for (int k = 0; k < K; ++k) {
    set_value(start.get(), k, request.start[k]);
    set_value(goal.get(), k, (*r.goal)[k]);
  }
  setup.setStartAndGoalStates(start, goal);
  setup.setPlanner(std::make_shared<og::RRTConnect>(si));

  const Clock::time_point solve_start = Clock::now();
  const ob::PlannerStatus status = setup.solve(options.time_limit_s);
  RrtConnectResult out;
  out.solve_time = Clock::now() - solve_start;
  out.status = status.asString();
  planning::PlanResult& plan = out.plan;
  for (int k = 0; k < K; ++k) plan.joint_names.push_back(model.dof_name(group->dofs[k]));
  const bool exact = status == ob::PlannerStatus::EXACT_SOLUTION;
  if (setup.haveSolutionPath()) {
    og::PathGeometric& path = setup.getSolutionPath();
    const double remaining = options.time_limit_s - Seconds(Clock::now() - start_time);
    const Clock::time_point simplify_start = Clock::now();
    if (exact && remaining > 0) og::PathSimplifier(si).simplify(path, remaining);
    out.simplify_time = Clock::now() - simplify_start;
    plan.trajectory.resize(static_cast<int>(path.getStateCount()), K);
    for (int t = 0; t < plan.trajectory.rows(); ++t) {
      for (int k = 0; k < K; ++k) plan.trajectory(t, k) = value(path.getState(t), k);
    }
    // Angles unwrapped from the start: each step the shorter turn, as the
    // circle's interpolation moves, so that straight lines between the
    // waypoints are the motions that were checked.
    for (int k = 0; k < K; ++k) {
      if (!continuous[k]) continue;
      plan.trajectory(0, k) = request.start[k];
      for (int t = 1; t < plan.trajectory.rows(); ++t) {
        const double turn =
            std::remainder(plan.trajectory(t, k) - plan.trajectory(t - 1, k), 2 * M_PI);
        plan.trajectory(t, k) = plan.trajectory(t - 1, k) + turn;
      }
    }
  } else {
    plan.trajectory = request.start.transpose();
  }
  plan.optimize_time = Clock::now() - start_time;
  out.states_checked = states_checked;

  const Clock::time_point validate_start = Clock::now();
  std::vector<Eigen::VectorXd> full(plan.trajectory.rows(), q);
  for (int t = 0; t < plan.trajectory.rows(); ++t) {
    for (int k = 0; k < K; ++k) full[t][group->dofs[k]] = plan.trajectory(t, k);
  }
  TRAJOPT_ASSIGN_OR_RETURN(collision::ValidationResult v,
                           collision::ValidateTrajectory(*robot_->validator, scene, full));
  plan.validate_time = Clock::now() - validate_start;
  plan.collision_free = v.collision_free;
  plan.within_limits = v.within_limits;
  if (v.first_contact) {
    plan.first_contact = planning::Contact{v.first_contact->time, v.first_contact->link,
                                           v.first_contact->other, v.first_contact->depth_m};
  }
  plan.goal_error = 0;
  for (int k = 0; k < K; ++k) {
    const double error = plan.trajectory(plan.trajectory.rows() - 1, k) - (*r.goal)[k];
    plan.goal_error = std::max(plan.goal_error,
                               std::abs(continuous[k] ? std::remainder(error, 2 * M_PI) : error));
  }
  const bool start_exact = plan.trajectory.row(0).transpose() == request.start;
  plan.success =
      exact && plan.collision_free && plan.within_limits && start_exact && plan.goal_error <= 1e-3;
  plan.path_length_rad = planning::PathLength(plan.trajectory);
  // Timed as TrajOpt's results are (blends of 0.01 rad), so durations compare.
  const Clock::time_point timing_start = Clock::now();
  TRAJOPT_ASSIGN_OR_RETURN(
      const planning::TimedPath timed,
      planning::TimeGroupPath(model, group->dofs, plan.trajectory, request.timing, 0.01));
  plan.duration_s = timed.duration_s();
  plan.timing_time = Clock::now() - timing_start;
  // RRTConnect ends at a solution or at the time limit; an invalid start or
  // goal (which also ends it) is spelled out in `status`.
  plan.termination = exact ? sco::Termination::kConverged : sco::Termination::kTimeLimit;
  plan.message = out.status;
  plan.total_time = Clock::now() - start_time;
  return out;
}

}  // namespace trajopt::bench
