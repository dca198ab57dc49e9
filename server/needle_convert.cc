#include "server/needle_convert.h"

#include <fmt/format.h>

#include <regex>

#include "engine/needle/scenes.h"
#include "server/convert.h"

namespace trajopt::server {
namespace {

// Finiteness is ValidateNeedleRequest's to check (a non-finite zone is
// INVALID_ZONE, a direction INVALID_DIRECTION), under the field it names.
Eigen::Vector3d Vector(const v1::Vector3& v) { return {v.x(), v.y(), v.z()}; }

void Apply(const v1::NeedleOptions& wire, needle::NeedleOptions* o) {
  if (wire.has_num_steps()) o->num_steps = wire.num_steps().value();
  if (wire.has_max_curvature_per_m()) o->max_curvature_per_m = wire.max_curvature_per_m().value();
  if (wire.has_max_total_curvature_rad()) {
    o->max_total_curvature_rad = wire.max_total_curvature_rad().value();
  }
  if (wire.has_min_step_m()) o->min_step_m = wire.min_step_m().value();
  if (wire.has_max_step_m()) o->max_step_m = wire.max_step_m().value();
  if (wire.has_radius_m()) o->radius_m = wire.radius_m().value();
  if (wire.has_safety_margin_m()) o->safety_margin_m = wire.safety_margin_m().value();
  if (wire.has_check_distance_m()) o->check_distance_m = wire.check_distance_m().value();
  if (wire.has_length_weight()) o->length_weight = wire.length_weight().value();
  if (wire.has_twist_weight()) o->twist_weight = wire.twist_weight().value();
  if (wire.has_clearance_weight()) o->clearance_weight = wire.clearance_weight().value();
  if (wire.has_max_attempts()) o->max_attempts = wire.max_attempts().value();
}

// The request field of an engine field path: needles run from the entry to
// their target, channels from their target to the entry.
std::string WireField(const std::string& field, bool channels) {
  static const std::regex curve(R"(curves\[(\d+)\]\.(start|goal|start_direction))");
  std::smatch m;
  if (std::regex_match(field, m, curve)) {
    const std::string target = fmt::format("targets[{}]", m[1].str());
    if (m[2] == "start_direction") return target + ".arrival_direction";
    return (m[2] == "start") == channels ? target : "entry";
  }
  if (field == "curves") return "targets";
  if (field == "options.sco") return "options";
  return field;  // options.* are spelled alike
}

}  // namespace

StatusOr<BuiltinNeedleObstacles> BuiltinNeedleSceneOf(v1::BuiltinNeedleScene name) {
  switch (name) {
    case v1::BUILTIN_NEEDLE_SCENE_PELVIS: {
      needle::PelvisScene pelvis = needle::MakePelvisScene();
      return BuiltinNeedleObstacles{std::move(pelvis.scene), pelvis.entry};
    }
    case v1::BUILTIN_NEEDLE_SCENE_IMPLANT: {
      needle::ImplantScene implant = needle::MakeImplantScene();
      return BuiltinNeedleObstacles{std::move(implant.scene), implant.base};
    }
    default:
      return InvalidField(
          "builtin_scene", "UNKNOWN_BUILTIN_SCENE",
          fmt::format("builtin_scene = {}; must be PELVIS or IMPLANT", static_cast<int>(name)));
  }
}

StatusOr<NeedleProblem> FromProto(const v1::PlanNeedlesRequest& request,
                                  const needle::BoxZone* default_entry) {
  NeedleProblem problem;
  bool channels = false;
  switch (request.kind()) {
    case v1::NEEDLE_PROBLEM_KIND_SINGLE_NEEDLE:
      if (request.targets_size() != 1) {
        return InvalidField(
            "targets", "TARGET_COUNT_MISMATCH",
            fmt::format("targets: {} given; a single needle has one", request.targets_size()));
      }
      problem.options = needle::PelvisNeedleOptions();
      break;
    case v1::NEEDLE_PROBLEM_KIND_SEQUENTIAL_NEEDLES:
      problem.sequential = true;
      problem.options = needle::PelvisNeedleOptions();
      break;
    case v1::NEEDLE_PROBLEM_KIND_CHANNEL_LAYOUT:
      channels = true;
      problem.options = needle::ChannelOptions();
      break;
    default:
      return InvalidField("kind", "UNKNOWN_PROBLEM_KIND",
                          fmt::format("kind = {}; must be SINGLE_NEEDLE, SEQUENTIAL_NEEDLES or "
                                      "CHANNEL_LAYOUT",
                                      static_cast<int>(request.kind())));
  }
  switch (request.method()) {
    case v1::NEEDLE_METHOD_UNSPECIFIED:
    case v1::NEEDLE_METHOD_SHOOTING:
      problem.options.method = needle::Method::kShooting;
      break;
    case v1::NEEDLE_METHOD_COLLOCATION:
      problem.options.method = needle::Method::kCollocation;
      break;
    default:
      return InvalidField("method", "UNKNOWN_NEEDLE_METHOD",
                          fmt::format("method = {}; must be SHOOTING or COLLOCATION",
                                      static_cast<int>(request.method())));
  }
  Apply(request.options(), &problem.options);
  if (request.seed() != 0) problem.options.seed = request.seed();

  needle::BoxZone entry;
  if (request.has_entry()) {
    entry = {Vector(request.entry().center_m()), Vector(request.entry().size_m())};
  } else if (default_entry != nullptr) {
    entry = *default_entry;
  } else {
    return InvalidField("entry", "MISSING_ENTRY",
                        "entry: required unless builtin_scene names a scene that has one");
  }
  // The engine's scenes define the target spheres' default radii.
  needle::PelvisScene needles;
  needles.entry = entry;
  needle::ImplantScene implant;
  implant.base = entry;
  for (int i = 0; i < request.targets_size(); ++i) {
    const v1::NeedleTarget& target = request.targets(i);
    const Eigen::Vector3d center = Vector(target.center_m());
    needle::CurveSpec spec;
    if (channels) {
      // Planned backwards: the channel leaves its target against the arrival.
      const Eigen::Vector3d arrival = Vector(target.arrival_direction());
      spec = needle::ImplantChannel(implant, center, -arrival);
      if (!target.has_arrival_direction()) spec.start_direction.reset();
    } else {
      if (target.has_arrival_direction()) {
        const std::string field = fmt::format("targets[{}].arrival_direction", i);
        return InvalidField(field, "DIRECTION_NOT_FOR_NEEDLES",
                            fmt::format("{}: only channels (CHANNEL_LAYOUT) have an arrival "
                                        "direction; a needle's follows from its entry",
                                        field));
      }
      spec = needle::PelvisNeedle(needles, center);
    }
    if (target.radius_m() != 0) {
      std::get<needle::SphereZone>(channels ? spec.start : spec.goal).radius_m = target.radius_m();
    }
    problem.curves.push_back(std::move(spec));
  }
  if (Status valid = needle::ValidateNeedleRequest(problem.curves, problem.options); !valid.ok()) {
    return WithField(valid, WireField(FieldOf(valid), channels));
  }
  return problem;
}

StatusOr<needle::NeedlePlan> PlanNeedles(const needle::NeedleScene& scene,
                                         const NeedleProblem& problem) {
  if (problem.sequential) return needle::PlanSequentially(scene, problem.curves, problem.options);
  return needle::PlanJointly(scene, problem.curves, problem.options);
}

void ToProto(const needle::NeedlePlan& plan, v1::PlanNeedlesResponse* out) {
  for (const needle::CurveResult& r : plan.curves) {
    v1::NeedleCurve* curve = out->add_curves();
    for (const Eigen::Isometry3d& X : r.poses) {
      v1::Pose* pose = curve->add_poses();
      const Eigen::Vector3d p = X.translation();
      const Eigen::Quaterniond q(X.rotation());
      pose->mutable_position_m()->set_x(p.x());
      pose->mutable_position_m()->set_y(p.y());
      pose->mutable_position_m()->set_z(p.z());
      pose->mutable_orientation()->set_x(q.x());
      pose->mutable_orientation()->set_y(q.y());
      pose->mutable_orientation()->set_z(q.z());
      pose->mutable_orientation()->set_w(q.w());
    }
    curve->set_step_m(r.step_m);
    curve->mutable_twist_rad()->Add(r.twist_rad.begin(), r.twist_rad.end());
    curve->mutable_curvature_per_m()->Add(r.curvature_per_m.begin(), r.curvature_per_m.end());
    curve->set_path_length_m(r.path_length_m);
    curve->set_twist_cost(r.twist_cost);
    curve->set_total_curvature_rad(r.total_curvature_rad);
    curve->set_clearance_m(r.clearance_m);
    curve->set_nearest(r.nearest);
    curve->set_collision_free(r.collision_free);
    curve->set_start_reached(r.start_reached);
    curve->set_goal_reached(r.goal_reached);
    curve->set_within_limits(r.within_limits);
    curve->set_success(r.success);
  }
  out->set_success(plan.success);
  out->set_attempt_count(plan.attempts);
  out->set_termination(ToProto(plan.termination));
  out->set_message(plan.message);
  out->set_iteration_count(plan.sco_iterations);
}

}  // namespace trajopt::server
