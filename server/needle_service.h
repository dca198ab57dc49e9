#pragma once
// The NeedlePlanner service (trajopt/v1/needle.proto): steerable needles and
// channel layouts (engine/needle) on the worker pool. As Plan: the reactor
// authenticates, checks and converts the request and queues it; a worker
// prepares the obstacles, plans and finishes the call, within the call's
// deadline.

#include <grpcpp/grpcpp.h>

#include "server/services.h"
#include "trajopt/v1/needle.grpc.pb.h"

namespace trajopt::server {

// What one needle plan may ask for beyond needle::ValidateNeedleRequest's
// bounds: past these a request is INVALID_ARGUMENT / ABOVE_SERVER_LIMIT.
inline constexpr int kMaxNeedleTargets = 32;
inline constexpr int kMaxNeedleAttempts = 20;

class NeedlePlannerServiceImpl final : public v1::NeedlePlanner::CallbackService {
 public:
  explicit NeedlePlannerServiceImpl(ServiceContext context) : context_(context) {}
  grpc::ServerUnaryReactor* PlanNeedles(grpc::CallbackServerContext* ctx,
                                        const v1::PlanNeedlesRequest* request,
                                        v1::PlanNeedlesResponse* response) override;

 private:
  ServiceContext context_;
};

}  // namespace trajopt::server
