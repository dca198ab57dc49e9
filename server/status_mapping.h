#pragma once
// The one place where engine and service errors become gRPC statuses.
//
// Every error leaves the service as a gRPC status whose details
// (grpc-status-details-bin) hold a google.rpc.Status with a
// google.rpc.ErrorInfo: domain "trajopt.dev", the stable reason that the
// engine attached (engine/common/status.h ReasonOf) or a fallback per code,
// and metadata["field"] when the request field at fault is known.
// RESOURCE_EXHAUSTED carries a google.rpc.RetryInfo as well.
//
// The message travels three times in the response headers (grpc-message,
// the details' message and a BadRequest description), which gRPC clients
// accept up to 8 KiB in all by default; over that, the client sees
// RESOURCE_EXHAUSTED "received initial metadata size exceeds limit" instead
// of the error. Messages can quote client input (an object id, a parser's
// view of a mesh file), so they leave as ClientMessage makes them.

#include <chrono>
#include <string>
#include <string_view>

#include <grpcpp/support/status.h>

#include "engine/common/status.h"

namespace trajopt::server {

inline constexpr char kErrorDomain[] = "trajopt.dev";

// Returns `status` with a hint after how long the client may retry.
Status WithRetryDelay(Status status, std::chrono::milliseconds delay);

// Shorthands for the errors the service itself produces.
Status Aborted(std::string_view reason, std::string_view message);
Status AlreadyExists(std::string_view reason, std::string_view message);
Status ResourceExhausted(std::string_view reason, std::string_view message,
                         std::chrono::milliseconds retry_delay);
Status Unauthenticated(std::string_view reason, std::string_view message);
Status PermissionDenied(std::string_view reason, std::string_view message);

// The gRPC status for `status` (OK stays OK).
grpc::Status ToGrpcStatus(const Status& status);

// At most kMaxClientMessageBytes of `message`, cut at a character boundary
// and followed by " ... (N more bytes)" when cut, with every byte that is
// not part of valid UTF-8 (a protobuf string must be) or is a control
// character replaced by '?'.
inline constexpr size_t kMaxClientMessageBytes = 1024;
std::string ClientMessage(std::string_view message);

// The canonical name of a code as gRPC spells it ("INVALID_ARGUMENT").
std::string CodeName(absl::StatusCode code);

// The reason a status carries, or the fallback the mapping uses for its code
// (e.g. "INTERNAL" for an internal error without one).
std::string ReasonOrDefault(const Status& status);

}  // namespace trajopt::server
