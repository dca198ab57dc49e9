#pragma once
// What the service's calls share whichever planner they run (services.cc,
// needle_service.cc, humanoid_service.cc): request ids, tenants, admission by
// size, by the tenant's plans in flight and by the worker pool, the server's
// caps on a plan, the statuses of a plan that ends early, and the time a call
// keeps for its answer.

#include <chrono>
#include <functional>
#include <optional>
#include <string>

#include <google/protobuf/message.h>
#include <grpcpp/support/server_callback.h>

#include "engine/common/status.h"
#include "engine/sco/optimizer.h"
#include "server/services.h"

namespace trajopt::server {

// The request's id, else the x-request-id metadata, else a new one. An id
// longer than collision::kMaxIdBytes is not used (a plan naming one is
// refused), so that it does not reach the logs.
std::string RequestIdOf(const grpc::ServerContextBase& ctx, const std::string& from_request);

// The caller's tenant: "" on a server without --tokens, else the one its
// bearer token names (UNAUTHENTICATED otherwise).
Status Authenticate(const ServiceContext& context, const grpc::ServerContextBase& ctx,
                    std::string* tenant);

// One of the tenant's plans in flight (--tenant-max-plans), held in `slot`
// until it is reset: RESOURCE_EXHAUSTED past the tenant's limit.
Status AcquireTenantPlan(const ServiceContext& context, const std::string& tenant,
                         std::optional<TenantPlanLimit::Slot>* slot);

// The server's caps on one optimization (--max-plan-time-s,
// --max-plan-iterations): ABOVE_SERVER_LIMIT on `wire_field` of the request
// field ("sco.time_limit", "sco.max_iterations") that asks for more.
Status CheckPlanLimits(const PlanLimits& limits, const sco::ScoOptions& sco,
                       const std::function<std::string(const std::string&)>& wire_field);

// RESOURCE_EXHAUSTED / MESSAGE_TOO_LARGE past --max-message-bytes.
Status CheckSize(const ServiceContext& context, const google::protobuf::Message& message);

// Queues `job` on the worker pool: OK, RESOURCE_EXHAUSTED / QUEUE_FULL with
// a retry hint, or UNAVAILABLE / SHUTTING_DOWN.
Status SubmitToPool(const ServiceContext& context, WorkerPool::Job job);

Status DeadlineExceeded();
Status ShuttingDown();

// gRPC keeps deadlines to the millisecond: its deadline cancel (OnCancel)
// came up to 0.6 ms before ctx->deadline(), and the client, whose own timer
// had not fired yet, took the server's CANCELLED for the answer. A stop
// within a millisecond of the deadline is the deadline's.
bool DeadlinePassed(std::chrono::system_clock::time_point deadline);

// Why a plan that stopped early stopped: DEADLINE_EXCEEDED, or the
// client's CANCELLED.
Status StoppedStatus(std::chrono::system_clock::time_point deadline);

// The part of a call's time left that the solve leaves for the answer: the
// last iteration past the limit, the stopped plan's validation and timing,
// and the reply. A quarter of it, in [20 ms, 2 s].
std::chrono::milliseconds AnswerMargin(std::chrono::milliseconds left);

}  // namespace trajopt::server
