#pragma once
// The HumanoidPlanner service (trajopt/v1/humanoid.proto): statically stable
// multi-phase walks (engine/planning/humanoid_planner.h) on the worker pool.
// As Plan: the reactor authenticates, converts and validates the request
// and admits it (tenants, memory budget); a worker prepares the scene, plans
// the phases in order, each stopped through the engine's progress callback
// at the call's deadline, --max-plan-time-s or the client's cancel, and
// finishes the call.

#include <grpcpp/grpcpp.h>

#include "server/services.h"
#include "trajopt/v1/humanoid.grpc.pb.h"

namespace trajopt::server {

class HumanoidPlannerServiceImpl final : public v1::HumanoidPlanner::CallbackService {
 public:
  explicit HumanoidPlannerServiceImpl(ServiceContext context) : context_(context) {}
  grpc::ServerUnaryReactor* PlanWalk(grpc::CallbackServerContext* ctx,
                                     const v1::PlanWalkRequest* request,
                                     v1::PlanWalkResponse* response) override;

 private:
  ServiceContext context_;
};

}  // namespace trajopt::server
