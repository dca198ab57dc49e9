#include "bench/ompl_needle_rrt.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <memory>
#include <random>

#include <ompl/base/goals/GoalSampleableRegion.h>
#include <ompl/base/spaces/RealVectorStateSpace.h>
#include <ompl/base/spaces/SE3StateSpace.h>
#include <ompl/control/ControlSampler.h>
#include <ompl/control/SimpleSetup.h>
#include <ompl/control/planners/rrt/RRT.h>
#include <ompl/control/spaces/RealVectorControlSpace.h>
#include <ompl/util/Console.h>
#include <ompl/util/RandomNumbers.h>

#include "engine/needle/kinematics.h"

namespace trajopt::bench {
namespace {

namespace ob = ompl::base;
namespace oc = ompl::control;

Eigen::Isometry3d PoseOf(const ob::State* state) {
  const auto* se3 = state->as<ob::CompoundState>()->as<ob::SE3StateSpace::StateType>(0);
  const auto& r = se3->rotation();
  Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
  X.linear() = Eigen::Quaterniond(r.w, r.x, r.y, r.z).toRotationMatrix();
  X.translation() = Eigen::Vector3d(se3->getX(), se3->getY(), se3->getZ());
  return X;
}

double& TurnOf(ob::State* state) {
  return state->as<ob::CompoundState>()->as<ob::RealVectorStateSpace::StateType>(1)->values[0];
}
double TurnOf(const ob::State* state) {
  return state->as<ob::CompoundState>()->as<ob::RealVectorStateSpace::StateType>(1)->values[0];
}

void SetPose(ob::State* state, const Eigen::Isometry3d& X) {
  auto* se3 = state->as<ob::CompoundState>()->as<ob::SE3StateSpace::StateType>(0);
  se3->setXYZ(X.translation().x(), X.translation().y(), X.translation().z());
  const Eigen::Quaterniond q(X.linear());
  se3->rotation().w = q.w();
  se3->rotation().x = q.x();
  se3->rotation().y = q.y();
  se3->rotation().z = q.z();
}

// The goal zone, sampleable so that RRT's goal bias steers towards it:
// goal samples are positions in the zone under random orientations.
class ZoneGoal : public ob::GoalSampleableRegion {
 public:
  ZoneGoal(const ob::SpaceInformationPtr& si, needle::Zone zone)
      : ob::GoalSampleableRegion(si), zone_(std::move(zone)), sampler_(si->allocStateSampler()) {
    setThreshold(1e-9);
  }
  double distanceGoal(const ob::State* state) const override {
    return needle::ZoneDistance(zone_, PoseOf(state).translation());
  }
  void sampleGoal(ob::State* state) const override {
    sampler_->sampleUniform(state);
    Eigen::Isometry3d X = PoseOf(state);
    Eigen::Vector3d centre, half;
    if (const auto* box = std::get_if<needle::BoxZone>(&zone_)) {
      centre = box->center_m;
      half = box->size_m / 2;
    } else {
      const auto& sphere = std::get<needle::SphereZone>(zone_);
      centre = sphere.center_m;
      half = Eigen::Vector3d::Constant(sphere.radius_m / std::sqrt(3.0));
    }
    X.translation() =
        centre + half.cwiseProduct(Eigen::Vector3d(rng_.uniformReal(-1, 1), rng_.uniformReal(-1, 1),
                                                   rng_.uniformReal(-1, 1)));
    SetPose(state, X);
  }
  unsigned int maxSampleCount() const override { return std::numeric_limits<unsigned int>::max(); }

