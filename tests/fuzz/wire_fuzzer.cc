// The service's wire -> engine path on trajopt.v1 messages parsed from the
// fuzz bytes (ParseFromArray), as the services run it before any planning.
// The first byte picks the message ('0' + n, n modulo 5), the rest is its
// binary encoding:
//   0 PlanRequest           FromProto, the inline scene's CheckInline and
//                           ToWorld, then ValidatePlanRequest
//   1 CreateSceneRequest    SceneRegistry::Create (conversion, budget,
//                           collision worlds)
//   2 RegisterRobotRequest  RobotRegistry::CheckLimits and Register: URDF,
//                           SRDF, joint_limits_yaml and the meshes, each
//                           parsed in the sandbox child as the server does
//   3 Cell                  CreateCell's conversions and Cell::Create, then
//                           each motion's FromProto and Cell::CheckCommit
//   4 PlanInCellRequest     FromProto against a cell of two fuzz robots
// The robot id "fuzz_robot" stands for the registered fuzz robot, whose real
// id is a content hash.

#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include <fmt/format.h>

#include "engine/planning/cell.h"
#include "server/convert.h"
#include "server/registry.h"
#include "tests/fuzz/fuzz_support.h"
#include "trajopt/v1/trajopt.pb.h"

namespace trajopt::fuzz {
namespace {

// Shared robots are registered without a tenant; what the fuzz input
// registers goes to this one, so that deleting it again never removes them.
constexpr std::string_view kTenant = "fuzz";
constexpr std::string_view kRobotAlias = "fuzz_robot";

struct Service {
  server::RobotRegistry robots;
  server::SceneRegistry scenes{&robots};
  std::shared_ptr<const server::RegisteredRobot> robot;
  std::shared_ptr<const planning::Cell> cell;  // robots "left" and "right"
};

Service& TheService() {
  static Service* service = [] {
    auto* s = new Service;
    kinematics::RobotSource source;
    source.urdf_xml = FuzzRobotText().urdf;
    source.srdf_xml = FuzzRobotText().srdf;
    source.name = "fuzz_robot.urdf";
    auto registered = s->robots.Register("", source, v1::BASE_JOINT_TYPE_FIXED);
    if (!registered.ok()) Fail("the fuzz robot does not register", registered.status().ToString());
    s->robot = registered->robot;
    std::vector<planning::CellRobot> robots(2);
    for (int i = 0; i < 2; ++i) {
      robots[i].name = i == 0 ? "left" : "right";
      robots[i].geometry = s->robot->geometry;
      robots[i].X_WB = Eigen::Translation3d(0, i == 0 ? 2.0 : -2.0, 0) * Eigen::Isometry3d::Identity();
      robots[i].start = s->robot->geometry->model->default_configuration();
    }
    auto cell = planning::Cell::Create(std::move(robots), collision::Scene());
    if (!cell.ok()) Fail("the fuzz cell does not build", cell.status().ToString());
    s->cell = *std::move(cell);
    return s;
  }();
  return *service;
}

void Unalias(std::string* robot_id) {
  if (*robot_id == kRobotAlias) *robot_id = TheService().robot->info.robot_id();
}

void FuzzPlan(v1::PlanRequest& wire) {
  Service& s = TheService();
  Unalias(wire.mutable_robot_id());
  const kinematics::RobotModel& model = *s.robot->geometry->model;
  auto request = server::FromProto(wire, model, s.robot->max_acceleration);
  if (Accepted(request, "FromProto(PlanRequest)")) CheckPlanRequest(model, *request, "PlanRequest");
  if (!wire.has_inline_scene()) return;
  if (!Accepted(s.scenes.CheckInline(wire.inline_scene()), "CheckInline")) return;
  Unalias(wire.mutable_inline_scene()->mutable_frame()->mutable_robot_id());
  auto scene = s.scenes.ToWorld(kTenant, wire.inline_scene().frame(),
                                wire.inline_scene().objects(), "inline_scene.");
  if (Accepted(scene, "ToWorld")) CheckScene(*scene, "inline_scene");
}

void FuzzCreateScene(v1::CreateSceneRequest& wire) {
  Service& s = TheService();
  Unalias(wire.mutable_scene()->mutable_frame()->mutable_robot_id());
  auto stored = s.scenes.Create(kTenant, wire.scene());
  if (!Accepted(stored, "SceneRegistry::Create")) return;
  if (const Status removed = s.scenes.Remove(kTenant, (*stored)->scene.scene_id()); !removed.ok()) {
    Fail("a created scene is gone", removed.ToString());
  }
}

void FuzzRegisterRobot(const v1::RegisterRobotRequest& wire) {
  Service& s = TheService();
  if (!Accepted(s.robots.CheckLimits(wire), "CheckLimits")) return;
  kinematics::RobotSource source;
  source.urdf_xml = wire.urdf();
  source.srdf_xml = wire.srdf();
  source.name = "RegisterRobotRequest.urdf";
  source.srdf_name = "RegisterRobotRequest.srdf";
  source.read_mesh = [&wire](std::string_view uri) -> StatusOr<std::string> {
    auto it = wire.meshes().find(std::string(uri));
    if (it == wire.meshes().end()) {
      return InvalidArgument("MESH_NOT_IN_BUNDLE", fmt::format("meshes: '{}' not sent", uri));
    }
    return it->second;
  };
  auto registered = s.robots.Register(kTenant, source, wire.base_joint_type(),
                                      wire.allow_no_collision_geometry(), wire.joint_limits_yaml());
  if (!Accepted(registered, "RobotRegistry::Register")) return;
  const server::RegisteredRobot& robot = *registered->robot;
  CheckModel(robot.geometry->model);
  if (robot.max_acceleration.size() != robot.geometry->model->num_dofs()) {
    Fail("acceleration limits do not match the DOFs", robot.info.robot_id());
  }
  if (robot.info.dof_count() != robot.geometry->model->num_dofs()) {
    Fail("GetRobot's dof_count is not the model's", robot.info.robot_id());
  }
  // The shared fuzz robot registered again stays: SHARED_ROBOT.
  if (const Status deleted = s.robots.Delete(kTenant, robot.info.robot_id()); !deleted.ok()) {
    if (!registered->already_registered) Fail("a registered robot is gone", deleted.ToString());
  }
}

void FuzzCell(v1::Cell& wire) {
  Service& s = TheService();
  std::vector<planning::CellRobot> robots;
  for (int i = 0; i < wire.robots_size(); ++i) {
    v1::CellRobot& robot = *wire.mutable_robots(i);
    Unalias(robot.mutable_robot_id());
    const std::string field = fmt::format("cell.robots[{}]", i);
    auto registered = s.robots.Get(kTenant, robot.robot_id(), field + ".robot_id");
    if (!Accepted(registered, "RobotRegistry::Get")) return;
    auto placed = server::FromProto(robot, (*registered)->geometry, field);
    if (!Accepted(placed, "FromProto(CellRobot)")) return;
    robots.push_back(*std::move(placed));
  }
  auto scene = s.scenes.ToWorld(kTenant, v1::SceneFrame(), wire.objects(), "cell.");
  if (!Accepted(scene, "ToWorld(cell)")) return;
  auto created = planning::Cell::Create(std::move(robots), *scene);
  if (!Accepted(created, "Cell::Create")) return;
  std::shared_ptr<const planning::Cell> cell = *std::move(created);
  for (int m = 0; m < wire.motions_size(); ++m) {
    const v1::TimedMotion& motion = wire.motions(m);
    const std::optional<int> r = cell->FindRobot(motion.robot());
    if (!r) continue;
    auto timeline = server::FromProto(motion, cell->robots()[*r], cell->timeline(*r),
                                      fmt::format("motions[{}]", m));
    if (!Accepted(timeline, "FromProto(TimedMotion)")) continue;
    if (Accepted(cell->CheckCommit(*r, *timeline), "Cell::CheckCommit")) {
      cell = cell->WithMotion(*r, *timeline);
    }
  }
}

void FuzzPlanInCell(const v1::PlanInCellRequest& wire) {
  const planning::Cell& cell = *TheService().cell;
  const std::optional<int> r = cell.FindRobot(wire.robot());
  if (!r) return;
  auto task = server::FromProto(wire, cell, *r);
  if (Accepted(task, "FromProto(PlanInCellRequest)")) {
    CheckPlanRequest(*cell.robots()[*r].geometry->model, task->request, "PlanInCellRequest");
  }
}

template <typename Message>
bool Parse(const uint8_t* data, size_t size, Message* message) {
  return message->ParseFromArray(data, static_cast<int>(size));
}

}  // namespace
}  // namespace trajopt::fuzz

// The registry starts its mesh parser's fork server while the process has
// one thread (server/mesh_sandbox.h): here, before libFuzzer starts its
// memory-watching thread.
extern "C" int LLVMFuzzerInitialize(int*, char***) {
  trajopt::fuzz::TheService();
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace trajopt;
  using namespace trajopt::fuzz;
  if (size < 1) return 0;
  const uint8_t kind = Digit(data[0]);
  ++data;
  --size;
  switch (kind % 5) {
    case 0:
      if (v1::PlanRequest m; Parse(data, size, &m)) FuzzPlan(m);
      break;
    case 1:
      if (v1::CreateSceneRequest m; Parse(data, size, &m)) FuzzCreateScene(m);
      break;
    case 2:
      if (v1::RegisterRobotRequest m; Parse(data, size, &m)) FuzzRegisterRobot(m);
      break;
    case 3:
      if (v1::Cell m; Parse(data, size, &m)) FuzzCell(m);
      break;
    default:
      if (v1::PlanInCellRequest m; Parse(data, size, &m)) FuzzPlanInCell(m);
      break;
  }
  return 0;
}
