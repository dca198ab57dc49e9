#pragma once
// What the service's calls share whichever planner they run (services.cc,
// needle_service.cc, humanoid_service.cc): request ids, tenants, admission by
// size, by the tenant's plans in flight and by the worker pool, the server's
// caps on a plan, the statuses of a plan that ends early, and the time a call
// keeps for its answer.

#include <atomic>
#include <chrono>
#include <functional>
#include <optional>
#include <string>

#include <google/protobuf/message.h>
#include <grpcpp/support/server_callback.h>

#include "engine/common/status.h"
#include "engine/sco/optimizer.h"
#include "server/logging.h"
#include "server/services.h"
#include "server/status_mapping.h"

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

// One unary planning call (PlanNeedles, PlanWalk) from its admission to its
// answer. On the gRPC thread it takes the request's id, tenant and deadline,
// checks the id's length and the message's size, lets the subclass convert
// and check the request (Prepare), takes one of the tenant's plans and queues
// Run on the worker pool. Complete() logs, counts and finishes the RPC, after
// which gRPC may delete the reactor at any time.
template <typename Request, typename Response>
class PoolCallReactor : public grpc::ServerUnaryReactor {
 public:
  PoolCallReactor(const ServiceContext& context, const char* method, const Request* request,
                  Response* response)
      : context_(context), method_(method), wire_(request), response_(response) {}

  void Start(grpc::CallbackServerContext* ctx) {
    if (Status submitted = Submit(ctx); !submitted.ok()) Complete(submitted);
  }
  void OnCancel() override { cancelled_ = true; }
  void OnDone() override { delete this; }

 protected:
  // On the gRPC thread: the request converted and checked, its memory admitted.
  virtual Status Prepare() = 0;
  // On a worker: plan, fill the response and Complete.
  virtual void Run() = 0;
  // What the log says of the call beyond its status (the answer's
  // termination and iterations when `answered`); frees what the call holds
  // of the server's budgets, before the answer leaves.
  virtual void Describe(bool answered, RequestLog* entry) const = 0;
  virtual void Release() {}

  void Complete(const Status& status) {
    tenant_plan_.reset();
    Release();
    if (!status.ok()) response_->Clear();
    RequestLog entry;
    entry.request_id = request_id_;
    entry.method = method_;
    entry.tenant = tenant_;
    entry.duration = std::chrono::steady_clock::now() - received_;
    entry.code = CodeName(status.code());
    if (!status.ok()) entry.reason = ReasonOrDefault(status);
    Describe(status.ok(), &entry);
    LogRequest(entry);
    context_.metrics->CountRequest(entry.method, entry.code);
    Finish(ToGrpcStatus(status));
  }

  const ServiceContext& context_;
  const char* const method_;
  const Request* wire_;
  Response* response_;
  std::chrono::steady_clock::time_point received_;
  std::chrono::system_clock::time_point deadline_;
  std::string request_id_;
  std::string tenant_;  // "" without --tokens
  // The client is gone: it cancelled or the deadline passed.
  std::atomic<bool> cancelled_{false};

 private:
  Status Submit(grpc::CallbackServerContext* ctx) {
    received_ = std::chrono::steady_clock::now();
    request_id_ = RequestIdOf(*ctx, wire_->request_id());
    deadline_ = ctx->deadline();
    TRAJOPT_RETURN_IF_ERROR(Authenticate(context_, *ctx, &tenant_));
    TRAJOPT_RETURN_IF_ERROR(CheckIdLength(wire_->request_id(), "request_id"));
    TRAJOPT_RETURN_IF_ERROR(CheckSize(context_, *wire_));
    TRAJOPT_RETURN_IF_ERROR(Prepare());
    TRAJOPT_RETURN_IF_ERROR(AcquireTenantPlan(context_, tenant_, &tenant_plan_));
    return SubmitToPool(context_, [this](bool run) {
      if (run) return Run();
      Complete(ShuttingDown());
    });
  }

  std::optional<TenantPlanLimit::Slot> tenant_plan_;
};

}  // namespace trajopt::server
