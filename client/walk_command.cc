#include "client/walk_command.h"

#include <fmt/format.h>
#include <google/protobuf/text_format.h>
#include <google/protobuf/util/json_util.h>
#include <google/protobuf/util/time_util.h>

#include <limits>

#include "bench/atlas_walks.h"
#include "engine/collision/robot_geometry.h"
#include "engine/io/text_file.h"
#include "engine/kinematics/robot_model.h"
#include "server/convert.h"
#include "server/humanoid_convert.h"

namespace trajopt::client {
namespace {

using google::protobuf::util::TimeUtil;

double Seconds(const google::protobuf::Duration& d) {
  return TimeUtil::DurationToNanoseconds(d) * 1e-9;
}

StatusOr<std::shared_ptr<const kinematics::RobotModel>> LoadWalker(const WalkFlags& flags) {
  TRAJOPT_ASSIGN_OR_RETURN(
      const kinematics::RobotSource source,
      kinematics::RobotSourceFromFiles(flags.robot, flags.srdf, flags.package_paths));
  return kinematics::RobotModel::Load(source, {.base = kinematics::BaseJoint::kFloating});
}

StatusOr<v1::PlanWalkRequest> ReadWalkRequest(const std::string& path) {
  TRAJOPT_ASSIGN_OR_RETURN(const std::string text, io::ReadTextFile(path));
  v1::PlanWalkRequest request;
  if (path.size() >= 5 && path.compare(path.size() - 5, 5, ".json") == 0) {
    if (auto parsed = google::protobuf::util::JsonStringToMessage(text, &request); !parsed.ok()) {
      return absl::InvalidArgumentError(
          fmt::format("{}: not a PlanWalkRequest in JSON: {}", path, parsed.ToString()));
    }
  } else if (!google::protobuf::TextFormat::ParseFromString(text, &request)) {
    return absl::InvalidArgumentError(
        fmt::format("{}: not a PlanWalkRequest in protobuf text format", path));
  }
  return request;
}

// An inline scene in the world frame, as the server's registry poses it.
StatusOr<collision::Scene> InlineScene(const v1::PlanWalkRequest& request) {
  if (!request.has_inline_scene()) return collision::Scene{};
  const v1::Scene& wire = request.inline_scene();
  if (!wire.frame().robot_id().empty() || !wire.frame().link().empty()) {
    return absl::InvalidArgumentError("an inline scene in a robot link's frame needs --server");
  }
  return server::SceneFromProto(wire.objects(), Eigen::Isometry3d::Identity(), "inline_scene.");
}

}  // namespace

CLI::App* AddWalkCommand(CLI::App& app, WalkFlags* flags) {
  CLI::App* walk = app.add_subcommand(
      "walk", "plan a statically stable humanoid walk (Sec. VII-A of the paper)");
  walk->add_option("--robot", flags->robot, "URDF (loaded with a floating base)")
      ->required()
      ->check(CLI::ExistingFile);
  walk->add_option("--srdf", flags->srdf, "SRDF")->required()->check(CLI::ExistingFile);
  walk->add_option("--package-path", flags->package_paths,
                   "a folder below which package:// URIs find their packages (repeatable)")
      ->check(CLI::ExistingDirectory);
  auto* request = walk->add_option("--request", flags->request,
                                   "PlanWalkRequest as protobuf JSON (.json) or text format")
                      ->check(CLI::ExistingFile);
  auto* fig8 = walk->add_flag("--fig8", flags->fig8,
                              "the paper's Fig. 8 walk of the Atlas (../shared/robots/atlas_v3)");
  request->excludes(fig8);
  walk->add_option("--phases", flags->phases, "--fig8: plan only its first N phases")
      ->needs(fig8)
      ->check(CLI::PositiveNumber);
  walk->add_flag("--print-request", flags->print_request,
                 "print the PlanWalkRequest as JSON instead of planning it");
  walk->add_flag("--json", flags->json, "print the PlanWalkResponse as JSON");
  walk->add_option("--csv", flags->csv, "write the timed trajectory as CSV to FILE");
  return walk;
}

StatusOr<v1::PlanWalkRequest> WalkRequestOf(const WalkFlags& flags) {
  if (!flags.fig8) {
    if (flags.request.empty()) return absl::InvalidArgumentError("walk: give --request or --fig8");
    return ReadWalkRequest(flags.request);
  }
  TRAJOPT_ASSIGN_OR_RETURN(std::shared_ptr<const kinematics::RobotModel> model, LoadWalker(flags));
  if (model->FindGroup("whole_body") == nullptr || !model->FindLink("l_foot") ||
      !model->FindLink("r_foot")) {
    return absl::InvalidArgumentError(fmt::format(
        "--fig8 walks the Atlas (its whole_body group, l_foot and r_foot); {} is robot '{}'",
        flags.robot, model->name()));
  }
  bench::AtlasWalk walk = bench::Fig8Walk(*model);
  if (flags.phases > 0 && static_cast<size_t>(flags.phases) < walk.request.phases.size()) {
    walk.request.phases.resize(static_cast<size_t>(flags.phases));
  }
  v1::PlanWalkRequest request;
  request.set_request_id(walk.name);
  ToProto(walk.request, *model, &request);
  ToProto(walk.scene, request.mutable_inline_scene()->mutable_objects());
  return request;
}

StatusOr<v1::RegisterRobotRequest> WalkRobotRequest(const WalkFlags& flags) {
  TRAJOPT_ASSIGN_OR_RETURN(v1::RegisterRobotRequest request,
                           RobotRequestFromFiles(flags.robot, flags.srdf, flags.package_paths));
  request.set_base_joint_type(v1::BASE_JOINT_TYPE_FLOATING);
  return request;
}

StatusOr<v1::PlanWalkResponse> PlanWalkInProcess(const WalkFlags& flags,
                                                 const v1::PlanWalkRequest& request) {
  if (request.has_scene()) return absl::InvalidArgumentError("a stored scene needs --server");
  TRAJOPT_ASSIGN_OR_RETURN(std::shared_ptr<const kinematics::RobotModel> model, LoadWalker(flags));
  TRAJOPT_ASSIGN_OR_RETURN(std::shared_ptr<const collision::RobotGeometry> robot,
                           collision::RobotGeometry::Build(model));
  // No joint_limits.yaml: every joint's acceleration limit is the default,
  // as for a robot registered without one.
  const Eigen::VectorXd max_acceleration =
      Eigen::VectorXd::Constant(model->num_dofs(), std::numeric_limits<double>::quiet_NaN());
  TRAJOPT_ASSIGN_OR_RETURN(const planning::HumanoidRequest walk,
                           server::FromProto(request, *model, max_acceleration));
  TRAJOPT_RETURN_IF_ERROR(server::ValidateWalk(*model, walk, request));
  TRAJOPT_ASSIGN_OR_RETURN(const collision::Scene obstacles, InlineScene(request));
  TRAJOPT_ASSIGN_OR_RETURN(std::shared_ptr<const planning::PreparedScene> scene,
                           planning::PreparedScene::Build(obstacles));
  TRAJOPT_ASSIGN_OR_RETURN(const planning::HumanoidResult result,
                           planning::PlanHumanoid(*robot, *scene, walk));
  v1::PlanWalkResponse response;
  response.set_request_id(request.request_id());
  server::ToProto(result, &response);
  return response;
}

std::string WalkSummary(const v1::PlanWalkResponse& response) {
  std::string text = fmt::format(
      "{:<20} {:>7} {:>9} {:>7} {:>10} {:>11} {:>10} {:>5} {:>8} "
      "{:>8} {:>8}  {}\n",
      "phase", "success", "coll_free", "limits", "hold_mm", "depth_mm", "target", "iters", "plan_s",
      "start_s", "dur_s", "termination");
  for (const v1::WalkPhaseResult& p : response.phases()) {
    text += fmt::format(
        "{:<20} {:>7} {:>9} {:>7} {:>10.3f} {:>11.2f} {:>10.2e} {:>5} {:>8.3f} {:>8.3f} {:>8.3f}  "
        "{}\n",
        p.name(), p.success() ? "yes" : "no", p.collision_free() ? "yes" : "no",
        p.within_limits() ? "yes" : "no", p.hold_error_m() * 1e3, p.min_stability_depth_m() * 1e3,
        p.target_error(), p.iteration_count(), Seconds(p.wall_time()), Seconds(p.start_time()),
        Seconds(p.duration()), v1::Termination_Name(p.termination()));
  }
  text +=
      fmt::format("success: {}  phases: {}  points: {}  duration_s: {:.3f}  plan_time_s: {:.3f}\n",
                  response.success() ? "yes" : "no", response.phases_size(),
                  response.trajectory().points_size(), Seconds(response.duration()),
                  Seconds(response.timings().total_time()));
  return text;
}

std::string WalkCsv(const v1::PlanWalkResponse& response) {
  std::string csv = "time_s";
  for (const std::string& name : response.trajectory().joint_names()) csv += "," + name;
  csv += "\n";
  for (const v1::TrajectoryPoint& point : response.trajectory().points()) {
    csv += fmt::format("{:.9g}", Seconds(point.time_from_start()));
    for (const double q : point.positions()) csv += fmt::format(",{:.9g}", q);
    csv += "\n";
  }
  return csv;
}

}  // namespace trajopt::client
