#pragma once
// The models the server keeps in memory. Robots are immutable and shared
// (shared_ptr<const RobotModel>); scenes are replaced whole on update, so a
// plan that looked one up keeps a consistent snapshot. The mutex guards the
// maps only: it is held for lookups and inserts, never while loading a robot,
// building a scene's collision worlds or planning.
//
// With --data-dir (Restore) every change is also written to a DurableStore
// before the call returns, so a change acknowledged to a client survives a
// crash. Changes then take one more lock, held across that write and the
// map update (not across loading or building), so that the file and the
// map change in the same order; lookups do not take it.
//
// Every call names the tenant it is for (server/tenants.h; "" on a server
// without --tokens). A tenant sees only what it created, plus the robots
// loaded from --model-dir: another tenant's robot, scene or cell is
// NOT_FOUND with the reason a missing one has, so ids cannot be probed.

#include <cstdint>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <string_view>
#include <vector>

#include "engine/collision/robot_geometry.h"
#include "engine/collision/scene.h"
#include "engine/common/status.h"
#include "engine/kinematics/robot_model.h"
#include "engine/planning/planner.h"
#include "server/durable_store.h"
#include "server/mesh_sandbox.h"
#include "trajopt/v1/trajopt.pb.h"

namespace trajopt::server {

struct RobotLimits {
  int64_t max_total_bytes = 256ll << 20;  // URDF + SRDF + meshes of one robot
  int max_mesh_count = 512;
  // URDF + SRDF + meshes of every robot held: past it, RegisterRobot is
  // RESOURCE_EXHAUSTED / STORAGE_FULL until robots are deleted.
  int64_t max_stored_bytes = 1ll << 30;
  // The same for the robots of one tenant (not the shared ones), past which
  // it is TENANT_STORAGE_FULL; 0: no such limit.
  int64_t max_tenant_bytes = 0;
  MeshSandboxLimits mesh_parser;  // each mesh file is parsed in a child process
};

struct SceneLimits {
  // The memory every stored scene holds: its proto plus its collision
  // worlds, estimated at 2,500 bytes per object and 1,000 per mesh triangle.
  // Past it, CreateScene and UpdateScene are RESOURCE_EXHAUSTED /
  // STORAGE_FULL, before any world is built.
  int64_t max_stored_bytes = 1ll << 30;
  // The same for the scenes of one tenant (TENANT_STORAGE_FULL); 0: none.
  int64_t max_tenant_bytes = 0;
  // The same count for one plan's inline scene, whose worlds a worker
  // builds for that plan alone: past it the plan is RESOURCE_EXHAUSTED /
  // INLINE_SCENE_TOO_LARGE. Workers plus queued plans times this bounds
  // what inline scenes hold.
  int64_t max_inline_bytes = 256ll << 20;
};

// A tenant's robots, scenes and cells (cell_store.h) are held under the key
// "TENANT/ID", so that ids stay what the client chose (or the content hash)
// and two tenants may use the same one. The scope "" ("/ID") holds the
// robots loaded from --model-dir, which every tenant reads and none may
// delete, and everything on a server without --tokens. Tenant names are not
// empty and have no '/' (tenants.h): a key's first '/' ends its scope,
// whatever '/' the id has, so no id a client sends reaches into another
// scope.
std::string ScopedKey(std::string_view tenant, std::string_view id);
bool InScope(std::string_view tenant, std::string_view key);

struct RegisteredRobot {
  // Built at registration, shared by every plan of the robot.
  std::shared_ptr<const collision::RobotGeometry> geometry;
  // Per model DOF from RegisterRobotRequest.joint_limits_yaml, NaN where
  // none was given (io::ParseJointLimitsYaml).
  Eigen::VectorXd max_acceleration;
  v1::Robot info;  // what GetRobot returns
};

class RobotRegistry {
 public:
  explicit RobotRegistry(RobotLimits limits = {})
      : limits_(limits), parse_mesh_(SandboxedMeshParser(limits.mesh_parser)) {}

