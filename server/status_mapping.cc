#include "server/status_mapping.h"

#include <absl/strings/cord.h>
#include <fmt/format.h>

#include <string>

#include "google/rpc/error_details.pb.h"
#include "google/rpc/status.pb.h"

namespace trajopt::server {
namespace {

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

// The length of the valid UTF-8 sequence at the start of `s` (1-4), or 0.
size_t Utf8SequenceLength(std::string_view s) {
  const auto byte = [&](size_t i) { return static_cast<unsigned char>(s[i]); };
  const unsigned char lead = byte(0);
  if (lead < 0x80) return 1;
  size_t length = 0;
  unsigned min = 0;
  if (lead >= 0xC2 && lead <= 0xDF) {
    length = 2, min = 0x80;
  } else if (lead >= 0xE0 && lead <= 0xEF) {
    length = 3, min = 0x800;
  } else if (lead >= 0xF0 && lead <= 0xF4) {
    length = 4, min = 0x10000;
  } else {
    return 0;
  }
  if (s.size() < length) return 0;
  unsigned code_point = lead & (0x7F >> length);
  for (size_t i = 1; i < length; ++i) {
    if ((byte(i) & 0xC0) != 0x80) return 0;
    code_point = (code_point << 6) | (byte(i) & 0x3F);
  }
  const bool surrogate = code_point >= 0xD800 && code_point <= 0xDFFF;
  return code_point < min || code_point > 0x10FFFF || surrogate ? 0 : length;
}

}  // namespace

std::string ClientMessage(std::string_view message) {
  std::string out;
  size_t i = 0;
  while (i < message.size()) {
    const size_t length = Utf8SequenceLength(message.substr(i));
    const size_t taken = length == 0 ? 1 : length;
    if (out.size() + taken > kMaxClientMessageBytes) break;
    const unsigned char c = static_cast<unsigned char>(message[i]);
    if (length == 0 || c < 0x20 || c == 0x7F) {
      out.push_back('?');
    } else {
      out.append(message.substr(i, length));
    }
    i += taken;
  }
  if (i < message.size()) out += fmt::format(" ... ({} more bytes)", message.size() - i);
  return out;
}

Status WithRetryDelay(Status status, std::chrono::milliseconds delay) {
  status.SetPayload(kRetryDelayPayloadUrl, absl::Cord(std::to_string(delay.count())));
  return status;
}

Status Aborted(std::string_view reason, std::string_view message) {
  return WithReason(absl::AbortedError(ToAbsl(message)), reason);
}

Status AlreadyExists(std::string_view reason, std::string_view message) {
  return WithReason(absl::AlreadyExistsError(ToAbsl(message)), reason);
}

Status ResourceExhausted(std::string_view reason, std::string_view message,
                         std::chrono::milliseconds retry_delay) {
  return WithRetryDelay(WithReason(absl::ResourceExhaustedError(ToAbsl(message)), reason),
                        retry_delay);
}

Status Unauthenticated(std::string_view reason, std::string_view message) {
  return WithReason(absl::UnauthenticatedError(ToAbsl(message)), reason);
}

Status PermissionDenied(std::string_view reason, std::string_view message) {
  return WithReason(absl::PermissionDeniedError(ToAbsl(message)), reason);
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
  const absl::string_view raw = status.message();
  const std::string message = ClientMessage({raw.data(), raw.size()});

  google::rpc::ErrorInfo info;
  info.set_reason(ReasonOrDefault(status));
  info.set_domain(kErrorDomain);
  const std::string field = FieldOf(status);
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
