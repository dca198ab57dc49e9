// trajopt: the command-line client.
//
//   trajopt --server ADDR robots add URDF [--srdf SRDF] [--joint-limits joint_limits.yaml]
//           [--package-path DIR ...]
//   trajopt --server ADDR robots list [--json] | show ROBOT_ID | rm ROBOT_ID
//   trajopt --server ADDR scenes push SCENE.yaml [--id ID]
//   trajopt --server ADDR scenes list [--json] | show SCENE_ID | rm SCENE_ID
//   trajopt [--server ADDR] plan --robot URDF --srdf SRDF --scene S.yaml --request R.yaml
//           [--planner trajopt|trajopt-multi] [--joint-limits joint_limits.yaml] [--json]
//           [--package-path DIR ...] [--html FILE]
//   trajopt [--server ADDR] cell plan CELL.yaml [--json]
//   trajopt [--server ADDR] needle --target X,Y,Z ... [--kind ...] [--json] (needle_command.h)
//   trajopt [--server ADDR] walk --robot URDF --srdf SRDF (--request WALK.json | --fig8)
//           [--json] [--csv FILE] (walk_command.h)
//   trajopt --server ADDR health
//
// Without --server, `plan` runs the engine in-process. With it, `plan`
// registers the robot (idempotent: its id is a content hash) and plans in the
// stored scene whose id is the scene file's content hash (as `scenes push`
// stores it without --id) when the server has it, else with the scene
// inline: it stores nothing per call. `show` prints the server's JSON.
// --server may be given several times: calls are balanced over the servers
// (round_robin).
// --tls-ca (or --tls) talks TLS, --tls-cert/--tls-key add a client
// certificate, --token (better: TRAJOPT_TOKEN) a bearer token.
// Exit codes: 0 done (for plan: success), 1 error (the status code and reason
// are printed), 2 usage, 3 plan ran but did not succeed.

#include <unistd.h>

#include <google/protobuf/util/json_util.h>
#include <CLI/CLI.hpp>
#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <map>
#include <nlohmann/json.hpp>

#include "client/client.h"
#include "client/html_export.h"
#include "client/needle_command.h"
#include "client/walk_command.h"
#include "engine/io/cell_loader.h"
#include "engine/io/moveit_yaml.h"
#include "engine/io/text_file.h"
#include "server/convert.h"

