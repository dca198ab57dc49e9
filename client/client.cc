#include "client/client.h"

#include <fmt/format.h>
#include <google/protobuf/io/coded_stream.h>
#include <google/protobuf/io/zero_copy_stream_impl_lite.h>
#include <openssl/evp.h>
#include <tinyxml2.h>

#include <cmath>
#include <random>

#include "engine/io/moveit_yaml.h"
#include "engine/io/text_file.h"
#include "google/rpc/error_details.pb.h"
#include "google/rpc/status.pb.h"
#include "grpc/health/v1/health.grpc.pb.h"

namespace trajopt::client {
namespace {

absl::string_view ToAbsl(std::string_view s) { return {s.data(), s.size()}; }

void SetDuration(std::chrono::nanoseconds t, google::protobuf::Duration* d) {
  d->set_seconds(t.count() / 1'000'000'000);
  d->set_nanos(static_cast<int>(t.count() % 1'000'000'000));
}

void ToProto(const Eigen::Vector3d& v, v1::Vector3* out) {
  out->set_x(v.x());
  out->set_y(v.y());
  out->set_z(v.z());
}

void ToProto(const Eigen::Isometry3d& X, v1::Pose* out) {
  ToProto(Eigen::Vector3d(X.translation()), out->mutable_position_m());
  const Eigen::Quaterniond q(X.rotation());
  out->mutable_orientation()->set_x(q.x());
  out->mutable_orientation()->set_y(q.y());
  out->mutable_orientation()->set_z(q.z());
  out->mutable_orientation()->set_w(q.w());
}

void ToProto(const Shape& shape, v1::SceneObject* out) {
  struct Visitor {
    v1::SceneObject* out;
    void operator()(const Box& box) const {
      ToProto(box.size_m, out->mutable_box()->mutable_size_m());
    }
    void operator()(const Sphere& s) const { out->mutable_sphere()->set_radius_m(s.radius_m); }
    void operator()(const Cylinder& c) const {
      out->mutable_cylinder()->set_radius_m(c.radius_m);
      out->mutable_cylinder()->set_length_m(c.length_m);
    }
    void operator()(const Capsule& c) const {
      out->mutable_capsule()->set_radius_m(c.radius_m);
      out->mutable_capsule()->set_length_m(c.length_m);
    }
    void operator()(const Mesh& mesh) const {
      v1::TriangleMesh* wire = out->mutable_triangle_mesh();
      for (const Eigen::Vector3d& v : mesh.triangles->vertices) {
        for (int i = 0; i < 3; ++i) wire->add_vertices_m(v[i]);
      }
      for (const auto& triangle : mesh.triangles->triangles) {
        for (int index : triangle) wire->add_triangle_vertex_indices(static_cast<uint32_t>(index));
      }
    }
    void operator()(const ConvexMesh& mesh) const {
      for (const Eigen::Vector3d& v : mesh.hull->vertices) {
        for (int i = 0; i < 3; ++i) out->mutable_convex_mesh()->add_vertices_m(v[i]);
      }
    }
  };
  std::visit(Visitor{out}, shape);
}

void SetState(const std::vector<int>& dofs, const Eigen::VectorXd& values,
              const kinematics::RobotModel& model, v1::JointState* out) {
  for (size_t i = 0; i < dofs.size(); ++i) {
    out->add_joint_names(model.dof_name(dofs[i]));
    out->add_positions(values[static_cast<int>(i)]);
  }
}

// 64 random bits in hex: distinct per plan, so that hashing proxies spread
// plans evenly.
std::string NewAffinityKey() {
  thread_local std::mt19937_64 random{std::random_device{}()};
  return fmt::format("{:016x}", random());
}

// TLS credentials when `options` ask for TLS, else insecure ones.
StatusOr<std::shared_ptr<grpc::ChannelCredentials>> CredentialsFor(const ClientOptions& options) {
  if (!options.tls && options.tls_ca_file.empty() && options.tls_cert_file.empty() &&
      options.tls_key_file.empty() && options.tls_server_name.empty()) {
    return grpc::InsecureChannelCredentials();
  }
  if (options.tls_cert_file.empty() != options.tls_key_file.empty()) {
    return InvalidArgument("INVALID_FLAG",
                           "a client certificate (--tls-cert) and its key (--tls-key) go together");
  }
  grpc::SslCredentialsOptions ssl;
  for (const auto& [path, pem] : {std::pair{&options.tls_ca_file, &ssl.pem_root_certs},
                                  std::pair{&options.tls_cert_file, &ssl.pem_cert_chain},
                                  std::pair{&options.tls_key_file, &ssl.pem_private_key}}) {
    if (path->empty()) continue;
    TRAJOPT_ASSIGN_OR_RETURN(*pem, io::ReadTextFile(*path));
  }
  return grpc::SslCredentials(ssl);
}

// Every page of a list (AIP-158): `call` once per page, following
// next_page_token to the end; `items` picks a page's repeated field.
template <typename Item, typename Response, typename Request, typename Call, typename Items>
StatusOr<std::vector<Item>> AllPages(Request request, const Call& call, const Items& items) {
  std::vector<Item> all;
  do {
    Response response;
    TRAJOPT_RETURN_IF_ERROR(call(request, &response));
    all.insert(all.end(), items(response).begin(), items(response).end());
    request.set_page_token(response.next_page_token());
  } while (!request.page_token().empty());
  return all;
}

bool IsUnknownModel(const Status& status) {
  const std::string reason = ReasonOf(status);
  return status.code() == absl::StatusCode::kNotFound &&
         (reason == "UNKNOWN_ROBOT" || reason == "UNKNOWN_SCENE");
}

}  // namespace

StatusOr<v1::RegisterRobotRequest> RobotRequestFromFiles(
    const std::string& urdf_path, const std::string& srdf_path,
    const std::vector<std::string>& package_paths) {
  TRAJOPT_ASSIGN_OR_RETURN(kinematics::RobotSource source,
                           kinematics::RobotSourceFromFiles(urdf_path, srdf_path, package_paths));
  v1::RegisterRobotRequest request;
  request.set_urdf(source.urdf_xml);
  request.set_srdf(source.srdf_xml);
  // As the CLI's own model of the robot reads it: the SRDF's virtual joint.
  request.set_base_joint_type(v1::BASE_JOINT_TYPE_UNSPECIFIED);
  // The loader reads only collision meshes; visual ones stay home.
  tinyxml2::XMLDocument doc;
  if (doc.Parse(source.urdf_xml.data(), source.urdf_xml.size()) != tinyxml2::XML_SUCCESS) {
    return InvalidArgument(
        "URDF_PARSE_ERROR",
        fmt::format("{}: {}", urdf_path, doc.ErrorStr() ? doc.ErrorStr() : "bad XML"));
  }
  const tinyxml2::XMLElement* robot = doc.FirstChildElement("robot");
  if (robot == nullptr) {
    return InvalidArgument("URDF_PARSE_ERROR", fmt::format("{}: no <robot> element", urdf_path));
  }
  for (auto* link = robot->FirstChildElement("link"); link;
       link = link->NextSiblingElement("link")) {
    for (auto* c = link->FirstChildElement("collision"); c;
         c = c->NextSiblingElement("collision")) {
      const tinyxml2::XMLElement* geometry = c->FirstChildElement("geometry");
      const tinyxml2::XMLElement* mesh = geometry ? geometry->FirstChildElement("mesh") : nullptr;
      const char* uri = mesh ? mesh->Attribute("filename") : nullptr;
      if (uri == nullptr || request.meshes().contains(uri)) continue;
      TRAJOPT_ASSIGN_OR_RETURN(std::string bytes, source.read_mesh(uri));
      (*request.mutable_meshes())[uri] = std::move(bytes);
    }
  }
  return request;
}

void ToProto(const planning::HumanoidRequest& request, const kinematics::RobotModel& model,
             v1::PlanWalkRequest* out) {
  v1::PlanRequest plan;
  ToProto(request.plan, model, &plan);
  out->set_group(plan.group());
  out->mutable_start()->Swap(plan.mutable_start());
  out->mutable_fixed_joints()->Swap(plan.mutable_fixed_joints());
  out->set_num_steps(plan.num_steps());
  out->mutable_costs()->Swap(plan.mutable_costs());
  out->mutable_collision()->Swap(plan.mutable_collision());
  out->mutable_sco()->Swap(plan.mutable_sco());
  out->mutable_timing()->Swap(plan.mutable_timing());
  if (plan.has_workspace()) out->mutable_workspace()->Swap(plan.mutable_workspace());
  for (const planning::HumanoidPhase& phase : request.phases) {
    v1::WalkPhase* wire = out->add_phases();
    wire->set_name(phase.name);
    for (const std::string& link : phase.support_links) wire->add_support_links(link);
    for (const std::string& link : phase.final_support_links) wire->add_final_support_links(link);
    for (const planning::PoseTarget& target : phase.targets) {
      v1::WalkTarget* t = wire->add_targets();
      t->set_link(target.pose.link);
      ToProto(target.pose.X_WT, t->mutable_pose());
      ToProto(target.pose.position_weights, t->mutable_position_weights());
      ToProto(target.pose.rotation_weights, t->mutable_rotation_weights());
      t->set_step(target.step);
    }
  }
  out->mutable_stability_margin_m()->set_value(request.stability_margin_m);
  const kinematics::Group* group = model.FindGroup(request.plan.group);
  for (int k = 0; k < request.nominal_posture.size(); ++k) {
    if (std::isnan(request.nominal_posture(k))) continue;
    if (group != nullptr && k < static_cast<int>(group->dofs.size())) {
      out->mutable_nominal_posture()->add_joint_names(model.dof_name(group->dofs[k]));
    }
    out->mutable_nominal_posture()->add_positions(request.nominal_posture(k));
  }
  out->set_posture_coeff(request.posture_coeff);
}

v1::Cell CellFromSpec(const io::CellSpec& spec, const std::vector<std::string>& robot_ids) {
  v1::Cell cell;
  for (size_t r = 0; r < spec.robots.size(); ++r) {
    const io::CellRobotSpec& robot = spec.robots[r];
    v1::CellRobot* wire = cell.add_robots();
    wire->set_name(robot.name);
    wire->set_robot_id(robot_ids[r]);
    ToProto(robot.X_WB, wire->mutable_base_pose());
    for (const auto& [joint, value] : robot.start) {
      wire->mutable_start()->add_joint_names(joint);
      wire->mutable_start()->add_positions(value);
    }
  }
  if (spec.scene) ToProto(*spec.scene, cell.mutable_objects());
  return cell;
}

void ToProto(const collision::Scene& scene,
             google::protobuf::RepeatedPtrField<v1::SceneObject>* out) {
  for (const collision::SceneObject& object : scene.objects) {
    v1::SceneObject* wire = out->Add();
    wire->set_id(object.id);
    ToProto(object.X_WO, wire->mutable_pose());
    ToProto(object.shape, wire);
  }
}

void ToProto(const planning::PlanRequest& request, const kinematics::RobotModel& model,
             v1::PlanRequest* out) {
  const kinematics::Group* group = model.FindGroup(request.group);
  out->set_group(request.group);
  const std::vector<int> dofs = group ? group->dofs : std::vector<int>{};
  if (group != nullptr && request.start.size() == static_cast<int>(dofs.size())) {
    SetState(dofs, request.start, model, out->mutable_start());
  } else {  // let the server report the mismatch
    for (double v : request.start) out->mutable_start()->add_positions(v);
  }
  if (request.fixed_positions.size() == model.num_dofs()) {
    for (int dof = 0; dof < model.num_dofs(); ++dof) {
      if (std::find(dofs.begin(), dofs.end(), dof) != dofs.end()) continue;
      out->mutable_fixed_joints()->add_joint_names(model.dof_name(dof));
      out->mutable_fixed_joints()->add_positions(request.fixed_positions[dof]);
    }
  }
  if (const auto* joint = std::get_if<planning::JointGoal>(&request.goal)) {
    v1::JointState* state = out->mutable_goal()->mutable_joint()->mutable_state();
    if (joint->positions.size() == static_cast<int>(dofs.size())) {
      SetState(dofs, joint->positions, model, state);
    } else {
      for (double v : joint->positions) state->add_positions(v);
    }
  } else if (const auto* pose = std::get_if<planning::PoseGoal>(&request.goal)) {
    v1::PoseGoal* wire = out->mutable_goal()->mutable_pose();
    wire->set_link(pose->link);
    ToProto(pose->X_WT, wire->mutable_target_pose());
    ToProto(pose->position_weights, wire->mutable_position_weights());
    ToProto(pose->rotation_weights, wire->mutable_rotation_weights());
  }
  out->set_num_steps(request.num_steps);
  out->mutable_costs()->mutable_joint_velocity_coeff()->set_value(request.joint_velocity_coeff);
  out->mutable_costs()->mutable_joint_acceleration_coeff()->set_value(
      request.joint_acceleration_coeff);
  if (request.max_step_time_s > 0) {
    SetDuration(std::chrono::nanoseconds(static_cast<long long>(request.max_step_time_s * 1e9)),
                out->mutable_costs()->mutable_max_step_time());
  }
  if (request.length_scale_m) {
    out->mutable_costs()->mutable_length_scale_m()->set_value(*request.length_scale_m);
  }
  for (const planning::OrientationConstraint& c : request.orientation_constraints) {
    v1::OrientationConstraint* wire = out->add_orientation_constraints();
    wire->set_link(c.link);
    ToProto(c.axis_L, wire->mutable_axis_l());
    ToProto(c.direction_W, wire->mutable_direction_w());
    wire->set_tolerance_rad(c.tolerance_rad);
  }
  for (const planning::CartesianVelocityLimit& limit : request.cartesian_velocity_limits) {
    v1::CartesianVelocityLimit* wire = out->add_cartesian_velocity_limits();
    wire->set_link(limit.link);
    wire->set_max_step_m(limit.max_step_m);
  }
  v1::CollisionOptions* collision = out->mutable_collision();
  collision->mutable_enabled()->set_value(request.collision.enabled);
  collision->mutable_continuous()->set_value(request.collision.continuous);
  collision->mutable_self_collision()->set_value(request.collision.self_collision);
  collision->mutable_safety_margin_m()->set_value(request.collision.safety_margin_m);
  collision->mutable_check_distance_m()->set_value(request.collision.check_distance_m);
  collision->mutable_coeff()->set_value(request.collision.coeff);
  for (const auto& [link, margin] : request.collision.link_safety_margins_m) {
    (*collision->mutable_link_safety_margins_m())[link] = margin;
  }
  switch (request.init) {
    case planning::InitKind::kStationary:
      out->set_init_strategy(v1::INIT_STRATEGY_STATIONARY);
      break;
    case planning::InitKind::kStraightLine:
      out->set_init_strategy(v1::INIT_STRATEGY_STRAIGHT_LINE);
      break;
    case planning::InitKind::kGiven:
      out->set_init_strategy(v1::INIT_STRATEGY_GIVEN);
      for (int dof : dofs) out->mutable_initial_trajectory()->add_joint_names(model.dof_name(dof));
      for (int t = 0; t < request.initial_trajectory.rows(); ++t) {
        auto* point = out->mutable_initial_trajectory()->add_points();
        for (int k = 0; k < request.initial_trajectory.cols(); ++k) {
          point->add_positions(request.initial_trajectory(t, k));
        }
      }
      break;
    case planning::InitKind::kMultiInit:
      out->set_init_strategy(v1::INIT_STRATEGY_MULTI_INIT);
      break;
  }
  if (request.workspace) {
    ToProto(request.workspace->min(), out->mutable_workspace()->mutable_min_corner());
    ToProto(request.workspace->max(), out->mutable_workspace()->mutable_max_corner());
  }
  v1::TimingOptions* timing = out->mutable_timing();
  timing->set_max_velocity_scaling_factor(request.timing.velocity_scaling);
  timing->set_max_acceleration_scaling_factor(request.timing.acceleration_scaling);
  for (int k = 0; k < request.timing.max_acceleration.size() && k < static_cast<int>(dofs.size());
       ++k) {
    (*timing->mutable_max_acceleration())[model.dof_name(dofs[k])] =
        request.timing.max_acceleration(k);
  }
  if (request.timing.control_period_s > 0) {
    SetDuration(
        std::chrono::nanoseconds(static_cast<long long>(request.timing.control_period_s * 1e9)),
        timing->mutable_control_period());
  }
  const sco::ScoOptions& sco = request.sco;
  v1::ScoOptions* wire = out->mutable_sco();
  wire->mutable_max_iterations()->set_value(sco.max_iterations);
  wire->mutable_max_penalty_increases()->set_value(sco.max_penalty_increases);
  wire->mutable_penalty_increase_factor()->set_value(sco.penalty_increase_factor);
  wire->mutable_improve_ratio_threshold()->set_value(sco.improve_ratio_threshold);
  wire->mutable_initial_trust_region()->set_value(sco.initial_trust_region);
  wire->mutable_min_trust_region()->set_value(sco.min_trust_region);
  wire->mutable_constraint_tolerance()->set_value(sco.constraint_tolerance);
  wire->mutable_initial_penalty()->set_value(sco.initial_penalty);
  wire->mutable_function_tolerance()->set_value(sco.ftol);
  wire->mutable_step_tolerance()->set_value(sco.xtol);
  wire->mutable_trust_expand()->set_value(sco.trust_expand);
  wire->mutable_trust_shrink()->set_value(sco.trust_shrink);
  SetDuration(sco.time_limit, wire->mutable_time_limit());
}

Status FromGrpc(const grpc::Status& status) {
  if (status.ok()) return absl::OkStatus();
  Status out(static_cast<absl::StatusCode>(status.error_code()), ToAbsl(status.error_message()));
  google::rpc::Status details;
  if (!status.error_details().empty() && details.ParseFromString(status.error_details())) {
    for (const auto& any : details.details()) {
      google::rpc::ErrorInfo info;
      if (!any.UnpackTo(&info)) continue;
      out = WithReason(out, info.reason());
      if (auto field = info.metadata().find("field"); field != info.metadata().end()) {
        out = WithField(out, field->second);
      }
      return out;
    }
  }
  return out;
}

Client::Client(const ClientOptions& options, std::shared_ptr<grpc::Channel> channel,
               const std::vector<std::shared_ptr<grpc::Channel>>& replicas)
    : options_(options),
      channel_(std::move(channel)),
      robots_(v1::RobotService::NewStub(channel_)),
      scenes_(v1::SceneService::NewStub(channel_)),
      planner_(v1::PlannerService::NewStub(channel_)),
      cells_(v1::CellService::NewStub(channel_)),
      needles_(v1::NeedlePlanner::NewStub(channel_)),
      walks_(v1::HumanoidPlanner::NewStub(channel_)) {
  for (const auto& replica : replicas) {
    replicas_.push_back({v1::RobotService::NewStub(replica), v1::SceneService::NewStub(replica),
                         v1::PlannerService::NewStub(replica)});
  }
}

std::string SceneContentId(const v1::Scene& scene) {
  v1::Scene content;
  *content.mutable_frame() = scene.frame();
  *content.mutable_objects() = scene.objects();
  std::string bytes;
  {
    google::protobuf::io::StringOutputStream stream(&bytes);
    google::protobuf::io::CodedOutputStream coded(&stream);
    coded.SetSerializationDeterministic(true);
    content.SerializeToCodedStream(&coded);
  }
  unsigned char digest[EVP_MAX_MD_SIZE];
  unsigned int length = 0;
  EVP_Digest(bytes.data(), bytes.size(), digest, &length, EVP_sha256(), nullptr);
  std::string hex = "sha256:";
  for (unsigned int i = 0; i < length; ++i) hex += fmt::format("{:02x}", digest[i]);
  return hex;
}

StatusOr<v1::Scene> SceneFromYaml(const std::string& yaml_path) {
  TRAJOPT_ASSIGN_OR_RETURN(collision::Scene scene, io::LoadPlanningSceneYaml(yaml_path));
  v1::Scene wire;
  ToProto(scene, wire.mutable_objects());
  wire.set_scene_id(SceneContentId(wire));
  return wire;
}

StatusOr<std::unique_ptr<Client>> Client::Connect(const ClientOptions& options) {
  if (options.addresses.empty()) {
    return InvalidArgument("INVALID_ADDRESS", "no server address given (--server host:port)");
  }
  std::string target = options.addresses.front();
  if (options.addresses.size() > 1) {
    // The ipv4: resolver takes a comma-separated list; round_robin then
    // spreads calls (not just connections) over all of them.
    target = "ipv4:";
    for (size_t i = 0; i < options.addresses.size(); ++i) {
      target += (i ? "," : "") + options.addresses[i];
    }
  }
  grpc::ChannelArguments args;
  args.SetLoadBalancingPolicyName("round_robin");
  args.SetMaxReceiveMessageSize(options.max_message_bytes);
  args.SetMaxSendMessageSize(options.max_message_bytes);
  if (!options.tls_server_name.empty()) args.SetSslTargetNameOverride(options.tls_server_name);
  TRAJOPT_ASSIGN_OR_RETURN(std::shared_ptr<grpc::ChannelCredentials> credentials,
                           CredentialsFor(options));
  auto channel = grpc::CreateCustomChannel(target, credentials, args);
  std::vector<std::shared_ptr<grpc::Channel>> replicas;
  if (options.addresses.size() > 1) {
    for (const std::string& address : options.addresses) {
      replicas.push_back(grpc::CreateCustomChannel(address, credentials, args));
    }
  }
  return std::unique_ptr<Client>(new Client(options, std::move(channel), replicas));
}

std::unique_ptr<grpc::ClientContext> Client::NewContext(const std::string& affinity) const {
  auto context = std::make_unique<grpc::ClientContext>();
  context->set_deadline(std::chrono::system_clock::now() + options_.timeout);
  context->AddMetadata(kAffinityMetadataKey, affinity.empty() ? NewAffinityKey() : affinity);
  if (!options_.token.empty()) context->AddMetadata("authorization", "Bearer " + options_.token);
  return context;
}

StatusOr<v1::Robot> Client::RegisterRobot(const v1::RegisterRobotRequest& request) {
  v1::RegisterRobotResponse response;
  TRAJOPT_RETURN_IF_ERROR(FromGrpc(robots_->RegisterRobot(NewContext().get(), request, &response)));
  std::lock_guard lock(mu_);
  registered_robots_[response.robot().robot_id()] = request;
  return response.robot();
}

StatusOr<v1::Robot> Client::GetRobot(const std::string& robot_id) {
  v1::GetRobotRequest request;
  request.set_robot_id(robot_id);
  v1::Robot robot;
  TRAJOPT_RETURN_IF_ERROR(FromGrpc(robots_->GetRobot(NewContext().get(), request, &robot)));
  return robot;
}

StatusOr<std::vector<v1::Robot>> Client::ListRobots(v1::ListView view) {
  v1::ListRobotsRequest request;
  request.set_view(view);
  return AllPages<v1::Robot, v1::ListRobotsResponse>(
      request,
      [&](const v1::ListRobotsRequest& page, v1::ListRobotsResponse* response) {
        return FromGrpc(robots_->ListRobots(NewContext().get(), page, response));
      },
      [](const v1::ListRobotsResponse& response) -> const auto& { return response.robots(); });
}

Status Client::DeleteRobot(const std::string& robot_id) {
  v1::DeleteRobotRequest request;
  request.set_robot_id(robot_id);
  v1::DeleteRobotResponse response;
  TRAJOPT_RETURN_IF_ERROR(FromGrpc(robots_->DeleteRobot(NewContext().get(), request, &response)));
  std::lock_guard lock(mu_);
  registered_robots_.erase(robot_id);
  return absl::OkStatus();
}

StatusOr<v1::Scene> Client::GetScene(const std::string& scene_id) {
  v1::GetSceneRequest request;
  request.set_scene_id(scene_id);
  v1::Scene scene;
  TRAJOPT_RETURN_IF_ERROR(FromGrpc(scenes_->GetScene(NewContext().get(), request, &scene)));
  return scene;
}

StatusOr<std::vector<v1::Scene>> Client::ListScenes(v1::ListView view) {
  v1::ListScenesRequest request;
  request.set_view(view);
  return AllPages<v1::Scene, v1::ListScenesResponse>(
      request,
      [&](const v1::ListScenesRequest& page, v1::ListScenesResponse* response) {
        return FromGrpc(scenes_->ListScenes(NewContext().get(), page, response));
      },
      [](const v1::ListScenesResponse& response) -> const auto& { return response.scenes(); });
}

Status Client::DeleteScene(const std::string& scene_id) {
  v1::DeleteSceneRequest request;
  request.set_scene_id(scene_id);
  v1::DeleteSceneResponse response;
  TRAJOPT_RETURN_IF_ERROR(FromGrpc(scenes_->DeleteScene(NewContext().get(), request, &response)));
  std::lock_guard lock(mu_);
  created_scenes_.erase(scene_id);
  return absl::OkStatus();
}

Status Client::UseSceneForPlan(const v1::Scene& scene, v1::PlanRequest* request) {
  const std::string id = SceneContentId(scene);
  auto stored = GetScene(id);
  if (stored.ok() && SceneContentId(*stored) == id) {
    request->mutable_scene()->set_scene_id(id);
    request->mutable_scene()->set_version(stored->version());
    return absl::OkStatus();
  }
  // Another id, or one updated to other content since: the plan brings its own.
  if (!stored.ok() && ReasonOf(stored.status()) != "UNKNOWN_SCENE") return stored.status();
  v1::Scene* given = request->mutable_inline_scene();
  *given->mutable_frame() = scene.frame();
  *given->mutable_objects() = scene.objects();
  return absl::OkStatus();
}

StatusOr<v1::Scene> Client::CreateScene(const v1::Scene& scene) {
  v1::CreateSceneRequest request;
  *request.mutable_scene() = scene;
  v1::Scene created;
  TRAJOPT_RETURN_IF_ERROR(FromGrpc(scenes_->CreateScene(NewContext().get(), request, &created)));
  std::lock_guard lock(mu_);
  created_scenes_[created.scene_id()] = created;
  return created;
}

StatusOr<v1::Scene> Client::PushScene(const std::string& yaml_path, const std::string& scene_id) {
  TRAJOPT_ASSIGN_OR_RETURN(v1::Scene wire, SceneFromYaml(yaml_path));
  if (!scene_id.empty()) {
    wire.set_scene_id(scene_id);
    return CreateScene(wire);
  }
  auto created = CreateScene(wire);
  if (created.ok() || ReasonOf(created.status()) != "SCENE_EXISTS") return created;
  // Stored before under its content id: the same scene, unless it was
  // updated since (then SCENE_EXISTS stands).
  TRAJOPT_ASSIGN_OR_RETURN(v1::Scene stored, GetScene(wire.scene_id()));
  if (SceneContentId(stored) != wire.scene_id()) return created.status();
  std::lock_guard lock(mu_);
  created_scenes_[stored.scene_id()] = stored;
  return stored;
}

StatusOr<v1::Scene> Client::UpdateScene(const v1::UpdateSceneRequest& request) {
  v1::Scene updated;
  TRAJOPT_RETURN_IF_ERROR(FromGrpc(scenes_->UpdateScene(NewContext().get(), request, &updated)));
  std::lock_guard lock(mu_);
  created_scenes_[updated.scene_id()] = updated;
  return updated;
}

bool Client::Reregister(const v1::PlanRequest& request, const std::string& affinity) {
  std::optional<v1::RegisterRobotRequest> robot;
  std::optional<v1::Scene> scene;
  {
    std::lock_guard lock(mu_);
    auto r = registered_robots_.find(request.robot_id());
    if (r != registered_robots_.end()) robot = r->second;
    auto s = created_scenes_.find(request.scene().scene_id());
    if (request.has_scene() && s != created_scenes_.end()) scene = s->second;
  }
  if (!robot && !scene) return false;
  auto send = [&](v1::RobotService::Stub& robots, v1::SceneService::Stub& scenes) {
    if (robot) {
      v1::RegisterRobotResponse response;
      robots.RegisterRobot(NewContext(affinity).get(), *robot, &response);
    }
    if (scene) {
      v1::CreateSceneRequest create;
      *create.mutable_scene() = *scene;
      v1::Scene created;
      scenes.CreateScene(NewContext(affinity).get(), create, &created);  // ALREADY_EXISTS is fine
    }
  };
  if (replicas_.empty()) send(*robots_, *scenes_);
  // Failures (a replica that is down) are fine: the retry goes elsewhere.
  for (Replica& replica : replicas_) send(*replica.robots, *replica.scenes);
  std::lock_guard lock(mu_);
  ++reregistrations_;
  return true;
}

StatusOr<v1::PlanResponse> Client::Plan(const v1::PlanRequest& request) {
  const std::string affinity = NewAffinityKey();
  v1::PlanResponse response;
  Status status = FromGrpc(planner_->Plan(NewContext(affinity).get(), request, &response));
  for (int round = 0; round < options_.max_reregistrations && IsUnknownModel(status) &&
                      Reregister(request, affinity);
       ++round) {
    response.Clear();
    status = FromGrpc(planner_->Plan(NewContext(affinity).get(), request, &response));
  }
  TRAJOPT_RETURN_IF_ERROR(status);
  return response;
}

StatusOr<v1::PlanResult> Client::PlanStream(const v1::PlanRequest& request,
                                            const ProgressCallback& progress) {
  const std::string affinity = NewAffinityKey();
  auto attempt = [&]() -> StatusOr<v1::PlanResult> {
    auto context = NewContext(affinity);
    auto reader = planner_->PlanStream(context.get(), request);
    v1::PlanEvent event;
    std::optional<v1::PlanResult> result;
    int results = 0;
    bool stopping = false;
    while (reader->Read(&event)) {
      if (event.has_progress()) {
        if (progress && !stopping && !progress(event.progress())) {
          stopping = true;
          // Stopped, the plan still ends with its best result; UNKNOWN_PLAN:
          // it finished meanwhile, and the result is on its way.
          auto stopped = CancelPlan(event.request_id(), affinity);
          if (!stopped.ok() && ReasonOf(stopped.status()) != "UNKNOWN_PLAN") context->TryCancel();
        }
      } else if (event.has_result()) {
        ++results;
        result = std::move(*event.mutable_result());
      }
    }
    TRAJOPT_RETURN_IF_ERROR(FromGrpc(reader->Finish()));
    if (results != 1) {
      return WithReason(absl::InternalError(fmt::format("the stream ended with {} results; "
                                                        "expected exactly one",
                                                        results)),
                        "STREAM_PROTOCOL_ERROR");
    }
    return *std::move(result);
  };
  auto result = attempt();
  for (int round = 0; round < options_.max_reregistrations && !result.ok() &&
                      IsUnknownModel(result.status()) && Reregister(request, affinity);
       ++round) {
    result = attempt();
  }
  return result;
}

StatusOr<int> Client::CancelPlan(const std::string& request_id, const std::string& affinity) {
  v1::CancelPlanRequest request;
  request.set_request_id(request_id);
  auto cancel = [&](v1::PlannerService::Stub& planner) -> StatusOr<int> {
    v1::CancelPlanResponse response;
    TRAJOPT_RETURN_IF_ERROR(
        FromGrpc(planner.CancelPlan(NewContext(affinity).get(), request, &response)));
    return response.stopped_count();
  };
  if (replicas_.empty()) return cancel(*planner_);
  // The plan runs on one replica; the others say UNKNOWN_PLAN.
  int stopped = 0;
  std::optional<Status> error;
  for (Replica& replica : replicas_) {
    auto count = cancel(*replica.planner);
    if (count.ok()) {
      stopped += *count;
    } else if (!error || ReasonOf(*error) == "UNKNOWN_PLAN") {
      error = count.status();
    }
  }
  if (stopped == 0 && error) return *error;
  return stopped;
}

StatusOr<v1::Cell> Client::CreateCell(const v1::Cell& cell) {
  v1::CreateCellRequest request;
  *request.mutable_cell() = cell;
  v1::Cell created;
  TRAJOPT_RETURN_IF_ERROR(FromGrpc(cells_->CreateCell(NewContext().get(), request, &created)));
  return created;
}

StatusOr<v1::Cell> Client::GetCell(const std::string& cell_id) {
  v1::GetCellRequest request;
  request.set_cell_id(cell_id);
  v1::Cell cell;
  TRAJOPT_RETURN_IF_ERROR(FromGrpc(cells_->GetCell(NewContext().get(), request, &cell)));
  return cell;
}

StatusOr<std::vector<v1::CellSummary>> Client::ListCells() {
  v1::ListCellsResponse response;
  TRAJOPT_RETURN_IF_ERROR(
      FromGrpc(cells_->ListCells(NewContext().get(), v1::ListCellsRequest(), &response)));
  return std::vector<v1::CellSummary>(response.cells().begin(), response.cells().end());
}

Status Client::DeleteCell(const std::string& cell_id) {
  v1::DeleteCellRequest request;
  request.set_cell_id(cell_id);
  v1::DeleteCellResponse response;
  return FromGrpc(cells_->DeleteCell(NewContext().get(), request, &response));
}

StatusOr<v1::CommitMotionResponse> Client::CommitMotion(const v1::CommitMotionRequest& request) {
  v1::CommitMotionResponse response;
  TRAJOPT_RETURN_IF_ERROR(FromGrpc(cells_->CommitMotion(NewContext().get(), request, &response)));
  return response;
}

StatusOr<v1::PlanInCellResponse> Client::PlanInCell(const v1::PlanInCellRequest& request) {
  v1::PlanInCellResponse response;
  TRAJOPT_RETURN_IF_ERROR(FromGrpc(cells_->PlanInCell(NewContext().get(), request, &response)));
  return response;
}

StatusOr<v1::PlanNeedlesResponse> Client::PlanNeedles(const v1::PlanNeedlesRequest& request) {
  v1::PlanNeedlesResponse response;
  TRAJOPT_RETURN_IF_ERROR(FromGrpc(needles_->PlanNeedles(NewContext().get(), request, &response)));
  return response;
}

StatusOr<v1::PlanWalkResponse> Client::PlanWalk(const v1::PlanWalkRequest& request) {
  v1::PlanWalkResponse response;
  TRAJOPT_RETURN_IF_ERROR(FromGrpc(walks_->PlanWalk(NewContext().get(), request, &response)));
  return response;
}

StatusOr<bool> Client::Health(const std::string& service) {
  auto stub = grpc::health::v1::Health::NewStub(channel_);
  grpc::health::v1::HealthCheckRequest request;
  request.set_service(service);
  grpc::health::v1::HealthCheckResponse response;
  TRAJOPT_RETURN_IF_ERROR(FromGrpc(stub->Check(NewContext().get(), request, &response)));
  return response.status() == grpc::health::v1::HealthCheckResponse::SERVING;
}

int Client::reregistrations() const {
  std::lock_guard lock(mu_);
  return reregistrations_;
}

}  // namespace trajopt::client
