#include "server/registry.h"

#include <openssl/evp.h>

#include <fmt/format.h>

#include <limits>
#include <random>

#include "engine/io/moveit_yaml.h"
#include "engine/kinematics/kinematics_state.h"
#include "server/convert.h"
#include "server/logging.h"
#include "server/status_mapping.h"

namespace trajopt::server {
namespace {

// SHA-256 over length-prefixed fields, so that ("ab", "c") and ("a", "bc")
// hash differently.
class Sha256 {
 public:
  Sha256() : ctx_(EVP_MD_CTX_new()) { EVP_DigestInit_ex(ctx_, EVP_sha256(), nullptr); }
  ~Sha256() { EVP_MD_CTX_free(ctx_); }
  Sha256(const Sha256&) = delete;
  Sha256& operator=(const Sha256&) = delete;

  void Add(std::string_view bytes) {
    const uint64_t size = bytes.size();
    EVP_DigestUpdate(ctx_, &size, sizeof(size));
    EVP_DigestUpdate(ctx_, bytes.data(), bytes.size());
  }
  std::string HexDigest() {
    unsigned char digest[EVP_MAX_MD_SIZE];
    unsigned int length = 0;
    EVP_DigestFinal_ex(ctx_, digest, &length);
    std::string hex;
    for (unsigned int i = 0; i < length; ++i) hex += fmt::format("{:02x}", digest[i]);
    return hex;
  }