  // Loads the robot (outside the lock) and stores it for `tenant` under its
  // content id: sha256 of the base joint type, URDF, SRDF and the meshes the
  // loader read (so unreferenced extra meshes do not change the id, and a
  // robot loaded from disk gets the id its files get over the wire). Returns
  // the robot and whether the tenant had it already (its own or a shared one:
  // another tenant's copy does not count, and is not shared).
  struct Registration {
    std::shared_ptr<const RegisteredRobot> robot;
    bool already_registered = false;
  };
  StatusOr<Registration> Register(std::string_view tenant, const kinematics::RobotSource& source,
                                  v1::BaseJointType base_joint_type,
                                  bool allow_no_collision_geometry = false,
                                  const std::string& joint_limits_yaml = "");

  // Checks a RegisterRobot request against the limits (INVALID_ARGUMENT
  // TOO_MANY_MESHES / ROBOT_TOO_LARGE).
  Status CheckLimits(const v1::RegisterRobotRequest& request) const;

  // Registers the robots `store` holds, each under its tenant through
  // CheckLimits and Register as a RegisterRobot request is (one that fails
  // is logged, robot_not_restored, and skipped), and from then on writes
  // every registration and delete to `store` before it returns: the
  // request's URDF, SRDF, joint limits and the meshes the loader read. Call
  // once, before serving, after --model-dir. Returns the robots restored.
  int Restore(DurableStore* store);

  // The tenant's robot, else the shared one of that id; nullptr when neither.
  std::shared_ptr<const RegisteredRobot> Find(std::string_view tenant,
                                              std::string_view robot_id) const;
  // NotFound (UNKNOWN_ROBOT) naming `field` when unknown.
  StatusOr<std::shared_ptr<const RegisteredRobot>> Get(std::string_view tenant,
                                                       std::string_view robot_id,
                                                       std::string_view field) const;
  // The tenant's robots and the shared ones.
  std::vector<std::shared_ptr<const RegisteredRobot>> List(std::string_view tenant) const;
  // NOT_FOUND UNKNOWN_ROBOT naming "robot_id" when the tenant sees no such
  // robot; PERMISSION_DENIED SHARED_ROBOT when it is a shared one (loaded
  // from --model-dir) and the tenant is not "".
  Status Delete(std::string_view tenant, std::string_view robot_id);
  int size() const;
  int64_t stored_bytes() const;  // held against RobotLimits::max_stored_bytes

 private:
  RobotLimits limits_;
  // One parser for every registration, so that its cap on concurrent
  // sandbox children holds across them.
  kinematics::MeshParser parse_mesh_;
  DurableStore* store_ = nullptr;  // --data-dir; null: memory only
  std::mutex write_mu_;            // held by every change across its write to store_
  mutable std::mutex mu_;
  std::map<std::string, std::shared_ptr<const RegisteredRobot>, std::less<>> robots_;  // ScopedKey
  int64_t stored_bytes_ = 0;                                  // total_size_bytes of robots_
  std::map<std::string, int64_t, std::less<>> tenant_bytes_;  // the same per tenant
};

// The source a RegisterRobot request describes: its URDF, SRDF and meshes
// (a URI it does not carry is INVALID_ARGUMENT MESH_NOT_IN_BUNDLE). It
// reads `request`, which must outlive it.
kinematics::RobotSource RobotSourceOf(const v1::RegisterRobotRequest& request);

// Ids a client may choose (scenes, cells, requests) are echoed in logs and
// errors: ID_TOO_LONG naming `field` past collision::kMaxIdBytes.
Status CheckIdLength(std::string_view id, std::string_view field);
// "<kind>-<16 random hex digits>", for a resource the client did not name.
std::string RandomId(std::string_view kind);

struct StoredScene {
  v1::Scene scene;  // as given (objects in the scene's frame), with id and version
  // The objects posed in the world, with the planner's collision worlds
  // built once, when the scene is stored, for every plan in it.
  std::shared_ptr<const planning::PreparedScene> world;
  // Its proto's size and an estimate of its collision worlds' (registry.cc),
  // held to SceneLimits.
  int64_t size_bytes = 0;
};

class SceneRegistry {
 public:
  SceneRegistry(const RobotRegistry* robots, SceneLimits limits = {})
      : robots_(robots), limits_(limits) {}

