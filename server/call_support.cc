#include "server/call_support.h"

#include <algorithm>
#include <atomic>
#include <cstdint>
#include <random>

#include <fmt/format.h>

#include "engine/collision/scene.h"
#include "server/status_mapping.h"

namespace trajopt::server {

std::string RequestIdOf(const grpc::ServerContextBase& ctx, const std::string& from_request) {
  if (!from_request.empty() && from_request.size() <= collision::kMaxIdBytes) return from_request;
  const auto& metadata = ctx.client_metadata();
  auto it = metadata.find("x-request-id");
  if (from_request.empty() && it != metadata.end() && it->second.size() <= collision::kMaxIdBytes) {
    return std::string(it->second.data(), it->second.size());
  }
  static std::atomic<uint64_t> counter{0};
  static const uint64_t prefix = std::random_device{}();
  return fmt::format("req-{:08x}-{:06d}", static_cast<uint32_t>(prefix), ++counter);
}

Status Authenticate(const ServiceContext& context, const grpc::ServerContextBase& ctx,
                    std::string* tenant) {
  if (context.tokens == nullptr) return absl::OkStatus();
  TRAJOPT_ASSIGN_OR_RETURN(*tenant, context.tokens->Authenticate(ctx.client_metadata()));
  return absl::OkStatus();
}

Status AcquireTenantPlan(const ServiceContext& context, const std::string& tenant,
                         std::optional<TenantPlanLimit::Slot>* slot) {
  if (context.tenant_plans == nullptr) return absl::OkStatus();
  TRAJOPT_ASSIGN_OR_RETURN(TenantPlanLimit::Slot acquired,
                           context.tenant_plans->Acquire(tenant, context.metrics->RetryDelay()));
  slot->emplace(std::move(acquired));
  return absl::OkStatus();
}

Status CheckPlanLimits(const PlanLimits& limits, const sco::ScoOptions& sco,
                       const std::function<std::string(const std::string&)>& wire_field) {
  if (sco.time_limit > limits.max_time) {
    const std::string field = wire_field("sco.time_limit");
    return InvalidField(
        field, "ABOVE_SERVER_LIMIT",
        fmt::format("{} = {} s; this server plans for at most {} s (--max-plan-time-s)", field,
                    sco.time_limit.count() / 1e3, limits.max_time.count() / 1e3));
  }
  if (sco.max_iterations > limits.max_iterations) {
    const std::string field = wire_field("sco.max_iterations");
    return InvalidField(field, "ABOVE_SERVER_LIMIT",
                        fmt::format("{} = {}; this server runs at most {} (--max-plan-iterations)",
                                    field, sco.max_iterations, limits.max_iterations));
  }
  return absl::OkStatus();
}

Status CheckSize(const ServiceContext& context, const google::protobuf::Message& message) {
  const auto size = static_cast<int64_t>(message.ByteSizeLong());
  if (size <= context.max_message_bytes) return absl::OkStatus();
  return WithReason(
      absl::ResourceExhaustedError(fmt::format("request is {} bytes; the server accepts at most {} "
                                               "(--max-message-bytes)",
                                               size, context.max_message_bytes)),
      "MESSAGE_TOO_LARGE");
}

Status SubmitToPool(const ServiceContext& context, WorkerPool::Job job) {
  switch (context.pool->Submit(std::move(job))) {
    case WorkerPool::SubmitResult::kAccepted:
      return absl::OkStatus();
    case WorkerPool::SubmitResult::kQueueFull:
      return ResourceExhausted(
          "QUEUE_FULL",
          fmt::format("all {} workers are busy and {} requests are queued; retry later",
                      context.pool->workers(), context.pool->queue_capacity()),
          context.metrics->RetryDelay());
    case WorkerPool::SubmitResult::kStopped:
      break;
  }
  return ShuttingDown();
}

Status DeadlineExceeded() {
  return WithReason(absl::DeadlineExceededError("the call's deadline passed before the plan "
                                                "finished"),
                    "DEADLINE_EXCEEDED");
}

Status ShuttingDown() {
  return WithReason(absl::UnavailableError("the server is shutting down"), "SHUTTING_DOWN");
}

bool DeadlinePassed(std::chrono::system_clock::time_point deadline) {
  return std::chrono::system_clock::now() + std::chrono::milliseconds(1) >= deadline;
}

Status StoppedStatus(std::chrono::system_clock::time_point deadline) {
  if (DeadlinePassed(deadline)) return DeadlineExceeded();
  return WithReason(absl::CancelledError("the client cancelled the call"), "CANCELLED");
}

std::chrono::milliseconds AnswerMargin(std::chrono::milliseconds left) {
  return std::clamp(left / 4, std::chrono::milliseconds(20), std::chrono::milliseconds(2000));
}

}  // namespace trajopt::server
