#pragma once
// Requests whose bytes are no protobuf of their method's request type.
// gRPC C++ answers those itself, before any handler runs: a callback method
// (Plan, PlanStream, PlanInCell) with UNIMPLEMENTED and no message, a
// synchronous one with INTERNAL and protobuf's parse error. This server
// interceptor sees the failed decoding (the request message of a unary or
// server-streaming call is null after POST_RECV_MESSAGE) and answers
// INVALID_ARGUMENT / MALFORMED_REQUEST instead, logged and counted as the
// services do. A custom SerializationTraits could not do it: the callback
// handler drops the status deserialization returns.

#include <memory>

#include <grpcpp/support/server_interceptor.h>

namespace trajopt::server {

class Metrics;

// `metrics` must outlive the server the factory is given to.
std::unique_ptr<grpc::experimental::ServerInterceptorFactoryInterface>
MalformedRequestInterceptorFactory(Metrics* metrics);

}  // namespace trajopt::server
