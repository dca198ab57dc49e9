#pragma once
// The one place where engine and service errors become gRPC statuses.
//
// Every error leaves the service as a gRPC status whose details
// (grpc-status-details-bin) hold a google.rpc.Status with a
// google.rpc.ErrorInfo: domain "trajopt.dev", the stable reason that the
// engine attached (engine/common/status.h ReasonOf) or a fallback per code,
// and metadata["field"] when the request field at fault is known.
// RESOURCE_EXHAUSTED carries a google.rpc.RetryInfo as well.

#include <chrono>
#include <string>
#include <string_view>

#include <grpcpp/support/status.h>

#include "engine/common/status.h"

namespace trajopt::server {

inline constexpr char kErrorDomain[] = "trajopt.dev";

// Returns `status` marked with the request field at fault ("start.positions").
Status WithField(Status status, std::string_view field);

// Returns `status` with a hint after how long the client may retry.
Status WithRetryDelay(Status status, std::chrono::milliseconds delay);

// Shorthands for the errors the service itself produces.
Status InvalidField(std::string_view field, std::string_view reason, std::string_view message);
Status Aborted(std::string_view reason, std::string_view message);
Status ResourceExhausted(std::string_view reason, std::string_view message,
                         std::chrono::milliseconds retry_delay);

// The gRPC status for `status` (OK stays OK).
grpc::Status ToGrpcStatus(const Status& status);

// The canonical name of a code as gRPC spells it ("INVALID_ARGUMENT").
std::string CodeName(absl::StatusCode code);

// The reason a status carries, or the fallback the mapping uses for its code
// (e.g. "INTERNAL" for an internal error without one).
std::string ReasonOrDefault(const Status& status);

}  // namespace trajopt::server