 private:
  EVP_MD_CTX* ctx_;
};

kinematics::BaseJoint ToBaseJoint(v1::BaseJointType type) {
  switch (type) {
    case v1::BASE_JOINT_TYPE_PLANAR:
      return kinematics::BaseJoint::kPlanar;
    case v1::BASE_JOINT_TYPE_FLOATING:
      return kinematics::BaseJoint::kFloating;
    case v1::BASE_JOINT_TYPE_FIXED:
      return kinematics::BaseJoint::kNone;
    default:  // UNSPECIFIED, the only other value Register lets through
      return kinematics::BaseJoint::kFromSrdf;
  }
}

v1::BaseJointType ToProto(kinematics::BaseJoint base) {
  switch (base) {
    case kinematics::BaseJoint::kPlanar:
      return v1::BASE_JOINT_TYPE_PLANAR;
    case kinematics::BaseJoint::kFloating:
      return v1::BASE_JOINT_TYPE_FLOATING;
    default:  // a model's base is never kFromSrdf
      return v1::BASE_JOINT_TYPE_FIXED;
  }
}

// What a stored scene holds in memory: its proto and the collision worlds
// built from it (the optimizer's convex pieces and broadphase, the
// validator's FCL objects and BVHs). The worlds took 2.2-2.4 KB per
// primitive object and 0.9 KB per mesh triangle (RSS of a Release server
// storing 100,000 spheres, 100,000 boxes, one mesh of 180,000 triangles):
// 40-54 times the proto, which alone let a 1 GiB budget hold some 50 GB.
constexpr int64_t kHeldBytesPerObject = 2'500;
constexpr int64_t kHeldBytesPerTriangle = 1'000;

// The worlds' estimate, from the request alone, so that a scene past the
// budget is refused before anything is converted or built.
int64_t WorldBytes(const google::protobuf::RepeatedPtrField<v1::SceneObject>& objects) {
  int64_t bytes = 0;
  for (const v1::SceneObject& object : objects) {
    bytes += kHeldBytesPerObject +
             kHeldBytesPerTriangle * (object.triangle_mesh().triangle_vertex_indices_size() / 3);
  }
  return bytes;
}

// Storing `adding` more bytes would pass `limit` (the flag that sets it).
Status StorageFull(std::string_view what, int64_t stored, int64_t adding, int64_t limit,
                   std::string_view flag, std::string_view reason = "STORAGE_FULL") {
  return WithReason(absl::ResourceExhaustedError(fmt::format(
                        "{} would take {} bytes; this server holds at most {} ({}): delete "
                        "some first",
                        what, stored + adding, limit, flag)),
                    reason);
}

int64_t HeldBy(const std::map<std::string, int64_t, std::less<>>& bytes, std::string_view tenant) {
  auto it = bytes.find(tenant);
  return it == bytes.end() ? 0 : it->second;
}

// The per-tenant budget; the shared scope (robots loaded at start, and a
// server without tenants) has none.
Status CheckTenantBudget(std::string_view what, std::string_view tenant, int64_t held,
                         int64_t adding, int64_t limit, std::string_view flag) {
  if (tenant.empty() || limit <= 0 || held + adding <= limit) return absl::OkStatus();
  return StorageFull(what, held, adding, limit, flag, "TENANT_STORAGE_FULL");
}

Status UnknownRobot(std::string_view robot_id, std::string_view field) {
  return WithField(
      NotFound("UNKNOWN_ROBOT", fmt::format("{}: no robot '{}' is registered", field, robot_id)),
      field);
}

Status UnknownScene(std::string_view scene_id, std::string_view field) {
  return WithField(NotFound("UNKNOWN_SCENE", fmt::format("{}: no scene '{}'", field, scene_id)),
                   field);
}

// Adds `delta` to the tenant's bytes, forgetting tenants that hold none.
void AddHeld(std::map<std::string, int64_t, std::less<>>* bytes, std::string_view tenant,
             int64_t delta) {
  auto it = bytes->try_emplace(std::string(tenant), 0).first;
  it->second += delta;
  if (it->second == 0) bytes->erase(it);
}

}  // namespace

std::string ScopedKey(std::string_view tenant, std::string_view id) {
  return fmt::format("{}/{}", tenant, id);
}

bool InScope(std::string_view tenant, std::string_view key) {
  return key.size() > tenant.size() && key.starts_with(tenant) && key[tenant.size()] == '/';
}

Status CheckIdLength(std::string_view id, std::string_view field) {
  if (id.size() <= collision::kMaxIdBytes) return absl::OkStatus();
  return InvalidField(
      field, "ID_TOO_LONG",
      fmt::format("{} has {} bytes; at most {}", field, id.size(), collision::kMaxIdBytes));
}

std::string RandomId(std::string_view kind) {
  std::random_device device;
  std::uniform_int_distribution<uint64_t> dist;
  return fmt::format("{}-{:016x}", kind, dist(device));
}

Status RobotRegistry::CheckLimits(const v1::RegisterRobotRequest& request) const {
  if (request.meshes_size() > limits_.max_mesh_count) {
    return InvalidField("meshes", "TOO_MANY_MESHES",
                        fmt::format("{} meshes; at most {} per robot", request.meshes_size(),
                                    limits_.max_mesh_count));
  }
  int64_t total_bytes = static_cast<int64_t>(request.urdf().size() + request.srdf().size());
  for (const auto& [uri, bytes] : request.meshes())
    total_bytes += static_cast<int64_t>(bytes.size());
  if (total_bytes > limits_.max_total_bytes) {
    return InvalidField("meshes", "ROBOT_TOO_LARGE",
                        fmt::format("URDF, SRDF and meshes are {} bytes; at most {} per robot",
                                    total_bytes, limits_.max_total_bytes));
  }
  return absl::OkStatus();
}

kinematics::RobotSource RobotSourceOf(const v1::RegisterRobotRequest& request) {
  kinematics::RobotSource source;
  source.urdf_xml = request.urdf();
  source.srdf_xml = request.srdf();
  source.name = "RegisterRobotRequest.urdf";
  source.srdf_name = "RegisterRobotRequest.srdf";
  source.read_mesh = [&request](std::string_view uri) -> StatusOr<std::string> {
    auto it = request.meshes().find(std::string(uri));
    if (it == request.meshes().end()) {
      return WithField(InvalidArgument("MESH_NOT_IN_BUNDLE",
                                       fmt::format("meshes: '{}' is referenced by the URDF but "
                                                   "was not sent",
                                                   uri)),
                       "meshes");
    }
    return it->second;
  };
  return source;
}

int RobotRegistry::Restore(DurableStore* store) {
  int restored = 0;
  for (const DurableRecord& record : store->Load(RecordKind::kRobot)) {
    v1::RegisterRobotRequest request;
    Status status = request.ParseFromString(record.payload)
                        ? CheckLimits(request)
                        : absl::DataLossError("the payload is not a RegisterRobotRequest");
    if (status.ok()) {
      auto registered =
          Register(record.tenant, RobotSourceOf(request), request.base_joint_type(),
                   request.allow_no_collision_geometry(), request.joint_limits_yaml());
      status = registered.status();
      // Content ids: a loader that hashes otherwise gives the robot a new
      // one, under which it is kept from now on.
      if (registered.ok() && registered->robot->info.robot_id() != record.id) {
        const std::string& id = registered->robot->info.robot_id();
        status = store->Put(RecordKind::kRobot, record.tenant, id, record.payload);
        if (status.ok()) status = store->Remove(RecordKind::kRobot, record.tenant, record.id);
        LogInfo("robot_id_changed", {{"file", record.file}, {"was", record.id}, {"now", id}});
      }
    }
    if (!status.ok()) {
      LogNotRestored("robot_not_restored", record, status);
      continue;
    }
    ++restored;
  }
  std::lock_guard write(write_mu_);
  store_ = store;
  return restored;
}

StatusOr<RobotRegistry::Registration> RobotRegistry::Register(
    std::string_view tenant, const kinematics::RobotSource& source,
    v1::BaseJointType base_joint_type, bool allow_no_collision_geometry,
    const std::string& joint_limits_yaml) {
  if (!v1::BaseJointType_IsValid(base_joint_type)) {
    return InvalidField("base_joint_type", "UNKNOWN_BASE_JOINT_TYPE",
                        fmt::format("base_joint_type = {} is not a known value",
                                    static_cast<int>(base_joint_type)));
  }
  // The meshes the loader actually reads are the ones the id covers.
  std::map<std::string, std::string> read;
  kinematics::RobotSource recording = source;
  recording.read_mesh = [&](std::string_view uri) -> StatusOr<std::string> {
    TRAJOPT_ASSIGN_OR_RETURN(std::string bytes, source.read_mesh(uri));
    read[std::string(uri)] = bytes;
    return bytes;
  };
  kinematics::LoadOptions options;
  options.base = ToBaseJoint(base_joint_type);
  options.parse_mesh = parse_mesh_;
  TRAJOPT_ASSIGN_OR_RETURN(std::shared_ptr<const kinematics::RobotModel> model,
                           kinematics::RobotModel::Load(recording, options));
  collision::RobotGeometryOptions geometry_options;
  geometry_options.allow_no_collision_geometry = allow_no_collision_geometry;
  Eigen::VectorXd max_acceleration =
      Eigen::VectorXd::Constant(model->num_dofs(), std::numeric_limits<double>::quiet_NaN());
  if (!joint_limits_yaml.empty()) {
    auto parsed = io::ParseJointLimitsYaml(joint_limits_yaml, *model, "joint_limits_yaml");
    if (!parsed.ok()) return WithField(parsed.status(), "joint_limits_yaml");
    max_acceleration = *std::move(parsed);
  }
  TRAJOPT_ASSIGN_OR_RETURN(std::shared_ptr<const collision::RobotGeometry> geometry,
                           collision::RobotGeometry::Build(std::move(model), geometry_options));

  Sha256 hash;
  hash.Add("trajopt.v1.robot");
  // The base the model has, so that UNSPECIFIED and the type the SRDF gives
  // name one robot.
  hash.Add(std::to_string(static_cast<int>(geometry->model->base_joint())));
  hash.Add(source.urdf_xml);
  hash.Add(source.srdf_xml);
  hash.Add(joint_limits_yaml);
  for (const auto& [uri, bytes] : read) {
    hash.Add(uri);
    hash.Add(bytes);
  }
  auto robot = std::make_shared<RegisteredRobot>();
  robot->geometry = std::move(geometry);
  robot->max_acceleration = std::move(max_acceleration);
  robot->info.set_robot_id("sha256:" + hash.HexDigest());
  robot->info.set_base_joint_type(ToProto(robot->geometry->model->base_joint()));
  robot->info.set_mesh_count(static_cast<int>(read.size()));
  int64_t used_bytes = static_cast<int64_t>(source.urdf_xml.size() + source.srdf_xml.size());
  for (const auto& [uri, bytes] : read) used_bytes += static_cast<int64_t>(bytes.size());
  robot->info.set_total_size_bytes(used_bytes);
  Describe(*robot->geometry->model, &robot->info);

  const std::string& robot_id = robot->info.robot_id();
  std::lock_guard write(write_mu_);
  std::unique_lock lock(mu_);
  for (const std::string_view scope : {tenant, std::string_view()}) {
    if (auto it = robots_.find(ScopedKey(scope, robot_id)); it != robots_.end()) {
      return Registration{it->second, true};
    }
  }
  if (stored_bytes_ + used_bytes > limits_.max_stored_bytes) {
    return StorageFull("the robots held", stored_bytes_, used_bytes, limits_.max_stored_bytes,
                       "--max-robot-bytes");
  }
  TRAJOPT_RETURN_IF_ERROR(CheckTenantBudget("this tenant's robots", tenant,
                                            HeldBy(tenant_bytes_, tenant), used_bytes,
                                            limits_.max_tenant_bytes, "--tenant-max-robot-bytes"));
  if (store_ != nullptr) {
    // What Restore registers again: the request as the loader used it.
    v1::RegisterRobotRequest record;
    record.set_urdf(source.urdf_xml);
    record.set_srdf(source.srdf_xml);
    record.mutable_meshes()->insert(read.begin(), read.end());
    record.set_base_joint_type(base_joint_type);
    record.set_allow_no_collision_geometry(allow_no_collision_geometry);
    record.set_joint_limits_yaml(joint_limits_yaml);
    // Not across the write: lookups go on. Changes hold write_mu_, so what
    // was checked above still holds after it.
    lock.unlock();
    TRAJOPT_RETURN_IF_ERROR(
        store_->Put(RecordKind::kRobot, tenant, robot_id, record.SerializeAsString()));
    lock.lock();
  }
  stored_bytes_ += used_bytes;
  AddHeld(&tenant_bytes_, tenant, used_bytes);
  auto it = robots_.emplace(ScopedKey(tenant, robot_id), robot).first;
  // What MoveIt would warn about too (an SRDF pair naming a link the URDF
  // lacks, a floating virtual joint): accepted, and said once.
  for (const std::string& warning : robot->geometry->model->warnings()) {
    LogWarn("robot_model_warning", {{"robot_id", robot_id}, {"warning", warning}});
  }
  return Registration{it->second, false};
}

std::shared_ptr<const RegisteredRobot> RobotRegistry::Find(std::string_view tenant,
                                                           std::string_view robot_id) const {
  std::lock_guard lock(mu_);
  for (const std::string_view scope : {tenant, std::string_view()}) {
    if (auto it = robots_.find(ScopedKey(scope, robot_id)); it != robots_.end()) return it->second;
  }
  return nullptr;
}

StatusOr<std::shared_ptr<const RegisteredRobot>> RobotRegistry::Get(std::string_view tenant,
                                                                    std::string_view robot_id,
                                                                    std::string_view field) const {
  auto robot = Find(tenant, robot_id);
  if (robot == nullptr) return UnknownRobot(robot_id, field);
  return robot;
}

std::vector<std::shared_ptr<const RegisteredRobot>> RobotRegistry::List(
    std::string_view tenant) const {
  std::lock_guard lock(mu_);
  std::vector<std::shared_ptr<const RegisteredRobot>> out;
  for (const auto& [key, robot] : robots_) {
    if (InScope(tenant, key) || InScope("", key)) out.push_back(robot);
  }
  return out;
}

Status RobotRegistry::Delete(std::string_view tenant, std::string_view robot_id) {
  std::lock_guard write(write_mu_);
  std::unique_lock lock(mu_);
  auto it = robots_.find(ScopedKey(tenant, robot_id));
  if (it == robots_.end()) {
    if (!tenant.empty() && robots_.contains(ScopedKey("", robot_id))) {
      return WithField(
          PermissionDenied("SHARED_ROBOT", fmt::format("robot_id: robot '{}' was loaded at start "
                                                       "(--model-dir) and is shared by every "
                                                       "tenant: it cannot be deleted",
                                                       robot_id)),
          "robot_id");
    }
    return UnknownRobot(robot_id, "robot_id");
  }
  if (store_ != nullptr) {
    // Not across the write: lookups go on. Changes hold write_mu_, so `it`
    // stays valid.
    lock.unlock();
    TRAJOPT_RETURN_IF_ERROR(store_->Remove(RecordKind::kRobot, tenant, robot_id));
    lock.lock();
  }
  const int64_t bytes = it->second->info.total_size_bytes();
  stored_bytes_ -= bytes;
  AddHeld(&tenant_bytes_, tenant, -bytes);
  robots_.erase(it);
  return absl::OkStatus();
}

int RobotRegistry::size() const {
  std::lock_guard lock(mu_);
  return static_cast<int>(robots_.size());
}

int64_t RobotRegistry::stored_bytes() const {
  std::lock_guard lock(mu_);
  return stored_bytes_;
}

StatusOr<collision::Scene> SceneRegistry::ToWorld(
    std::string_view tenant, const v1::SceneFrame& frame,
    const google::protobuf::RepeatedPtrField<v1::SceneObject>& objects,
    std::string_view field) const {
  Eigen::Isometry3d X_WF = Eigen::Isometry3d::Identity();
  const std::string frame_field = fmt::format("{}frame", field);
  if (!frame.robot_id().empty()) {
    TRAJOPT_ASSIGN_OR_RETURN(auto robot,
                             robots_->Get(tenant, frame.robot_id(), frame_field + ".robot_id"));
    const kinematics::RobotModel& model = *robot->geometry->model;
    std::optional<int> link =
        frame.link().empty() ? std::optional<int>(0) : model.FindLink(frame.link());
    if (!link) {
      return InvalidField(frame_field + ".link", "UNKNOWN_LINK",
                          fmt::format("{}.link = '{}' is not a link of robot '{}'", frame_field,
                                      frame.link(), model.name()));
    }
    // A frame that moves with the robot would make the obstacles move with
    // the configuration; only links no DOF moves give a fixed world pose.
    if (!model.supporting_dofs(*link).empty()) {
      return InvalidField(
          frame_field + ".link", "FRAME_NOT_FIXED",
          fmt::format("{}.link = '{}' is moved by the robot's joints; a scene frame "
                      "must be fixed in the world",
                      frame_field, frame.link()));
    }
    kinematics::KinematicsState state(model);
    kinematics::ForwardKinematics(model, model.default_configuration(), &state);
    X_WF = state.X_WL(*link);
  } else if (!frame.link().empty()) {
    return InvalidField(
        frame_field + ".robot_id", "MISSING_ROBOT",
        fmt::format("{}.link = '{}' needs the robot_id it belongs to", frame_field, frame.link()));
  }
  return SceneFromProto(objects, X_WF, field);
}

StatusOr<std::shared_ptr<const StoredScene>> SceneRegistry::Create(std::string_view tenant,
                                                                   v1::Scene scene) {
  TRAJOPT_RETURN_IF_ERROR(CheckIdLength(scene.scene_id(), "scene.scene_id"));
  if (scene.scene_id().empty()) scene.set_scene_id(RandomId("scene"));
  scene.set_version(1);
  return Add(tenant, std::move(scene));
}

int SceneRegistry::Restore(DurableStore* store) {
  int restored = 0;
  for (const DurableRecord& record : store->Load(RecordKind::kScene)) {
    v1::Scene scene;
    Status status;
    if (!scene.ParseFromString(record.payload)) {
      status = absl::DataLossError("the payload is not a Scene");
    } else if (scene.scene_id() != record.id || scene.version() < 1) {
      status = absl::DataLossError(fmt::format("the payload is scene '{}' at version {}",
                                               scene.scene_id(), scene.version()));
    } else {
      status = CheckIdLength(scene.scene_id(), "scene.scene_id");
    }
    if (status.ok()) status = Add(record.tenant, std::move(scene)).status();
    if (!status.ok()) {
      LogNotRestored("scene_not_restored", record, status);
      continue;
    }
    ++restored;
  }
  std::lock_guard write(write_mu_);
  store_ = store;
  return restored;
}

StatusOr<std::shared_ptr<const StoredScene>> SceneRegistry::Add(std::string_view tenant,
                                                                v1::Scene scene) {
  auto stored = std::make_shared<StoredScene>();
  stored->size_bytes = static_cast<int64_t>(scene.ByteSizeLong()) + WorldBytes(scene.objects());
  // Before converting anything.
  TRAJOPT_RETURN_IF_ERROR(CheckBudget(tenant, "", stored->size_bytes));
  TRAJOPT_ASSIGN_OR_RETURN(collision::Scene world,
                           ToWorld(tenant, scene.frame(), scene.objects(), "scene."));
  TRAJOPT_ASSIGN_OR_RETURN(stored->world, planning::PreparedScene::Build(world));
  stored->scene = std::move(scene);
  const std::string key = ScopedKey(tenant, stored->scene.scene_id());
  std::lock_guard write(write_mu_);
  std::unique_lock lock(mu_);
  if (scenes_.contains(key)) {
    return WithField(
        AlreadyExists("SCENE_EXISTS", fmt::format("scene.scene_id: scene '{}' exists; update it "
                                                  "instead",
                                                  stored->scene.scene_id())),
        "scene.scene_id");
  }
  TRAJOPT_RETURN_IF_ERROR(CheckBudgetLocked(tenant, "", stored->size_bytes));
  if (store_ != nullptr) {
    // Not across the write: lookups go on; changes hold write_mu_.
    lock.unlock();
    TRAJOPT_RETURN_IF_ERROR(store_->Put(RecordKind::kScene, tenant, stored->scene.scene_id(),
                                        stored->scene.SerializeAsString()));
    lock.lock();
  }
  stored_bytes_ += stored->size_bytes;
  AddHeld(&tenant_bytes_, tenant, stored->size_bytes);
  scenes_.emplace(key, stored);
  return stored;
}

StatusOr<std::shared_ptr<const StoredScene>> SceneRegistry::Update(
    std::string_view tenant, const v1::UpdateSceneRequest& request) {
  auto stored = std::make_shared<StoredScene>();
  const int64_t world_bytes = WorldBytes(request.objects());
  stored->scene.set_scene_id(request.scene_id());
  *stored->scene.mutable_frame() = request.frame();
  *stored->scene.mutable_objects() = request.objects();
  const std::string key = ScopedKey(tenant, request.scene_id());
  TRAJOPT_RETURN_IF_ERROR(
      CheckBudget(tenant, key, static_cast<int64_t>(stored->scene.ByteSizeLong()) + world_bytes));
  TRAJOPT_ASSIGN_OR_RETURN(collision::Scene world,
                           ToWorld(tenant, request.frame(), request.objects(), ""));
  TRAJOPT_ASSIGN_OR_RETURN(stored->world, planning::PreparedScene::Build(world));
  std::lock_guard write(write_mu_);
  std::unique_lock lock(mu_);
  auto it = scenes_.find(key);
  if (it == scenes_.end()) {
    return UnknownScene(request.scene_id(), "scene_id");
  }
  const int64_t current = it->second->scene.version();
  if (request.expected_version() != current) {
    return WithField(Aborted("SCENE_VERSION_STALE",
                             fmt::format("expected_version = {}; scene '{}' is at version {}",
                                         request.expected_version(), request.scene_id(), current)),
                     "expected_version");
  }
  stored->scene.set_version(current + 1);
  stored->size_bytes = static_cast<int64_t>(stored->scene.ByteSizeLong()) + world_bytes;
  TRAJOPT_RETURN_IF_ERROR(CheckBudgetLocked(tenant, key, stored->size_bytes));
  if (store_ != nullptr) {
    // Not across the write: lookups go on. Changes hold write_mu_, so `it`
    // and the version stay as checked.
    lock.unlock();
    TRAJOPT_RETURN_IF_ERROR(store_->Put(RecordKind::kScene, tenant, request.scene_id(),
                                        stored->scene.SerializeAsString()));
    lock.lock();
  }
  stored_bytes_ += stored->size_bytes - it->second->size_bytes;
  AddHeld(&tenant_bytes_, tenant, stored->size_bytes - it->second->size_bytes);
  it->second = stored;
  return stored;
}

Status SceneRegistry::CheckInline(const v1::Scene& scene) const {
  const int64_t bytes = static_cast<int64_t>(scene.ByteSizeLong()) + WorldBytes(scene.objects());
  if (bytes <= limits_.max_inline_bytes) return absl::OkStatus();
  return WithField(
      WithReason(absl::ResourceExhaustedError(fmt::format(
                     "inline_scene would take {} bytes; this server allows at most {} per plan "
                     "(--max-inline-scene-bytes): store it with CreateScene and name it instead",
                     bytes, limits_.max_inline_bytes)),
                 "INLINE_SCENE_TOO_LARGE"),
      "inline_scene");
}

Status SceneRegistry::CheckBudget(std::string_view tenant, std::string_view replaced,
                                  int64_t adding) const {
  std::lock_guard lock(mu_);
  return CheckBudgetLocked(tenant, replaced, adding);
}

Status SceneRegistry::CheckBudgetLocked(std::string_view tenant, std::string_view replaced,
                                        int64_t adding) const {
  int64_t replaced_bytes = 0;
  if (auto it = scenes_.find(replaced); it != scenes_.end())
    replaced_bytes = it->second->size_bytes;
  const int64_t others = stored_bytes_ - replaced_bytes;
  if (others + adding > limits_.max_stored_bytes) {
    return StorageFull("the stored scenes", others, adding, limits_.max_stored_bytes,
                       "--max-scene-bytes");
  }
  return CheckTenantBudget("this tenant's scenes", tenant,
                           HeldBy(tenant_bytes_, tenant) - replaced_bytes, adding,
                           limits_.max_tenant_bytes, "--tenant-max-scene-bytes");
}

StatusOr<std::shared_ptr<const StoredScene>> SceneRegistry::Get(std::string_view tenant,
                                                                const std::string& scene_id,
                                                                int64_t version,
                                                                std::string_view field) const {
  std::shared_ptr<const StoredScene> stored;
  {
    std::lock_guard lock(mu_);
    auto it = scenes_.find(ScopedKey(tenant, scene_id));
    if (it != scenes_.end()) stored = it->second;
  }
  if (stored == nullptr) {
    return UnknownScene(scene_id, fmt::format("{}scene_id", field));
  }
  if (version != 0 && version != stored->scene.version()) {
    const std::string f = fmt::format("{}version", field);
    return WithField(
        Aborted("SCENE_VERSION_STALE", fmt::format("{} = {}; scene '{}' is at version {}", f,
                                                   version, scene_id, stored->scene.version())),
        f);
  }
  return stored;
}

std::vector<std::shared_ptr<const StoredScene>> SceneRegistry::List(std::string_view tenant) const {
  std::lock_guard lock(mu_);
  std::vector<std::shared_ptr<const StoredScene>> out;
  for (const auto& [key, scene] : scenes_) {
    if (InScope(tenant, key)) out.push_back(scene);
  }
  return out;
}

Status SceneRegistry::Remove(std::string_view tenant, std::string_view scene_id) {
  std::lock_guard write(write_mu_);
  std::unique_lock lock(mu_);
  auto it = scenes_.find(ScopedKey(tenant, scene_id));
  if (it == scenes_.end()) {
    return UnknownScene(scene_id, "scene_id");
  }
  if (store_ != nullptr) {
    lock.unlock();
    TRAJOPT_RETURN_IF_ERROR(store_->Remove(RecordKind::kScene, tenant, scene_id));
    lock.lock();
  }
  stored_bytes_ -= it->second->size_bytes;
  AddHeld(&tenant_bytes_, tenant, -it->second->size_bytes);
  scenes_.erase(it);
  return absl::OkStatus();
}

int SceneRegistry::size() const {
  std::lock_guard lock(mu_);
  return static_cast<int>(scenes_.size());
}

int64_t SceneRegistry::stored_bytes() const {
  std::lock_guard lock(mu_);
  return stored_bytes_;
}

}  // namespace trajopt::server
