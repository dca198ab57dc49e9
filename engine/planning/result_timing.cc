#include "engine/planning/result_timing.h"

#include <algorithm>
#include <cmath>

#include "engine/planning/time_parameterization.h"

namespace trajopt::planning {
namespace {

using Clock = std::chrono::steady_clock;

// How far the result's blends may cut its waypoints' corners (rad): 0.01 is
// within the optimizer's default safety margin of 0.01 m for links up to a
// metre from their joints.
constexpr double kMaxBlendDeviation = 0.01;
// Along a blend the validator is given a configuration this often (rad); it
// checks between them at its own step.
constexpr double kBlendSampleStep = 0.005;

// The waypoints of a plan in time as a timeline on its schedule.
JointTimeline ScheduledTimeline(const MovingObstacles& moving,
                                std::vector<Eigen::VectorXd> waypoints) {
  std::vector<double> times(waypoints.size());
  for (size_t t = 0; t < times.size(); ++t) times[t] = moving.start_time_s + t * moving.step_s;
  return *JointTimeline::Create(std::move(times), std::move(waypoints));
}

}  // namespace

StatusOr<collision::ValidationResult> ValidateAmongMoving(
    const collision::RobotGeometry& robot, const PreparedScene& scene,
    const MovingObstacles& moving, const std::vector<Eigen::VectorXd>& waypoints) {
  const JointTimeline mine = ScheduledTimeline(moving, waypoints);
  std::vector<collision::PlacedRobot> placed{
      {moving.name, robot.validator.get(), Eigen::Isometry3d::Identity(), &mine}};
  for (const MovingRobot& other : moving.robots) {
    placed.push_back({other.name, other.geometry->validator.get(), other.X_WB, &other.motion});
  }
  return collision::ValidateInTime(placed, 0, *scene.validator, mine.begin_s(),
                                   std::max(mine.end_s(), moving.rest_until_s));
}

namespace {

// A plan in time runs on its schedule, linear in joint space between
// waypoints: the velocity at a point is that of the segment after it (0 at
// the last), and accelerations are impulses at the waypoints, reported as 0.
void TimeOnSchedule(const MovingObstacles& moving, PlanResult* result) {
  const Eigen::MatrixXd& q = result->trajectory;
  const int T = static_cast<int>(q.rows());
  TimedPoints& timed = result->timed;
  timed.time_from_start_s.resize(T);
  for (int t = 0; t < T; ++t) timed.time_from_start_s[t] = t * moving.step_s;
  timed.positions = q;
  timed.velocities = Eigen::MatrixXd::Zero(T, q.cols());
  for (int t = 0; t + 1 < T; ++t)
    timed.velocities.row(t) = (q.row(t + 1) - q.row(t)) / moving.step_s;
  timed.accelerations = Eigen::MatrixXd::Zero(T, q.cols());
  result->duration_s = (T - 1) * moving.step_s;
}

}  // namespace

StatusOr<Clock::duration> TimeResult(const collision::RobotGeometry& robot,
                                     const PreparedScene& scene, const PlanRequest& request,
                                     const Resolved& r, PlanResult* result) {
  if (request.moving) {
    TimeOnSchedule(*request.moving, result);
    return Clock::duration{0};
  }
  const kinematics::RobotModel& model = *robot.model;
  const std::vector<int>& dofs = r.group->dofs;
  Clock::duration validating{0};
  StatusOr<TimedPath> path =
      TimeGroupPath(model, dofs, result->trajectory, request.timing, kMaxBlendDeviation);
  if (path.ok() && result->collision_free) {
    const Clock::time_point start = Clock::now();
    for (const auto& [begin, end] : path->BlendIntervals()) {
      const int n = std::max(2, static_cast<int>(std::ceil((end - begin) / kBlendSampleStep)) + 1);
      std::vector<Eigen::VectorXd> full(n, r.fixed_q);
      Eigen::VectorXd q;
      for (int i = 0; i < n; ++i) {
        path->PathPosition(begin + (end - begin) * i / (n - 1), &q);
        for (size_t k = 0; k < dofs.size(); ++k) full[i](dofs[k]) = q(static_cast<int>(k));
      }
      TRAJOPT_ASSIGN_OR_RETURN(
          collision::ValidationResult v,
          collision::ValidateTrajectory(*robot.validator, *scene.validator, full));
      if (!v.collision_free || !v.within_limits) {
        path = TimeGroupPath(model, dofs, result->trajectory, request.timing, 0.0);
        break;
      }
    }
    validating = Clock::now() - start;
  }
  if (!path.ok()) return path.status();
  result->duration_s = path->duration_s();
  if (request.timing.control_period_s > 0) {
    TRAJOPT_ASSIGN_OR_RETURN(result->timed, SampleAtPeriod(*path, request.timing.control_period_s));
    return validating;
  }
  const std::vector<double> times = path->WaypointTimes();
  const int T = static_cast<int>(times.size());
  const int K = static_cast<int>(dofs.size());
  TimedPoints& timed = result->timed;
  timed.time_from_start_s = times;
  timed.positions.resize(T, K);
  timed.velocities.resize(T, K);
  timed.accelerations.resize(T, K);
  Eigen::VectorXd q, qd, qdd;
  for (int t = 0; t < T; ++t) {
    path->Sample(times[t], &q, &qd, &qdd);
    timed.positions.row(t) = q.transpose();
    timed.velocities.row(t) = qd.transpose();
    timed.accelerations.row(t) = qdd.transpose();
  }
  return validating;
}


Eigen::VectorXd GroupAccelerationLimits(const Eigen::VectorXd& per_dof,
                                        const std::vector<int>& dofs) {
  const int K = static_cast<int>(dofs.size());
  Eigen::VectorXd limits = Eigen::VectorXd::Constant(K, kDefaultMaxAcceleration);
  for (int k = 0; k < K && per_dof.size() > 0; ++k) {
    if (!std::isnan(per_dof(dofs[k]))) limits(k) = per_dof(dofs[k]);
  }
  return limits;
}

StatusOr<TimedPath> TimeGroupPath(const kinematics::RobotModel& model, const std::vector<int>& dofs,
                                  const Eigen::MatrixXd& waypoints, const TimingRequest& timing,
                                  double max_deviation) {
  const int K = static_cast<int>(dofs.size());
  TimingLimits limits;
  limits.max_velocity.resize(K);
  for (int k = 0; k < K; ++k) {
    const double v = model.velocity_limits()(dofs[k]);
    limits.max_velocity(k) = std::isfinite(v) ? v : kDefaultMaxVelocity;
  }
  limits.max_acceleration = timing.max_acceleration.size() == K
                                ? timing.max_acceleration
                                : Eigen::VectorXd::Constant(K, kDefaultMaxAcceleration);
  limits.velocity_scaling = timing.velocity_scaling;
  limits.acceleration_scaling = timing.acceleration_scaling;
  TimingOptions options;
  options.max_deviation = max_deviation;
  return TimeParameterize(waypoints, limits, options);
}

}  // namespace trajopt::planning