  // Stores `scene` for `tenant` at version 1; picks a random id when
  // scene_id is empty. ALREADY_EXISTS (SCENE_EXISTS) when the tenant has a
  // scene of that id.
  StatusOr<std::shared_ptr<const StoredScene>> Create(std::string_view tenant, v1::Scene scene);
  // Replaces frame and objects when the scene is at `expected_version`;
  // ABORTED (SCENE_VERSION_STALE) otherwise.
  StatusOr<std::shared_ptr<const StoredScene>> Update(std::string_view tenant,
                                                      const v1::UpdateSceneRequest& request);
  // NotFound (UNKNOWN_SCENE) naming `field` when unknown; ABORTED
  // (SCENE_VERSION_STALE) when `version` is non-zero and not current.
  StatusOr<std::shared_ptr<const StoredScene>> Get(std::string_view tenant,
                                                   const std::string& scene_id, int64_t version,
                                                   std::string_view field) const;
  std::vector<std::shared_ptr<const StoredScene>> List(std::string_view tenant) const;
  // NOT_FOUND UNKNOWN_SCENE naming "scene_id" when the tenant has no such
  // scene; DURABLE_WRITE_FAILED when its file could not be deleted.
  Status Remove(std::string_view tenant, std::string_view scene_id);
  int size() const;
  int64_t stored_bytes() const;  // held against SceneLimits::max_stored_bytes

  // RESOURCE_EXHAUSTED (INLINE_SCENE_TOO_LARGE) when an inline scene would
  // hold more than SceneLimits::max_inline_bytes.
  Status CheckInline(const v1::Scene& scene) const;

  // Stores the scenes `store` holds, each under its tenant at its version,
  // through the checks and conversion of Create (one that fails, e.g. whose
  // frame names a robot that is gone, is logged, scene_not_restored, and
  // skipped), and from then on writes every create, update and delete to
  // `store` before it returns. Call once, before serving, after the robots'
  // Restore. Returns the scenes restored.
  int Restore(DurableStore* store);

  // Checks and converts a scene's objects into the world frame (used for
  // stored and inline scenes alike), the frame's robot being one `tenant`
  // sees; `field` prefixes error fields.
  StatusOr<collision::Scene> ToWorld(
      std::string_view tenant, const v1::SceneFrame& frame,
      const google::protobuf::RepeatedPtrField<v1::SceneObject>& objects,
      std::string_view field) const;

 private:
  // Create's and Restore's: checks, converts and stores `scene` (id and
  // version set) for `tenant`.
  StatusOr<std::shared_ptr<const StoredScene>> Add(std::string_view tenant, v1::Scene scene);

  const RobotRegistry* robots_;
  SceneLimits limits_;
  DurableStore* store_ = nullptr;  // --data-dir; null: memory only
  std::mutex write_mu_;            // held by every change across its write to store_
  mutable std::mutex mu_;
  // STORAGE_FULL unless the scenes held, less the one under the key
  // `replaced` (if any), plus `adding` bytes fit the budget; then
  // TENANT_STORAGE_FULL unless the same holds for the tenant's.
  Status CheckBudget(std::string_view tenant, std::string_view replaced, int64_t adding) const;
  Status CheckBudgetLocked(std::string_view tenant, std::string_view replaced,
                           int64_t adding) const;  // mu_ held

  std::map<std::string, std::shared_ptr<const StoredScene>, std::less<>> scenes_;  // ScopedKey
  int64_t stored_bytes_ = 0;                                  // size_bytes of scenes_
  std::map<std::string, int64_t, std::less<>> tenant_bytes_;  // the same per tenant
};

}  // namespace trajopt::server