namespace {

using trajopt::Status;
using trajopt::StatusOr;
namespace v1 = trajopt::v1;

int Fail(const Status& status) {
  std::string reason = trajopt::ReasonOf(status);
  std::cerr << "trajopt: " << absl::StatusCodeToString(status.code())
            << (reason.empty() ? "" : " [" + reason + "]") << ": " << status.message() << "\n";
  return 1;
}

trajopt::sco::Termination FromProto(v1::Termination termination) {
  using trajopt::sco::Termination;
  switch (termination) {
    case v1::TERMINATION_CONVERGED:
      return Termination::kConverged;
    case v1::TERMINATION_PENALTY_LIMIT:
      return Termination::kPenaltyLimit;
    case v1::TERMINATION_TIME_LIMIT:
      return Termination::kTimeLimit;
    case v1::TERMINATION_QP_FAILURE:
      return Termination::kQpFailure;
    case v1::TERMINATION_CANCELLED:
      return Termination::kCancelled;
    default:
      return Termination::kIterationLimit;
  }
}

std::string Stem(const std::string& path) { return std::filesystem::path(path).stem().string(); }

struct PlanFlags {
  std::string robot, srdf, scene, request, planner = "trajopt-multi";
  std::string joint_limits;                // MoveIt joint_limits.yaml; empty: none
  std::vector<std::string> package_paths;  // where package:// URIs are looked for
  bool json = false;
  std::string html;  // --html: the standalone viewer page of the result
};

// The fields the benchmark runner writes per problem, plus the trajectory.
nlohmann::json ToJson(const PlanFlags& flags, const v1::PlanResult& result) {
  nlohmann::json out;
  out["scene"] = Stem(flags.scene);
  out["problem"] = Stem(flags.request);
  out["planner"] = flags.planner;
  out["success"] = result.success();
  out["collision_free"] = result.collision_free();
  const auto& total = result.timings().total_time();
  out["time_s"] = total.seconds() + total.nanos() * 1e-9;
  out["path_length_rad"] = result.path_length_rad();
  out["path_length_m"] = result.path_length_m();
  out["iterations"] = result.iteration_count();
  out["termination"] = trajopt::sco::ToString(FromProto(result.termination()));
  out["joint_names"] = std::vector<std::string>(result.trajectory().joint_names().begin(),
                                                result.trajectory().joint_names().end());
  auto seconds = [](const google::protobuf::Duration& d) { return d.seconds() + d.nanos() * 1e-9; };
  nlohmann::json points = nlohmann::json::array(), times = nlohmann::json::array(),
                 velocities = nlohmann::json::array(), accelerations = nlohmann::json::array();
  for (const auto& point : result.trajectory().points()) {
    points.push_back(std::vector<double>(point.positions().begin(), point.positions().end()));
    velocities.push_back(std::vector<double>(point.velocities().begin(), point.velocities().end()));
    accelerations.push_back(
        std::vector<double>(point.accelerations().begin(), point.accelerations().end()));
    times.push_back(seconds(point.time_from_start()));
  }
  out["trajectory"] = std::move(points);
  out["time_from_start_s"] = std::move(times);
  out["velocities"] = std::move(velocities);
  out["accelerations"] = std::move(accelerations);
  out["duration_s"] = seconds(result.duration());
  // Over the server: which scene the plan saw ("stored" with its id and
  // version, or "inline").
  if (result.scene().source() != v1::SCENE_SOURCE_UNSPECIFIED) {
    std::string source = v1::SceneSource_Name(result.scene().source()).substr(13);
    std::transform(source.begin(), source.end(), source.begin(),
                   [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
    out["scene_source"] = source;
    if (result.scene().source() == v1::SCENE_SOURCE_STORED) {
      out["scene_id"] = result.scene().scene_id();
      out["scene_version"] = result.scene().version();
    }
  }
  return out;
}

int Report(const PlanFlags& flags, const v1::PlanResult& result) {
  if (!flags.html.empty()) {
    Status written = trajopt::client::WritePlanHtml(
        flags.html, {flags.robot, flags.srdf, flags.scene, flags.package_paths}, result);
    if (!written.ok()) return Fail(written);
  }
  nlohmann::json json = ToJson(flags, result);
  if (flags.json) {
    std::cout << json.dump() << "\n";
  } else {
    std::cout << "success: " << (result.success() ? "yes" : "no")
              << "  collision_free: " << (result.collision_free() ? "yes" : "no")
              << "  termination: " << json["termination"].get<std::string>()
              << "  iterations: " << result.iteration_count()
              << "  path_length_rad: " << result.path_length_rad();
    // Only groups that translate (a base, a prismatic joint) travel metres.
    if (result.path_length_m() > 0) std::cout << "  path_length_m: " << result.path_length_m();
    std::cout << "  duration_s: " << json["duration_s"].get<double>()
              << "  time_s: " << json["time_s"].get<double>() << "\n";
    if (!result.message().empty()) std::cout << result.message() << "\n";
  }
  return result.success() ? 0 : 3;
}

StatusOr<trajopt::planning::PlanRequest> LoadProblem(const PlanFlags& flags,
                                                     const trajopt::kinematics::RobotModel& model) {
  TRAJOPT_ASSIGN_OR_RETURN(auto motion, trajopt::io::LoadMotionPlanRequestYaml(flags.request));
  TRAJOPT_ASSIGN_OR_RETURN(auto request, trajopt::io::ToPlanRequest(
                                             motion, model, trajopt::io::FileName(flags.request)));
  request.init = flags.planner == "trajopt" ? trajopt::planning::InitKind::kStraightLine
                                            : trajopt::planning::InitKind::kMultiInit;
  if (!flags.joint_limits.empty()) {
    TRAJOPT_ASSIGN_OR_RETURN(std::string yaml, trajopt::io::ReadTextFile(flags.joint_limits));
    TRAJOPT_ASSIGN_OR_RETURN(Eigen::VectorXd limits,
                             trajopt::io::ParseJointLimitsYaml(yaml, model, flags.joint_limits));
    request.timing.max_acceleration =
        trajopt::planning::GroupAccelerationLimits(limits, model.FindGroup(request.group)->dofs);
  }
  return request;
}

StatusOr<std::shared_ptr<const trajopt::kinematics::RobotModel>> LoadRobot(const PlanFlags& flags) {
  TRAJOPT_ASSIGN_OR_RETURN(auto source, trajopt::kinematics::RobotSourceFromFiles(
                                            flags.robot, flags.srdf, flags.package_paths));
  return trajopt::kinematics::RobotModel::Load(source);
}

int PlanInProcess(const PlanFlags& flags) {
  auto model = LoadRobot(flags);
  if (!model.ok()) return Fail(model.status());
  auto scene = trajopt::io::LoadPlanningSceneYaml(flags.scene);
  if (!scene.ok()) return Fail(scene.status());
  auto request = LoadProblem(flags, **model);
  if (!request.ok()) return Fail(request.status());
  auto geometry = trajopt::collision::RobotGeometry::Build(*model);
  if (!geometry.ok()) return Fail(geometry.status());
  const trajopt::planning::Planner planner(*geometry);
  auto result = planner.Plan(*scene, *request);
  if (!result.ok()) return Fail(result.status());
  // The same JSON as over the wire: through the service's own conversion.
  v1::PlanResult wire;
  trajopt::server::ToProto(*result, &wire);
  return Report(flags, wire);
}

// One task of `trajopt cell plan --json`: the cell format's result entry
// (FORMAT.md section 3) plus collision_free and time_s.
nlohmann::json CellTaskJson(const std::string& robot, const std::string& group, double start_time_s,
                            const v1::PlanResult& result) {
  nlohmann::json task = ToJson(PlanFlags{}, result);
  for (const char* key : {"scene", "problem", "planner", "velocities", "accelerations"}) {
    task.erase(key);
  }
  task["robot"] = robot;
  task["group"] = group;
  task["start_time_s"] = start_time_s;
  return task;
}

int ReportCell(const nlohmann::json& tasks, bool json) {
  int failed = 0;
  for (const auto& task : tasks) failed += !task["success"].get<bool>();
  if (json) {
    std::cout << nlohmann::json{{"tasks", tasks}}.dump() << "\n";
  } else {
    for (const auto& task : tasks) {
      std::cout << task["robot"].get<std::string>() << " " << task["group"].get<std::string>()
                << " at " << task["start_time_s"].get<double>()
                << " s  success: " << (task["success"].get<bool>() ? "yes" : "no")
                << "  duration_s: " << task["duration_s"].get<double>()
                << "  time_s: " << task["time_s"].get<double>() << "\n";
    }
  }
  return failed == 0 ? 0 : 3;
}

int CellPlanInProcess(const std::string& path, bool json) {
  auto spec = trajopt::io::LoadCellYaml(path);
  if (!spec.ok()) return Fail(spec.status());
  for (const std::string& warning : spec->warnings) std::cerr << "trajopt: " << warning << "\n";
  auto cell = trajopt::io::BuildCell(*spec);
  if (!cell.ok()) return Fail(cell.status());
  nlohmann::json tasks = nlohmann::json::array();
  auto planned = trajopt::io::PlanCellTasks(
      &*cell, [&](int i, const trajopt::planning::CellTaskResult& result) {
        v1::PlanResult wire;
        trajopt::server::ToProto(result.plan, &wire);
        const auto& task = cell->tasks[i];
        tasks.push_back(CellTaskJson(task.robot, task.request.group, result.start_time_s, wire));
      });
  if (!planned.ok()) return Fail(planned.status());
  return ReportCell(tasks, json);
}

google::protobuf::Duration ToDuration(double seconds) {
  google::protobuf::Duration d;
  const auto ns = static_cast<int64_t>(std::llround(seconds * 1e9));
  d.set_seconds(ns / 1'000'000'000);
  d.set_nanos(static_cast<int32_t>(ns % 1'000'000'000));
  return d;
}

// The same tasks through the server: its robots registered, the cell
// created, each task planned and committed in one PlanInCell, the cell
// deleted at the end (a cell file is a run, not a cell to keep).
int CellPlanRemote(trajopt::client::Client& client, const std::string& path, bool json) {
  auto spec = trajopt::io::LoadCellYaml(path);
  if (!spec.ok()) return Fail(spec.status());
  for (const std::string& warning : spec->warnings) std::cerr << "trajopt: " << warning << "\n";
  std::vector<std::string> robot_ids;
  std::map<std::pair<std::string, std::string>, std::string> registered;  // files -> robot id
  for (const auto& robot : spec->robots) {
    std::string& id = registered[{robot.urdf_path, robot.srdf_path}];
    if (id.empty()) {
      auto request = trajopt::client::RobotRequestFromFiles(robot.urdf_path, robot.srdf_path);
      if (!request.ok()) return Fail(request.status());
      auto added = client.RegisterRobot(*request);
      if (!added.ok()) return Fail(added.status());
      id = added->robot_id();
    }
    robot_ids.push_back(id);
  }
  auto cell = client.CreateCell(trajopt::client::CellFromSpec(*spec, robot_ids));
  if (!cell.ok()) return Fail(cell.status());
  nlohmann::json tasks = nlohmann::json::array();
  for (size_t i = 0; i < spec->tasks.size(); ++i) {
    const auto& task = spec->tasks[i];
    v1::PlanInCellRequest request;
    request.set_cell_id(cell->cell_id());
    request.set_robot(task.robot);
    request.set_commit(true);
    request.mutable_plan()->set_group(task.group);
    auto* goal = request.mutable_plan()->mutable_goal()->mutable_joint()->mutable_state();
    for (const auto& [joint, value] : task.goal) {
      goal->add_joint_names(joint);
      goal->add_positions(value);
    }
    *request.mutable_start_time() = ToDuration(task.start_time_s);
    for (size_t j = i + 1; j < spec->tasks.size(); ++j) {
      if (spec->tasks[j].robot != task.robot) continue;
      *request.mutable_end_by() = ToDuration(spec->tasks[j].start_time_s);
      break;
    }
    auto planned = client.PlanInCell(request);
    if (!planned.ok()) {
      (void)client.DeleteCell(cell->cell_id());
      return Fail(planned.status());
    }
    tasks.push_back(CellTaskJson(task.robot, task.group, task.start_time_s, planned->result()));
  }
  if (Status deleted = client.DeleteCell(cell->cell_id()); !deleted.ok()) return Fail(deleted);
  return ReportCell(tasks, json);
}

int PlanRemote(trajopt::client::Client& client, const PlanFlags& flags) {
  auto model = LoadRobot(flags);  // to map the MoveIt request onto joint names
  if (!model.ok()) return Fail(model.status());
  auto robot_request =
      trajopt::client::RobotRequestFromFiles(flags.robot, flags.srdf, flags.package_paths);
  if (!robot_request.ok()) return Fail(robot_request.status());
  auto robot = client.RegisterRobot(*robot_request);
  if (!robot.ok()) return Fail(robot.status());
  auto scene = trajopt::client::SceneFromYaml(flags.scene);
  if (!scene.ok()) return Fail(scene.status());
  auto problem = LoadProblem(flags, **model);
  if (!problem.ok()) return Fail(problem.status());
  v1::PlanRequest request;
  trajopt::client::ToProto(*problem, **model, &request);
  request.set_robot_id(robot->robot_id());
  if (Status used = client.UseSceneForPlan(*scene, &request); !used.ok()) return Fail(used);
  const bool live = isatty(STDERR_FILENO) != 0;
  auto result = client.PlanStream(request, [live](const v1::IterationProgress& p) {
    if (live) {
      std::fprintf(stderr,
                   "\r\033[Kiteration %3d  penalty round %d  merit %-12.6g  violation %-10.3g",
                   p.iteration(), p.penalty_round(), p.merit(), p.max_violation());
    }
    return true;
  });
  if (live) std::fprintf(stderr, "\r\033[K");
  if (!result.ok()) return Fail(result.status());
  return Report(flags, *result);
}

int PrintJson(const google::protobuf::Message& message) {
  std::string json;
  google::protobuf::util::JsonPrintOptions options;
  options.add_whitespace = true;
  if (auto printed = google::protobuf::util::MessageToJsonString(message, &json, options);
      !printed.ok()) {
    return Fail(absl::InternalError(printed.ToString()));
  }
  std::cout << json;
  return 0;
}

// `needle`: on the server when `client` is set, else in process.
int Needle(const trajopt::client::NeedleFlags& flags, trajopt::client::Client* client) {
  auto request = trajopt::client::NeedleRequestOf(flags);
  if (!request.ok()) return Fail(request.status());
  auto response = client != nullptr ? client->PlanNeedles(*request)
                                    : trajopt::client::PlanNeedlesInProcess(*request);
  if (!response.ok()) return Fail(response.status());
  if (flags.json) {
    if (int printed = PrintJson(*response); printed != 0) return printed;
  } else {
    std::cout << trajopt::client::NeedleSummary(*response);
  }
  return response->success() ? 0 : 3;
}

// `walk`: on the server when `client` is set (the robot registered with a
// floating base), else in process.
int Walk(const trajopt::client::WalkFlags& flags, trajopt::client::Client* client) {
  auto request = trajopt::client::WalkRequestOf(flags);
  if (!request.ok()) return Fail(request.status());
  if (flags.print_request) return PrintJson(*request);
  StatusOr<v1::PlanWalkResponse> response = absl::UnknownError("not planned");
  if (client != nullptr) {
    auto robot_request = trajopt::client::WalkRobotRequest(flags);
    if (!robot_request.ok()) return Fail(robot_request.status());
    auto robot = client->RegisterRobot(*robot_request);
    if (!robot.ok()) return Fail(robot.status());
    request->set_robot_id(robot->robot_id());
    response = client->PlanWalk(*request);
  } else {
    response = trajopt::client::PlanWalkInProcess(flags, *request);
  }
  if (!response.ok()) return Fail(response.status());
  if (!flags.csv.empty()) {
    std::FILE* file = std::fopen(flags.csv.c_str(), "w");
    const std::string csv = trajopt::client::WalkCsv(*response);
    if (file == nullptr || std::fwrite(csv.data(), 1, csv.size(), file) != csv.size() ||
        std::fclose(file) != 0) {
      return Fail(absl::UnavailableError("cannot write --csv " + flags.csv));
    }
  }
  if (flags.json) {
    if (int printed = PrintJson(*response); printed != 0) return printed;
  } else {
    std::cout << trajopt::client::WalkSummary(*response);
  }
  return response->success() ? 0 : 3;
}

// `robots list`: one line per robot (id, name, DOFs, meshes, bytes), or the
// summaries as one JSON array.
int ListRobots(trajopt::client::Client& client, bool json) {
  auto robots = client.ListRobots();
  if (!robots.ok()) return Fail(robots.status());
  if (json) {
    nlohmann::json out = nlohmann::json::array();
    for (const v1::Robot& robot : *robots) {
      out.push_back({{"robot_id", robot.robot_id()},
                     {"name", robot.name()},
                     {"dof_count", robot.dof_count()},
                     {"mesh_count", robot.mesh_count()},
                     {"total_size_bytes", robot.total_size_bytes()}});
    }
    std::cout << out.dump() << "\n";
    return 0;
  }
  for (const v1::Robot& robot : *robots) {
    std::cout << robot.robot_id() << "  " << robot.name() << "  dofs " << robot.dof_count()
              << "  meshes " << robot.mesh_count() << "  bytes " << robot.total_size_bytes()
              << "\n";
  }
  return 0;
}

// `scenes list`: one line per scene (id, version, objects, frame).
int ListScenes(trajopt::client::Client& client, bool json) {
  auto scenes = client.ListScenes();
  if (!scenes.ok()) return Fail(scenes.status());
  if (json) {
    nlohmann::json out = nlohmann::json::array();
    for (const v1::Scene& scene : *scenes) {
      out.push_back({{"scene_id", scene.scene_id()},
                     {"version", scene.version()},
                     {"object_count", scene.object_count()},
                     {"frame_robot_id", scene.frame().robot_id()},
                     {"frame_link", scene.frame().link()}});
    }
    std::cout << out.dump() << "\n";
    return 0;
  }
  for (const v1::Scene& scene : *scenes) {
    std::cout << scene.scene_id() << "  version " << scene.version() << "  objects "
              << scene.object_count();
    if (!scene.frame().robot_id().empty()) {
      std::cout << "  frame " << scene.frame().robot_id() << "/" << scene.frame().link();
    }
    std::cout << "\n";
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"trajopt: plan robot trajectories (TrajOpt) in-process or on trajopt-server"};
  app.require_subcommand(1);
  std::vector<std::string> servers;
  double timeout_s = 60;
  app.add_option("--server", servers, "trajopt-server address host:port (repeatable)")
      ->envname("TRAJOPT_SERVER");
  app.add_option("--timeout-s", timeout_s, "deadline of each call")->capture_default_str();
  trajopt::client::ClientOptions options;
  app.add_flag("--tls", options.tls, "talk TLS, trusting the system's CA certificates");
  app.add_option("--tls-ca", options.tls_ca_file,
                 "talk TLS, trusting the PEM CA certificates in this file")
      ->envname("TRAJOPT_TLS_CA");
  app.add_option("--tls-cert", options.tls_cert_file,
                 "PEM client certificate, for a server with --tls-client-ca (with --tls-key)")
      ->envname("TRAJOPT_CLIENT_CERT");
  app.add_option("--tls-key", options.tls_key_file, "PEM private key of --tls-cert")
      ->envname("TRAJOPT_CLIENT_KEY");
  app.add_option("--tls-server-name", options.tls_server_name,
                 "the name the server's certificate must carry, if not the --server host")
      ->envname("TRAJOPT_TLS_SERVER_NAME");
  app.add_option("--token", options.token,
                 "bearer token, for a server with --tokens (prefer the environment variable: a "
                 "command line is visible to other users)")
      ->envname("TRAJOPT_TOKEN");

  auto* robots = app.add_subcommand("robots", "manage robots on the server");
  robots->require_subcommand(1);
  auto* robots_add = robots->add_subcommand("add", "register a URDF (with its meshes) and SRDF");
  std::string urdf, srdf, joint_limits;
  robots_add->add_option("URDF", urdf)->required()->check(CLI::ExistingFile);
  robots_add->add_option("--srdf", srdf)->check(CLI::ExistingFile);
  std::vector<std::string> package_paths;
  const char* kPackagePathHelp =
      "a folder below which package:// URIs find their packages by package.xml name, as "
      "ROS_PACKAGE_PATH (repeatable; the URDF's folder and its parents are searched first)";
  robots_add->add_option("--package-path", package_paths, kPackagePathHelp)
      ->check(CLI::ExistingDirectory);
  robots_add
      ->add_option("--joint-limits", joint_limits,
                   "MoveIt joint_limits.yaml: the acceleration limits that time the robot's plans")
      ->check(CLI::ExistingFile);

  bool list_json = false;
  std::string robot_id;
  auto* robots_list = robots->add_subcommand("list", "list the robots (summaries)");
  robots_list->add_flag("--json", list_json, "print them as one JSON array");
  auto* robots_show = robots->add_subcommand("show", "print a robot as JSON");
  robots_show->add_option("ROBOT_ID", robot_id)->required();
  auto* robots_rm = robots->add_subcommand("rm", "delete a robot");
  robots_rm->add_option("ROBOT_ID", robot_id)->required();

  auto* scenes = app.add_subcommand("scenes", "manage scenes on the server");
  scenes->require_subcommand(1);
  auto* scenes_push =
      scenes->add_subcommand("push", "create a scene from a MoveIt PlanningScene YAML");
  std::string scene_yaml, scene_id;
  scenes_push->add_option("SCENE", scene_yaml)->required()->check(CLI::ExistingFile);
  scenes_push->add_option(
      "--id", scene_id,
      "scene id (default: the content hash, which `plan --server` finds; pushing the same "
      "content again returns the stored scene)");
  auto* scenes_list = scenes->add_subcommand("list", "list the scenes (summaries)");
  scenes_list->add_flag("--json", list_json, "print them as one JSON array");
  auto* scenes_show = scenes->add_subcommand("show", "print a scene as JSON");
  scenes_show->add_option("SCENE_ID", scene_id)->required();
  auto* scenes_rm = scenes->add_subcommand("rm", "delete a scene");
  scenes_rm->add_option("SCENE_ID", scene_id)->required();

  auto* plan = app.add_subcommand("plan", "plan one MoveIt problem");
  PlanFlags flags;
  plan->add_option("--robot", flags.robot, "URDF")->required()->check(CLI::ExistingFile);
  plan->add_option("--srdf", flags.srdf, "SRDF")->required()->check(CLI::ExistingFile);
  plan->add_option("--package-path", flags.package_paths, kPackagePathHelp)
      ->check(CLI::ExistingDirectory);
  plan->add_option("--joint-limits", flags.joint_limits,
                   "MoveIt joint_limits.yaml: acceleration limits for this plan")
      ->check(CLI::ExistingFile);
  plan->add_option("--scene", flags.scene, "MoveIt PlanningScene YAML")
      ->required()
      ->check(CLI::ExistingFile);
  plan->add_option("--request", flags.request, "MoveIt MotionPlanRequest YAML")
      ->required()
      ->check(CLI::ExistingFile);
  plan->add_option("--planner", flags.planner, "trajopt (straight-line init) or trajopt-multi")
      ->check(CLI::IsMember({"trajopt", "trajopt-multi"}))
      ->capture_default_str();
  plan->add_flag("--json", flags.json, "print the result as one JSON object");
  plan->add_option("--html", flags.html,
                   "write the result as a standalone viewer page (three.js inlined) to FILE");

  auto* cell = app.add_subcommand("cell", "multi-robot cells");
  cell->require_subcommand(1);
  auto* cell_plan = cell->add_subcommand(
      "plan", "plan a cell file's tasks in order, committing each (prioritized planning)");
  std::string cell_yaml;
  bool cell_json = false;
  cell_plan->add_option("CELL", cell_yaml, "cell.yaml")->required()->check(CLI::ExistingFile);
  cell_plan->add_flag("--json", cell_json, "print {\"tasks\": [...]} as one JSON object");

  trajopt::client::NeedleFlags needle_flags;
  auto* needle = trajopt::client::AddNeedleCommand(app, &needle_flags);
  trajopt::client::WalkFlags walk_flags;
  auto* walk = trajopt::client::AddWalkCommand(app, &walk_flags);

  auto* health = app.add_subcommand("health", "ask the server's gRPC health service");
  CLI11_PARSE(app, argc, argv);

  if (plan->parsed() && servers.empty()) return PlanInProcess(flags);
  if (cell_plan->parsed() && servers.empty()) return CellPlanInProcess(cell_yaml, cell_json);
  if (needle->parsed() && servers.empty()) return Needle(needle_flags, nullptr);
  if (walk->parsed() && servers.empty()) return Walk(walk_flags, nullptr);
  if (servers.empty()) {
    std::cerr << "trajopt: this command needs --server ADDR\n";
    return 2;
  }
  options.addresses = servers;
  options.timeout = std::chrono::milliseconds(static_cast<long long>(timeout_s * 1e3));
  auto client = trajopt::client::Client::Connect(options);
  if (!client.ok()) return Fail(client.status());

  if (robots_add->parsed()) {
    auto request = trajopt::client::RobotRequestFromFiles(urdf, srdf, package_paths);
    if (!request.ok()) return Fail(request.status());
    if (!joint_limits.empty()) {
      auto yaml = trajopt::io::ReadTextFile(joint_limits);
      if (!yaml.ok()) return Fail(yaml.status());
      request->set_joint_limits_yaml(*yaml);
    }
    auto robot = (*client)->RegisterRobot(*request);
    if (!robot.ok()) return Fail(robot.status());
    std::cout << robot->robot_id() << "\n";
    return 0;
  }
  if (robots_list->parsed()) return ListRobots(**client, list_json);
  if (robots_show->parsed()) {
    auto robot = (*client)->GetRobot(robot_id);
    if (!robot.ok()) return Fail(robot.status());
    return PrintJson(*robot);
  }
  if (robots_rm->parsed()) {
    if (Status deleted = (*client)->DeleteRobot(robot_id); !deleted.ok()) return Fail(deleted);
    return 0;
  }
  if (scenes_push->parsed()) {
    auto scene = (*client)->PushScene(scene_yaml, scene_id);
    if (!scene.ok()) return Fail(scene.status());
    std::cout << scene->scene_id() << " version " << scene->version() << "\n";
    return 0;
  }
  if (scenes_list->parsed()) return ListScenes(**client, list_json);
  if (scenes_show->parsed()) {
    auto scene = (*client)->GetScene(scene_id);
    if (!scene.ok()) return Fail(scene.status());
    return PrintJson(*scene);
  }
  if (scenes_rm->parsed()) {
    if (Status deleted = (*client)->DeleteScene(scene_id); !deleted.ok()) return Fail(deleted);
    return 0;
  }
  if (plan->parsed()) return PlanRemote(**client, flags);
  if (cell_plan->parsed()) return CellPlanRemote(**client, cell_yaml, cell_json);
  if (needle->parsed()) return Needle(needle_flags, client->get());
  if (walk->parsed()) return Walk(walk_flags, client->get());
  if (health->parsed()) {
    auto serving = (*client)->Health();
    if (!serving.ok()) return Fail(serving.status());
    std::cout << (*serving ? "SERVING" : "NOT_SERVING") << "\n";
    return *serving ? 0 : 1;
  }
  return 2;
}
