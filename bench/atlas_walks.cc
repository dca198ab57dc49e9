#include "bench/atlas_walks.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include <fmt/format.h>

#include "bench/problem_files.h"
#include "engine/kinematics/kinematics_state.h"

namespace trajopt::bench {
namespace {

using kinematics::RobotModel;

constexpr int kStepsPerPhase = 8;
constexpr double kStandingKneeRad = 0.8;
constexpr double kCrouchKneeRad = 1.6;
// Relative to the joint velocity cost's 1.
constexpr double kPostureCoeff = 0.01;
constexpr double kFloorGapM = 0.01;  // the floor's top below the soles

void Set(const RobotModel& m, Eigen::VectorXd* q, const char* dof, double value) {
  (*q)(*m.FindDof(dof)) = value;
}

// Knees bent by `knee` rad, arms down, the soles' contact points on z = 0.
Eigen::VectorXd Standing(const RobotModel& m, double knee) {
  Eigen::VectorXd q = m.default_configuration();
  for (const char* side : {"l", "r"}) {
    Set(m, &q, fmt::format("{}_leg_hpy", side).c_str(), -knee / 2);
    Set(m, &q, fmt::format("{}_leg_kny", side).c_str(), knee);
    Set(m, &q, fmt::format("{}_leg_aky", side).c_str(), -knee / 2);
  }
  Set(m, &q, "l_arm_shx", -1.3);
  Set(m, &q, "r_arm_shx", 1.3);
  Set(m, &q, "l_arm_ely", 1.6);
  Set(m, &q, "r_arm_ely", 1.6);
  kinematics::KinematicsState state(m);
  kinematics::ForwardKinematics(m, q, &state);
  double lowest = std::numeric_limits<double>::infinity();
  for (const char* foot : {"l_foot", "r_foot"}) {
    const int link = *m.FindLink(foot);
    for (const Eigen::Vector3d& p : m.links()[link].contact_points_L) {
      lowest = std::min(lowest, (state.X_WL(link) * p).z());
    }
  }
  Set(m, &q, "world_joint/trans_z", -lowest);
  return q;
}

collision::SceneObject Box(std::string id, const Eigen::Vector3d& size,
                           const Eigen::Vector3d& center) {
  collision::SceneObject object;
  object.id = std::move(id);
  object.shape = trajopt::Box{size};
  object.X_WO.translation() = center;
  return object;
}

struct Layout {
  int footsteps = 4;
  double step_m = 0.15;
  double door_x = 0.4, door_opening_m = 1.2;
  std::optional<double> beam_x, beam_height_m;
  double button_y = -0.3, button_z = 1.0;
};

AtlasWalk Build(const RobotModel& m, std::string name, const Layout& w) {
  AtlasWalk walk;
  walk.name = std::move(name);
  walk.footsteps = w.footsteps;
  walk.description = fmt::format("{} steps of {:.2f} m, door {:.2f} m at x {:.2f}", w.footsteps,
                                 w.step_m, w.door_opening_m, w.door_x);
  if (w.beam_x) {
    walk.description += fmt::format(", beam {:.2f} m at x {:.2f}", *w.beam_height_m, *w.beam_x);
  }
  const Eigen::VectorXd q = Standing(m, kStandingKneeRad);
  kinematics::KinematicsState state(m);
  kinematics::ForwardKinematics(m, q, &state);
  const double end_x = w.footsteps * w.step_m;

  std::vector<collision::SceneObject>& objects = walk.scene.objects;
  objects.push_back(Box("floor", {6, 4, 0.1}, {1, 0, -kFloorGapM - 0.05}));
  const double post_y = w.door_opening_m / 2 + 0.05;
  objects.push_back(Box("door_post_left", {0.1, 0.1, 2.2}, {w.door_x, post_y, 1.1}));
  objects.push_back(Box("door_post_right", {0.1, 0.1, 2.2}, {w.door_x, -post_y, 1.1}));
  objects.push_back(Box("door_lintel", {0.1, 2 * post_y + 0.1, 0.2}, {w.door_x, 0, 2.3}));
  if (w.beam_x) {
    // A pipe across the room (along y): round, so that a ducking torso's
    // flat top never lies flat against it (a face-to-face contact's witness
    // points are arbitrary on the face, and so is their gradient).
    collision::SceneObject beam;
    beam.id = "beam";
    beam.shape = Cylinder{0.05, 2.0};
    beam.X_WO.linear() = Eigen::AngleAxisd(M_PI / 2, Eigen::Vector3d::UnitX()).toRotationMatrix();
    beam.X_WO.translation() = Eigen::Vector3d(*w.beam_x, 0, *w.beam_height_m + 0.05);
    objects.push_back(std::move(beam));
  }
  // The button faces the robot on a post beyond the last footstep; the
  // hand's frame (its wrist) stops short of it by the palm.
  const Eigen::Vector3d button(end_x + 0.75, w.button_y, w.button_z);
  objects.push_back(Box("button_post", {0.1, 0.1, 2.0}, {button.x() + 0.1, button.y(), 1.0}));
  objects.push_back(Box("button", {0.04, 0.06, 0.06}, button));

  planning::HumanoidRequest& request = walk.request;
  planning::PlanRequest& plan = request.plan;
  plan.group = "whole_body";
  const kinematics::Group& group = *m.FindGroup("whole_body");
  plan.start.resize(static_cast<int>(group.dofs.size()));
  for (size_t k = 0; k < group.dofs.size(); ++k) plan.start(k) = q(group.dofs[k]);
  plan.num_steps = kStepsPerPhase;
  // A whole body held at its feet is far from linear over a 0.4 rad box:
  // the box shrinks by half, not to a tenth, after a rejected step.
  plan.sco.trust_shrink = 0.5;
  // Collision at the waypoints, 2.5 cm clear, and the validator's swept
  // check of the motion between them. The swept term still stalls the
  // whole-body optimizer: with it 30 of these 50 walks succeed (18 before its
  // arc-bound and face-contact gradients were fixed), without it 47 (44 at
  // the default 1 cm).
  plan.collision.continuous = false;
  plan.collision.safety_margin_m = 0.025;
  // Under a beam the posture the robot keeps to is a crouch: the top of the
  // torso's hull is 1.86 m above the floor standing, 1.70 m crouched.
  const Eigen::VectorXd nominal = Standing(m, w.beam_x ? kCrouchKneeRad : kStandingKneeRad);
  request.nominal_posture.resize(plan.start.size());
  for (size_t k = 0; k < group.dofs.size(); ++k) {
    const bool base = m.joints()[m.dof_joint(group.dofs[k])].is_virtual;
    request.nominal_posture(k) = base ? NAN : nominal(group.dofs[k]);
  }
  request.posture_coeff = kPostureCoeff;
  // The soles stand just above the floor: half the gap is asked of them.
  plan.collision.link_safety_margins_m = {{"l_foot", kFloorGapM / 2}, {"r_foot", kFloorGapM / 2}};

  Eigen::Isometry3d X_WF[2] = {state.X_WL(*m.FindLink("l_foot")),
                               state.X_WL(*m.FindLink("r_foot"))};
  const std::string feet[2] = {"l_foot", "r_foot"};
  for (int j = 0; j < w.footsteps; ++j) {
    const int swing = j % 2 == 0 ? 1 : 0;  // the right foot first
    const int stance = 1 - swing;
    planning::HumanoidPhase shift;
    shift.name = fmt::format("shift onto {}", feet[stance]);
    shift.support_links = {feet[0], feet[1]};
    shift.final_support_links = {feet[stance]};
    request.phases.push_back(shift);
    planning::HumanoidPhase step;
    step.name = fmt::format("step {}", feet[swing]);
    step.support_links = {feet[stance]};
    X_WF[swing].translation().x() = (j + 1) * w.step_m;
    planning::PoseTarget target;
    target.pose.link = feet[swing];
    target.pose.X_WT = X_WF[swing];
    step.targets.push_back(target);
    request.phases.push_back(step);
  }
  planning::HumanoidPhase press;
  press.name = "press button";
  press.support_links = {feet[0], feet[1]};
  planning::PoseTarget hand;
  hand.pose.link = "r_hand";
  hand.pose.X_WT.translation() = button - Eigen::Vector3d(0.2, 0, 0);
  hand.pose.rotation_weights.setZero();
  press.targets.push_back(hand);
  request.phases.push_back(press);
  return walk;
}

}  // namespace

StatusOr<std::shared_ptr<const kinematics::RobotModel>> LoadAtlas(const std::string& urdf_path,
                                                                  const std::string& srdf_path) {
  TRAJOPT_ASSIGN_OR_RETURN(const kinematics::RobotSource source,
                           kinematics::RobotSourceFromFiles(urdf_path, srdf_path));
  return kinematics::RobotModel::Load(source, {.base = kinematics::BaseJoint::kFloating});
}

AtlasWalk MakeAtlasWalk(const kinematics::RobotModel& atlas, uint64_t seed, int index) {
  Rng rng(seed, 0, index);
  Layout w;
  w.footsteps = rng.Int(4, 7);
  w.step_m = rng.Uniform(0.12, 0.2);
  const double end_x = w.footsteps * w.step_m;
  // The robot starts 0.3 m before the door and ends past it.
  w.door_x = rng.Uniform(0.3, std::max(0.3, end_x - 0.35));
  w.door_opening_m = rng.Uniform(1.1, 1.3);
  if (rng.Chance(0.5)) {
    w.beam_x = rng.Uniform(0.3, std::max(0.3, end_x - 0.2));
    w.beam_height_m = rng.Uniform(1.72, 1.8);
  }
  w.button_y = rng.Uniform(-0.4, -0.2);
  w.button_z = rng.Uniform(0.9, 1.2);
  return Build(atlas, fmt::format("walk{:04d}", index), w);
}

AtlasWalk Fig8Walk(const kinematics::RobotModel& atlas) {
  Layout w;
  w.footsteps = 6;
  w.step_m = 0.18;
  w.door_x = 0.55;
  w.door_opening_m = 1.15;
  w.button_y = -0.3;
  w.button_z = 1.05;
  return Build(atlas, "fig8", w);
}

}  // namespace trajopt::bench
