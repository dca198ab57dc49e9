#include "server/status_mapping.h"

#include <absl/strings/cord.h>
#include <fmt/format.h>

#include <string>

#include "google/rpc/error_details.pb.h"
#include "google/rpc/status.pb.h"

namespace trajopt::server {
namespace {

constexpr char kFieldPayloadUrl[] = "trajopt.dev/field";
constexpr char kRetryDelayPayloadUrl[] = "trajopt.dev/retry-delay-ms";

absl::string_view ToAbsl(std::string_view s) { return {s.data(), s.size()}; }

std::string PayloadOf(const Status& status, const char* url) {
  auto payload = status.GetPayload(url);
  return payload ? std::string(*payload) : std::string();
}

// absl and gRPC share the canonical code numbers (google.rpc.Code).
grpc::StatusCode ToGrpcCode(absl::StatusCode code) {
  return static_cast<grpc::StatusCode>(static_cast<int>(code));
}

}  // namespace

Status WithField(Status status, std::string_view field) {
  status.SetPayload(kFieldPayloadUrl, absl::Cord(ToAbsl(field)));
  return status;
}

Status WithRetryDelay(Status status, std::chrono::milliseconds delay) {
  status.SetPayload(kRetryDelayPayloadUrl, absl::Cord(std::to_string(delay.count())));
  return status;
}

Status InvalidField(std::string_view field, std::string_view reason, std::string_view message) {
  return WithField(InvalidArgument(reason, message), field);
}

Status Aborted(std::string_view reason, std::string_view message) {
  return WithReason(absl::AbortedError(ToAbsl(message)), reason);
}

Status ResourceExhausted(std::string_view reason, std::string_view message,
                         std::chrono::milliseconds retry_delay) {
  return WithRetryDelay(WithReason(absl::ResourceExhaustedError(ToAbsl(message)), reason),
                        retry_delay);
}

// absl spells codes as gRPC does (absl::StatusCode mirrors google.rpc.Code).
std::string CodeName(absl::StatusCode code) { return absl::StatusCodeToString(code); }

std::string ReasonOrDefault(const Status& status) {
  std::string reason = ReasonOf(status);
  // Errors that reach here without a reason come from infrastructure (absl,
  // gRPC) rather than the engine's input checks; the code names them.
  return reason.empty() ? CodeName(status.code()) : reason;
}

grpc::Status ToGrpcStatus(const Status& status) {
  if (status.ok()) return grpc::Status::OK;
  const std::string message(status.message());

  google::rpc::ErrorInfo info;
  info.set_reason(ReasonOrDefault(status));
  info.set_domain(kErrorDomain);
  const std::string field = PayloadOf(status, kFieldPayloadUrl);
  if (!field.empty()) (*info.mutable_metadata())["field"] = field;

  google::rpc::Status details;
  details.set_code(static_cast<int>(status.code()));
  details.set_message(message);
  details.add_details()->PackFrom(info);
  if (!field.empty()) {
    google::rpc::BadRequest bad_request;
    auto* violation = bad_request.add_field_violations();
    violation->set_field(field);
    violation->set_description(message);
    details.add_details()->PackFrom(bad_request);
  }
  const std::string delay_ms = PayloadOf(status, kRetryDelayPayloadUrl);
  if (!delay_ms.empty()) {
    const long long ms = std::stoll(delay_ms);
    google::rpc::RetryInfo retry;
    retry.mutable_retry_delay()->set_seconds(ms / 1000);
    retry.mutable_retry_delay()->set_nanos(static_cast<int>((ms % 1000) * 1'000'000));
    details.add_details()->PackFrom(retry);
  }
  return grpc::Status(ToGrpcCode(status.code()), message, details.SerializeAsString());
}

}  // namespace trajopt::server
