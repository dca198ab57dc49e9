#pragma once
// The C++ client of trajopt-service: register robots from URDF files (with
// the meshes they reference), push MoveIt scenes, plan (unary or streamed),
// keep multi-robot cells (plan and commit motions in them) and ask the
// standard health service.
//
// Errors come back as trajopt::Status with the gRPC code, the server's
// message and the ErrorInfo reason attached (trajopt::ReasonOf).
//
// Security: ClientOptions turns on TLS (a CA to trust, a client certificate
// for servers with --tls-client-ca) and a bearer token, sent as
// `authorization: Bearer <token>` on every call, re-registrations included,
// so that what a client registers is its tenant's (server/README.md).
//
// Scale-out: the client remembers what it registered. When a plan names a
// robot or scene the server does not know (NOT_FOUND, UNKNOWN_ROBOT /
// UNKNOWN_SCENE: e.g. a replica started after the registration, or one behind
// a load balancer that never saw it), it registers them again and retries, up
// to ClientOptions::max_reregistrations times. Robot ids are content hashes,
// so the retry names the same id. Several addresses are balanced per call
// with gRPC's round_robin policy.
//
// The re-registration must reach the replica that said NOT_FOUND, which a
// per-call balancer may not pick again (with a strict rotation over three
// replicas it never would). With several addresses the client therefore
// re-registers on every one of them, each over its own channel. Behind one
// address (a proxy, a DNS name) every call carries the metadata
// `x-trajopt-affinity`: a random key, shared by a plan and the
// re-registrations and retries it triggers. A proxy that hashes on it
// (deploy/nginx/trajopt-grpc.conf.in) sends them to the same replica; other
// balancers ignore it.
//
// Cells are not re-created that way: a cell's revision is shared state that
// a copy on another replica would fork, so the calls on cells return the
// server's NOT_FOUND (UNKNOWN_CELL) as it is.

#include <chrono>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include <grpcpp/grpcpp.h>

#include "engine/collision/scene.h"
#include "engine/common/status.h"
#include "engine/io/cell_file.h"
#include "engine/kinematics/robot_model.h"
#include "engine/planning/humanoid_planner.h"
#include "engine/planning/planner.h"
#include "trajopt/v1/humanoid.grpc.pb.h"
#include "trajopt/v1/needle.grpc.pb.h"
#include "trajopt/v1/trajopt.grpc.pb.h"

namespace trajopt::client {

struct ClientOptions {
  // host:port of one server, or several (one channel, round_robin over them).
  std::vector<std::string> addresses;
  std::chrono::milliseconds timeout{60'000};  // deadline of every call
  int max_message_bytes = 64 << 20;
  // Re-register-and-retry rounds one plan may take after NOT_FOUND.
  int max_reregistrations = 3;
  // TLS, when `tls` is set or any field below is (the files are PEM).
  bool tls = false;
  std::string tls_ca_file;    // roots the server's certificate must chain to; empty: the system's
  std::string tls_cert_file;  // this client's certificate chain, for --tls-client-ca servers
  std::string tls_key_file;   // its private key
  // The name the server's certificate must carry, when it is not the host
  // of the address (an IP the certificate does not list, several addresses).
  std::string tls_server_name;
  // Sent as `authorization: Bearer <token>` on every call, for servers with
  // --tokens. Without TLS it crosses the network in plaintext.
  std::string token;
};

// The metadata key that ties a plan to its re-registrations and retries.
inline constexpr char kAffinityMetadataKey[] = "x-trajopt-affinity";

// The request a URDF needs: the XML, the SRDF, and every collision mesh it
// names, read with the kinematics layer's URI resolution (package:// as ROS
// resolves it, with `package_paths` as ROS_PACKAGE_PATH; file://, relative).
StatusOr<v1::RegisterRobotRequest> RobotRequestFromFiles(
    const std::string& urdf_path, const std::string& srdf_path,
    const std::vector<std::string>& package_paths = {});

// Engine -> wire for what the client sends.
void ToProto(const collision::Scene& scene,
             google::protobuf::RepeatedPtrField<v1::SceneObject>* out);
// Names every joint, so the server checks them against its model.
void ToProto(const planning::PlanRequest& request, const kinematics::RobotModel& model,
             v1::PlanRequest* out);
// A walk's shared settings as ToProto of its PlanRequest, its phases and
// posture; robot_id and the scene are the caller's.
void ToProto(const planning::HumanoidRequest& request, const kinematics::RobotModel& model,
             v1::PlanWalkRequest* out);

// The wire cell of a cell file (engine/io/cell_file.h) whose robots are
// registered as `robot_ids`, one per spec robot in order.
v1::Cell CellFromSpec(const io::CellSpec& spec, const std::vector<std::string>& robot_ids);

// A gRPC status as a trajopt::Status with the ErrorInfo reason attached.
Status FromGrpc(const grpc::Status& status);

// "sha256:<hex>" of a scene's frame and objects (deterministic protobuf
// bytes; id, version and object_count are not part of it): the id under
// which the same content is stored once, as robot ids are.
std::string SceneContentId(const v1::Scene& scene);
// A MoveIt PlanningScene YAML (engine/io) as a scene in the world frame,
// with its SceneContentId as scene_id.
StatusOr<v1::Scene> SceneFromYaml(const std::string& yaml_path);

class Client {
 public:
  static StatusOr<std::unique_ptr<Client>> Connect(const ClientOptions& options);