 private:
  needle::Zone zone_;
  ob::StateSamplerPtr sampler_;
  mutable ompl::RNG rng_;
};

// Controls with the twist rate uniform and, for bounded curvature, kappa =
// kappa_max u^3 (u uniform): with uniform kappa the tree spent c_max = 1.57
// rad within 3 cm on average and never reached an implant's base (0 of 20
// layouts at 5 s per channel); most channel steps need little curvature.
class NeedleControlSampler : public oc::ControlSampler {
 public:
  NeedleControlSampler(const oc::ControlSpace* space, double max_twist_rate, double kappa_min,
                       double kappa_max)
      : oc::ControlSampler(space),
        max_twist_rate_(max_twist_rate),
        kappa_min_(kappa_min),
        kappa_max_(kappa_max) {}
  void sample(oc::Control* control) override {
    double* u = control->as<oc::RealVectorControlSpace::ControlType>()->values;
    u[0] = rng_.uniformReal(-max_twist_rate_, max_twist_rate_);
    u[1] = kappa_min_ + (kappa_max_ - kappa_min_) * std::pow(rng_.uniform01(), 3);
  }

 private:
  double max_twist_rate_, kappa_min_, kappa_max_;
};

}  // namespace

StatusOr<NeedleRrtResult> PlanNeedleRrt(const needle::NeedleScene& scene,
                                        const Eigen::Vector3d& root_m,
                                        const std::optional<Eigen::Vector3d>& root_direction,
                                        const needle::Zone& goal,
                                        const needle::NeedleOptions& model,
                                        const std::vector<needle::CurveSegment>& avoid,
                                        const NeedleRrtOptions& options) {
  ompl::msg::setLogLevel(ompl::msg::LOG_NONE);
  ompl::RNG::setSeed(options.seed);
  const double h = options.substep_m;
  const double kappa_max = model.max_curvature_per_m;
  const double kappa_min = model.constant_curvature ? kappa_max : 0.0;
  const double c_max =
      std::isfinite(model.max_total_curvature_rad) ? model.max_total_curvature_rad : 1e6;
  // Positions: the box around the root and the goal zone, 4 cm wider.
  const Eigen::Vector3d goal_centre = std::holds_alternative<needle::BoxZone>(goal)
                                          ? std::get<needle::BoxZone>(goal).center_m
                                          : std::get<needle::SphereZone>(goal).center_m;
  const Eigen::Vector3d lo = root_m.cwiseMin(goal_centre) - Eigen::Vector3d::Constant(0.04);
  const Eigen::Vector3d hi = root_m.cwiseMax(goal_centre) + Eigen::Vector3d::Constant(0.04);
  auto se3 = std::make_shared<ob::SE3StateSpace>();
  ob::RealVectorBounds bounds(3);
  for (int k = 0; k < 3; ++k) {
    bounds.setLow(k, lo(k));
    bounds.setHigh(k, hi(k));
  }
  se3->setBounds(bounds);
  // Nearest neighbours by position first: 1 rad of orientation weighs as 1 cm.
  se3->setSubspaceWeight(1, 0.01);
  auto turn = std::make_shared<ob::RealVectorStateSpace>(1);
  turn->setBounds(0, c_max);
  auto space = std::make_shared<ob::CompoundStateSpace>();
  space->addSubspace(se3, 1.0);
  space->addSubspace(turn, 0.0);
  auto controls = std::make_shared<oc::RealVectorControlSpace>(space, 2);
  ob::RealVectorBounds cbounds(2);
  cbounds.setLow(0, -options.max_twist_rate_per_m);
  cbounds.setHigh(0, options.max_twist_rate_per_m);
  cbounds.setLow(1, kappa_min);
  cbounds.setHigh(1, kappa_max);
  controls->setBounds(cbounds);
  controls->setControlSamplerAllocator([&](const oc::ControlSpace* space) {
    return std::make_shared<NeedleControlSampler>(space, options.max_twist_rate_per_m, kappa_min,
                                                  kappa_max);
  });

  oc::SimpleSetup setup(controls);
  const oc::SpaceInformationPtr& si = setup.getSpaceInformation();
  const collision::ValidatorScene& validator = *scene.validator;
  const double clearance = model.radius_m + model.safety_margin_m;
  setup.setStateValidityChecker([&, space](const ob::State* state) {
    if (!space->satisfiesBounds(state)) return false;
    const Eigen::Vector3d p = PoseOf(state).translation();
    if (collision::BallDistance(validator, p, model.radius_m) <= model.safety_margin_m)
      return false;
    for (const needle::CurveSegment& s : avoid) {
      if (needle::CapsuleDistance(p, s) <= clearance) return false;
    }
    return true;
  });
  setup.setStatePropagator(
      [](const ob::State* from, const oc::Control* control, double duration, ob::State* to) {
        const double* u = control->as<oc::RealVectorControlSpace::ControlType>()->values;
        const Eigen::Isometry3d X =
            PoseOf(from) * needle::StepTransform(u[0] * duration, u[1] * duration, duration);
        SetPose(to, X);
        TurnOf(to) = TurnOf(from) + u[1] * duration;
      });
  si->setPropagationStepSize(h);
  si->setMinMaxControlDuration(1, options.max_substeps);

  // Start states at the root: leaving along root_direction, or towards
  // points of the goal zone, each under a random roll.
  std::mt19937_64 rng(options.seed);
  std::uniform_real_distribution<double> unit(-1, 1);
  for (int k = 0; k < options.start_orientations; ++k) {
    Eigen::Vector3d z = root_direction ? root_direction->normalized()
                                       : Eigen::Vector3d(goal_centre - root_m).normalized();
    if (!root_direction && k > 0) {
      const Eigen::Vector3d jitter(unit(rng), unit(rng), unit(rng));
      z = (goal_centre + 0.02 * jitter - root_m).normalized();
    }
    const Eigen::Vector3d any =
        std::abs(z.x()) < 0.9 ? Eigen::Vector3d::UnitX() : Eigen::Vector3d::UnitY();
    const Eigen::Vector3d x0 = z.cross(any).normalized();
    const double roll = M_PI * unit(rng);
    Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
    X.linear().col(2) = z;
    X.linear().col(0) = std::cos(roll) * x0 + std::sin(roll) * z.cross(x0);
    X.linear().col(1) = z.cross(X.linear().col(0));
    X.translation() = root_m;
    ob::ScopedState<> start(space);
    SetPose(start.get(), X);
    TurnOf(start.get()) = 0;
    setup.addStartState(start);
  }
  setup.setGoal(std::make_shared<ZoneGoal>(si, goal));
  auto planner = std::make_shared<oc::RRT>(si);
  planner->setIntermediateStates(true);
  setup.setPlanner(planner);

  NeedleRrtResult result;
  const auto begin = std::chrono::steady_clock::now();
  const ob::PlannerStatus status = setup.solve(options.time_limit_s);
  result.solve_time_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - begin).count();
  result.solved = status == ob::PlannerStatus::EXACT_SOLUTION;
  if (!result.solved) return result;
  const oc::PathControl& path = setup.getSolutionPath();
  needle::Controls micro;
  micro.step = h;
  needle::CurveResult& r = result.curve;
  for (size_t i = 0; i < path.getControlCount(); ++i) {
    const double* u = path.getControl(i)->as<oc::RealVectorControlSpace::ControlType>()->values;
    const int n = static_cast<int>(std::lround(path.getControlDuration(i) / h));
    for (int k = 0; k < n; ++k) {
      micro.twist.push_back(u[0] * h);
      micro.turn.push_back(u[1] * h);
    }
    r.twist_cost += std::pow(u[0] * n * h, 2);
  }
  const Eigen::Isometry3d X0 = PoseOf(path.getState(0));
  const std::vector<Eigen::Isometry3d> X = needle::Rollout(X0, micro);
  r.poses = {X.front(), X.back()};
  r.step_m = h;
  r.path_length_m = static_cast<double>(micro.twist.size()) * h;
  for (const double t : micro.turn) r.total_curvature_rad += t;
  r.goal_reached = needle::ZoneDistance(goal, X.back().translation()) <= 1e-6;
  TRAJOPT_ASSIGN_OR_RETURN(const needle::CurveCheck check,
                           needle::CheckCurve(validator, X0, micro, model.radius_m, avoid));
  r.collision_free = check.collision_free;
  r.clearance_m = check.clearance_m;
  r.nearest = check.nearest;
  r.success = r.collision_free && r.goal_reached;
  result.success = r.success;
  result.segments = needle::SegmentsOf(X0, micro, model.radius_m, "rrt curve");
  return result;
}

}  // namespace trajopt::bench
