#include "client/needle_command.h"

#include <fmt/format.h>

#include <chrono>
#include <map>
#include <optional>
#include <sstream>
#include <stdexcept>

#include <google/protobuf/util/time_util.h>

#include "engine/needle/planner.h"
#include "server/needle_convert.h"

namespace trajopt::client {
namespace {

using google::protobuf::util::TimeUtil;

// "1,2,3" as `count` numbers; INVALID_ARGUMENT naming the flag otherwise.
StatusOr<std::vector<double>> Numbers(const std::string& text, size_t min_count, size_t max_count,
                                      const std::string& flag) {
  std::vector<double> values;
  std::stringstream in(text);
  std::string item;
  while (std::getline(in, item, ',')) {
    try {
      size_t used = 0;
      values.push_back(std::stod(item, &used));
      if (used != item.size()) throw std::invalid_argument(item);
    } catch (const std::exception&) {
      return absl::InvalidArgumentError(
          fmt::format("{} {}: '{}' is not a number", flag, text, item));
    }
  }
  if (values.size() < min_count || values.size() > max_count) {
    return absl::InvalidArgumentError(
        fmt::format("{} {}: expected {} numbers", flag, text,
                    min_count == max_count ? fmt::format("{}", min_count)
                                           : fmt::format("{} to {}", min_count, max_count)));
  }
  return values;
}

void SetVector(const std::vector<double>& v, size_t offset, v1::Vector3* out) {
  out->set_x(v[offset]);
  out->set_y(v[offset + 1]);
  out->set_z(v[offset + 2]);
}

const std::map<std::string, v1::NeedleProblemKind> kKinds = {
    {"single", v1::NEEDLE_PROBLEM_KIND_SINGLE_NEEDLE},
    {"sequential", v1::NEEDLE_PROBLEM_KIND_SEQUENTIAL_NEEDLES},
    {"channels", v1::NEEDLE_PROBLEM_KIND_CHANNEL_LAYOUT}};
const std::map<std::string, v1::NeedleMethod> kMethods = {
    {"shooting", v1::NEEDLE_METHOD_SHOOTING}, {"collocation", v1::NEEDLE_METHOD_COLLOCATION}};
const std::map<std::string, v1::BuiltinNeedleScene> kScenes = {
    {"pelvis", v1::BUILTIN_NEEDLE_SCENE_PELVIS},
    {"implant", v1::BUILTIN_NEEDLE_SCENE_IMPLANT},
    {"none", v1::BUILTIN_NEEDLE_SCENE_UNSPECIFIED}};

template <typename T>
std::vector<std::string> Keys(const std::map<std::string, T>& map) {
  std::vector<std::string> keys;
  for (const auto& [key, value] : map) keys.push_back(key);
  return keys;
}

}  // namespace

CLI::App* AddNeedleCommand(CLI::App& app, NeedleFlags* flags) {
  CLI::App* needle = app.add_subcommand(
      "needle", "plan steerable needles or a channel layout (Sec. VIII of the paper)");
  needle->add_option("--kind", flags->kind, "single, sequential or channels")
      ->check(CLI::IsMember(Keys(kKinds)))
      ->capture_default_str();
  needle->add_option("--method", flags->method, "shooting or collocation")
      ->check(CLI::IsMember(Keys(kMethods)))
      ->capture_default_str();
  needle->add_option("--scene", flags->scene, "built-in obstacles: pelvis, implant or none")
      ->check(CLI::IsMember(Keys(kScenes)))
      ->capture_default_str();
  needle->add_option("--seed", flags->seed, "seed of the perturbed re-initializations (0: 1)");
  needle->add_option("--target", flags->targets, "X,Y,Z[,RADIUS] in m (repeatable)")->required();
  needle->add_option("--arrival", flags->arrivals,
                     "channels: DX,DY,DZ the catheter arrives along, one per --target");
  needle->add_option("--entry", flags->entry,
                     "CX,CY,CZ,SX,SY,SZ: the entry box in m (default: the scene's)");
  needle->add_option("--steps", flags->steps, "T (default: 10)");
  needle->add_option("--max-curvature", flags->max_curvature_per_m,
                     "kappa_max in 1/m (default: 12.5 needles, 100 channels)");
  needle->add_option("--max-attempts", flags->max_attempts, "initializations (default: 5)");
  needle->add_flag("--json", flags->json, "print the PlanNeedlesResponse as JSON");
  return needle;
}

StatusOr<v1::PlanNeedlesRequest> NeedleRequestOf(const NeedleFlags& flags) {
  v1::PlanNeedlesRequest request;
  request.set_kind(kKinds.at(flags.kind));
  request.set_method(kMethods.at(flags.method));
  if (const v1::BuiltinNeedleScene scene = kScenes.at(flags.scene);
      scene != v1::BUILTIN_NEEDLE_SCENE_UNSPECIFIED) {
    request.set_builtin_scene(scene);
  }
  request.set_seed(flags.seed);
  if (!flags.arrivals.empty() && flags.arrivals.size() != flags.targets.size()) {
    return absl::InvalidArgumentError(
        fmt::format("--arrival: {} given for {} targets; give one per target or none",
                    flags.arrivals.size(), flags.targets.size()));
  }
  for (size_t i = 0; i < flags.targets.size(); ++i) {
    TRAJOPT_ASSIGN_OR_RETURN(std::vector<double> t, Numbers(flags.targets[i], 3, 4, "--target"));
    v1::NeedleTarget* target = request.add_targets();
    SetVector(t, 0, target->mutable_center_m());
    if (t.size() == 4) target->set_radius_m(t[3]);
    if (!flags.arrivals.empty()) {
      TRAJOPT_ASSIGN_OR_RETURN(std::vector<double> a,
                               Numbers(flags.arrivals[i], 3, 3, "--arrival"));
      SetVector(a, 0, target->mutable_arrival_direction());
    }
  }
  if (!flags.entry.empty()) {
    TRAJOPT_ASSIGN_OR_RETURN(std::vector<double> e, Numbers(flags.entry, 6, 6, "--entry"));
    SetVector(e, 0, request.mutable_entry()->mutable_center_m());
    SetVector(e, 3, request.mutable_entry()->mutable_size_m());
  }
  v1::NeedleOptions* options = request.mutable_options();
  if (flags.steps != 0) options->mutable_num_steps()->set_value(flags.steps);
  if (flags.max_curvature_per_m != 0) {
    options->mutable_max_curvature_per_m()->set_value(flags.max_curvature_per_m);
  }
  if (flags.max_attempts != 0) options->mutable_max_attempts()->set_value(flags.max_attempts);
  return request;
}

StatusOr<v1::PlanNeedlesResponse> PlanNeedlesInProcess(const v1::PlanNeedlesRequest& request) {
  using Clock = std::chrono::steady_clock;
  collision::Scene obstacles;
  std::optional<server::BuiltinNeedleObstacles> builtin;
  switch (request.obstacles_case()) {
    case v1::PlanNeedlesRequest::kBuiltinScene: {
      TRAJOPT_ASSIGN_OR_RETURN(builtin, server::BuiltinNeedleSceneOf(request.builtin_scene()));
      obstacles = builtin->scene;
      break;
    }
    case v1::PlanNeedlesRequest::OBSTACLES_NOT_SET:
      break;
    default:
      return absl::InvalidArgumentError("stored and inline scenes need --server");
  }
  TRAJOPT_ASSIGN_OR_RETURN(server::NeedleProblem problem,
                           server::FromProto(request, builtin ? &builtin->entry : nullptr));
  const auto start = Clock::now();
  TRAJOPT_ASSIGN_OR_RETURN(needle::NeedleScene scene, needle::PrepareScene(std::move(obstacles)));
  const auto planned = Clock::now();
  TRAJOPT_ASSIGN_OR_RETURN(needle::NeedlePlan plan, server::PlanNeedles(scene, problem));
  v1::PlanNeedlesResponse response;
  server::ToProto(plan, &response);
  *response.mutable_timings()->mutable_prepare_time() = TimeUtil::NanosecondsToDuration(
      std::chrono::duration_cast<std::chrono::nanoseconds>(planned - start).count());
  *response.mutable_timings()->mutable_plan_time() = TimeUtil::NanosecondsToDuration(
      std::chrono::duration_cast<std::chrono::nanoseconds>(Clock::now() - planned).count());
  return response;
}

std::string NeedleSummary(const v1::PlanNeedlesResponse& response) {
  std::string text;
  for (int i = 0; i < response.curves_size(); ++i) {
    const v1::NeedleCurve& c = response.curves(i);
    text += fmt::format(
        "curve {}: success: {}  collision_free: {}  path_length_m: {:.4f}  twist_cost: {:.4f}  "
        "total_curvature_rad: {:.3f}  clearance_m: {:.4f} ({})\n",
        i, c.success() ? "yes" : "no", c.collision_free() ? "yes" : "no", c.path_length_m(),
        c.twist_cost(), c.total_curvature_rad(), c.clearance_m(), c.nearest());
  }
  text += fmt::format(
      "success: {}  attempts: {}  iterations: {}  termination: {}  plan_time_s: {:.3f}\n",
      response.success() ? "yes" : "no", response.attempt_count(), response.iteration_count(),
      v1::Termination_Name(response.termination()),
      TimeUtil::DurationToNanoseconds(response.timings().plan_time()) * 1e-9);
  return text;
}

}  // namespace trajopt::client