  StatusOr<v1::Robot> RegisterRobot(const v1::RegisterRobotRequest& request);
  StatusOr<v1::Robot> GetRobot(const std::string& robot_id);
  // Every page of ListRobots (SUMMARY: without joints, groups, link names).
  StatusOr<std::vector<v1::Robot>> ListRobots(v1::ListView view = v1::LIST_VIEW_SUMMARY);
  // Also forgets the robot for re-registration.
  Status DeleteRobot(const std::string& robot_id);
  StatusOr<v1::Scene> CreateScene(const v1::Scene& scene);
  StatusOr<v1::Scene> GetScene(const std::string& scene_id);
  // Every page of ListScenes (SUMMARY: without objects).
  StatusOr<std::vector<v1::Scene>> ListScenes(v1::ListView view = v1::LIST_VIEW_SUMMARY);
  Status DeleteScene(const std::string& scene_id);
  // Creates the scene of a MoveIt PlanningScene YAML (SceneFromYaml) under
  // `scene_id`, or under its content id when empty: then a scene already
  // stored with that id and the same content is returned as it is.
  StatusOr<v1::Scene> PushScene(const std::string& yaml_path, const std::string& scene_id = "");
  StatusOr<v1::Scene> UpdateScene(const v1::UpdateSceneRequest& request);
  // Points `request` at the stored scene of `scene`'s content id when the
  // server holds it with that content (at its current version), and gives
  // `scene` inline otherwise: nothing is stored for the plan.
  Status UseSceneForPlan(const v1::Scene& scene, v1::PlanRequest* request);

  StatusOr<v1::PlanResponse> Plan(const v1::PlanRequest& request);
  // Calls `progress` for every iteration event as it arrives; returns the
  // final result. Returning false from `progress` stops the plan with
  // CancelPlan: the result is then the best one so far (termination
  // CANCELLED). Only a server that cannot stop it that way (an error other
  // than UNKNOWN_PLAN, which means it finished) has the call cancelled,
  // which loses the result.
  using ProgressCallback = std::function<bool(const v1::IterationProgress&)>;
  StatusOr<v1::PlanResult> PlanStream(const v1::PlanRequest& request,
                                      const ProgressCallback& progress);
  // Stops the plans in flight with this request id, on every replica with
  // several addresses (with `affinity` as the plan's affinity key, when
  // known). Returns how many were stopped.
  StatusOr<int> CancelPlan(const std::string& request_id, const std::string& affinity = "");

  // Multi-robot cells (CellService). CommitMotion and PlanInCell with
  // commit are ABORTED (CELL_REVISION_STALE) when the cell moved on from the
  // revision they name: read it again, plan again, and retry.
  StatusOr<v1::Cell> CreateCell(const v1::Cell& cell);
  StatusOr<v1::Cell> GetCell(const std::string& cell_id);
  StatusOr<std::vector<v1::CellSummary>> ListCells();
  Status DeleteCell(const std::string& cell_id);
  StatusOr<v1::CommitMotionResponse> CommitMotion(const v1::CommitMotionRequest& request);
  StatusOr<v1::PlanInCellResponse> PlanInCell(const v1::PlanInCellRequest& request);

  // Needles and channel layouts (NeedlePlanner). A stored scene the plan
  // names is not re-registered.
  StatusOr<v1::PlanNeedlesResponse> PlanNeedles(const v1::PlanNeedlesRequest& request);
  // Statically stable humanoid walks (HumanoidPlanner), not re-registered either.
  StatusOr<v1::PlanWalkResponse> PlanWalk(const v1::PlanWalkRequest& request);

  // True when the server reports SERVING for `service` ("" = the server).
  StatusOr<bool> Health(const std::string& service = "");

  // Calls that re-registered something after NOT_FOUND (for tests and logs).
  int reregistrations() const;

 private:
  // `replicas`: one channel per address when there are several (empty
  // otherwise), for re-registration on each.
  Client(const ClientOptions& options, std::shared_ptr<grpc::Channel> channel,
         const std::vector<std::shared_ptr<grpc::Channel>>& replicas);
  // A context with the call deadline and `affinity` (a fresh key when empty)
  // as kAffinityMetadataKey.
  std::unique_ptr<grpc::ClientContext> NewContext(const std::string& affinity = "") const;
  // Re-sends the robot and scene `request` names when this client
  // registered them, with the plan's affinity key; false when it knows
  // neither.
  bool Reregister(const v1::PlanRequest& request, const std::string& affinity);

  ClientOptions options_;
  std::shared_ptr<grpc::Channel> channel_;
  std::unique_ptr<v1::RobotService::Stub> robots_;
  std::unique_ptr<v1::SceneService::Stub> scenes_;
  std::unique_ptr<v1::PlannerService::Stub> planner_;
  std::unique_ptr<v1::CellService::Stub> cells_;
  std::unique_ptr<v1::NeedlePlanner::Stub> needles_;
  std::unique_ptr<v1::HumanoidPlanner::Stub> walks_;
  struct Replica {
    std::unique_ptr<v1::RobotService::Stub> robots;
    std::unique_ptr<v1::SceneService::Stub> scenes;
    std::unique_ptr<v1::PlannerService::Stub> planner;
  };
  std::vector<Replica> replicas_;

  mutable std::mutex mu_;
  std::map<std::string, v1::RegisterRobotRequest> registered_robots_;  // by robot id
  std::map<std::string, v1::Scene> created_scenes_;                    // by scene id
  int reregistrations_ = 0;
};

}  // namespace trajopt::client
