#pragma once
// The gRPC services. Robot, scene and cell calls are short lookups, one
// robot load or one commit check, served on gRPC's synchronous thread pool.
// Plans (Plan, PlanStream, PlanInCell) use the callback API: the reactor
// validates the request, hands it to the worker pool and returns; the worker
// finishes the call (and writes the stream's events), so no gRPC thread ever
// waits for a solve.

#include <atomic>
#include <chrono>
#include <map>
#include <mutex>
#include <string>
#include <utility>

#include <grpcpp/grpcpp.h>

#include "server/cell_store.h"
#include "server/memory_governor.h"
#include "server/metrics.h"
#include "server/registry.h"
#include "server/tenants.h"
#include "server/worker_pool.h"
#include "trajopt/v1/trajopt.grpc.pb.h"

namespace trajopt::server {

class PlanTap;

// What every service reads; owned by the Server, outlives the services.
// What one plan may ask for, whatever its request says: past either limit a
// plan is INVALID_ARGUMENT / ABOVE_SERVER_LIMIT naming the field.
struct PlanLimits {
  std::chrono::milliseconds max_time{300'000};  // sco.time_limit (--max-plan-time-s)
  int max_iterations = 10'000;                  // sco.max_iterations (--max-plan-iterations)
};

struct ServiceContext {
  RobotRegistry* robots = nullptr;
  SceneRegistry* scenes = nullptr;
  CellStore* cells = nullptr;
  WorkerPool* pool = nullptr;
  Metrics* metrics = nullptr;
  // Requests larger than this get RESOURCE_EXHAUSTED / MESSAGE_TOO_LARGE
  // (gRPC itself rejects, without details, those over twice this size).
  int64_t max_message_bytes = 64 << 20;
  PlanLimits plan_limits;
  // Every call but health needs a bearer token of these (--tokens), which
  // names its tenant; null: one tenant, "", and no token.
  const TenantTokens* tokens = nullptr;
  // Plans in flight per tenant (--tenant-max-plans); null without tokens.
  TenantPlanLimit* tenant_plans = nullptr;
  // Told of every plan call (the viewer, server/viewer.h); null: nobody.
  PlanTap* plan_tap = nullptr;
  // Admits plans by their estimated peak memory (--memory-budget-mb).
  MemoryGovernor* memory = nullptr;
};

class RobotServiceImpl final : public v1::RobotService::Service {
 public:
  explicit RobotServiceImpl(ServiceContext context) : context_(context) {}
  grpc::Status RegisterRobot(grpc::ServerContext* ctx, const v1::RegisterRobotRequest* request,
                             v1::RegisterRobotResponse* response) override;
  grpc::Status GetRobot(grpc::ServerContext* ctx, const v1::GetRobotRequest* request,
                        v1::Robot* response) override;
  grpc::Status ListRobots(grpc::ServerContext* ctx, const v1::ListRobotsRequest* request,
                          v1::ListRobotsResponse* response) override;
  grpc::Status DeleteRobot(grpc::ServerContext* ctx, const v1::DeleteRobotRequest* request,
                           v1::DeleteRobotResponse* response) override;

 private:
  ServiceContext context_;
};

class SceneServiceImpl final : public v1::SceneService::Service {
 public:
  explicit SceneServiceImpl(ServiceContext context) : context_(context) {}
  grpc::Status CreateScene(grpc::ServerContext* ctx, const v1::CreateSceneRequest* request,
                           v1::Scene* response) override;
  grpc::Status GetScene(grpc::ServerContext* ctx, const v1::GetSceneRequest* request,
                        v1::Scene* response) override;
  grpc::Status ListScenes(grpc::ServerContext* ctx, const v1::ListScenesRequest* request,
                          v1::ListScenesResponse* response) override;
  grpc::Status UpdateScene(grpc::ServerContext* ctx, const v1::UpdateSceneRequest* request,
                           v1::Scene* response) override;
  grpc::Status DeleteScene(grpc::ServerContext* ctx, const v1::DeleteSceneRequest* request,
                           v1::DeleteSceneResponse* response) override;

 private:
  ServiceContext context_;
};

// Plan and PlanStream calls from admission until their answer, by tenant
// and request id, for CancelPlan. Each is its stop flag, which Stop sets
// and which stays valid until Remove.
class InFlightPlans {
 public:
  void Add(const std::string& tenant, const std::string& request_id, std::atomic<bool>* stop);
  void Remove(const std::string& tenant, const std::string& request_id, std::atomic<bool>* stop);
  // Sets the flags of the tenant's plans with this id; returns how many.
  int Stop(const std::string& tenant, const std::string& request_id);

 private:
  std::mutex mu_;
  std::multimap<std::pair<std::string, std::string>, std::atomic<bool>*> plans_;
};

class PlannerServiceImpl final : public v1::PlannerService::CallbackService {
 public:
  explicit PlannerServiceImpl(ServiceContext context) : context_(context) {}
  grpc::ServerUnaryReactor* Plan(grpc::CallbackServerContext* ctx, const v1::PlanRequest* request,
                                 v1::PlanResponse* response) override;
  grpc::ServerWriteReactor<v1::PlanEvent>* PlanStream(grpc::CallbackServerContext* ctx,
                                                      const v1::PlanRequest* request) override;
  // Answered on the gRPC thread: it only sets flags.
  grpc::ServerUnaryReactor* CancelPlan(grpc::CallbackServerContext* ctx,
                                       const v1::CancelPlanRequest* request,
                                       v1::CancelPlanResponse* response) override;

 private:
  ServiceContext context_;
  InFlightPlans in_flight_;
};

// Cell CRUD and CommitMotion are synchronous; PlanInCell goes through the
// worker pool as Plan does.
class CellServiceImpl final
    : public v1::CellService::WithCallbackMethod_PlanInCell<v1::CellService::Service> {
 public:
  explicit CellServiceImpl(ServiceContext context) : context_(context) {}
  grpc::Status CreateCell(grpc::ServerContext* ctx, const v1::CreateCellRequest* request,
                          v1::Cell* response) override;
  grpc::Status GetCell(grpc::ServerContext* ctx, const v1::GetCellRequest* request,
                       v1::Cell* response) override;
  grpc::Status ListCells(grpc::ServerContext* ctx, const v1::ListCellsRequest* request,
                         v1::ListCellsResponse* response) override;
  grpc::Status DeleteCell(grpc::ServerContext* ctx, const v1::DeleteCellRequest* request,
                          v1::DeleteCellResponse* response) override;
  grpc::Status CommitMotion(grpc::ServerContext* ctx, const v1::CommitMotionRequest* request,
                            v1::CommitMotionResponse* response) override;
  grpc::ServerUnaryReactor* PlanInCell(grpc::CallbackServerContext* ctx,
                                       const v1::PlanInCellRequest* request,
                                       v1::PlanInCellResponse* response) override;

 private:
  ServiceContext context_;
};

}  // namespace trajopt::server
