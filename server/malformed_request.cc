#include "server/malformed_request.h"

#include <fmt/format.h>

#include <chrono>
#include <string>

#include "server/logging.h"
#include "server/metrics.h"
#include "server/status_mapping.h"

namespace trajopt::server {
namespace {

using grpc::experimental::InterceptionHookPoints;
using grpc::experimental::ServerRpcInfo;

class MalformedRequestInterceptor final : public grpc::experimental::Interceptor {
 public:
  MalformedRequestInterceptor(std::string method, Metrics* metrics)
      : method_(std::move(method)), metrics_(metrics) {}

  void Intercept(grpc::experimental::InterceptorBatchMethods* methods) override {
    if (methods->QueryInterceptionHookPoint(InterceptionHookPoints::POST_RECV_MESSAGE) &&
        methods->GetRecvMessage() == nullptr) {
      malformed_ = true;
    }
    if (malformed_ && methods->QueryInterceptionHookPoint(InterceptionHookPoints::PRE_SEND_STATUS)) {
      const Status status = WithReason(
          absl::InvalidArgumentError(fmt::format(
              "the request to {} is not a protobuf message of the method's request type (or "
              "none was sent)",
              method_)),
          "MALFORMED_REQUEST");
      methods->ModifySendStatus(ToGrpcStatus(status));
      // Logged and counted by the method's name, as the services do.
      RequestLog entry;
      entry.method = method_.substr(method_.rfind('/') + 1);
      entry.duration = std::chrono::steady_clock::now() - received_;
      entry.code = CodeName(status.code());
      entry.reason = ReasonOf(status);
      LogRequest(entry);
      metrics_->CountRequest(entry.method, entry.code);
    }
    methods->Proceed();
  }

 private:
  const std::string method_;
  Metrics* const metrics_;
  const std::chrono::steady_clock::time_point received_ = std::chrono::steady_clock::now();
  bool malformed_ = false;
};

class Factory final : public grpc::experimental::ServerInterceptorFactoryInterface {
 public:
  explicit Factory(Metrics* metrics) : metrics_(metrics) {}

  grpc::experimental::Interceptor* CreateServerInterceptor(ServerRpcInfo* info) override {
    // Streams from the client end with no message, which is no error: only
    // calls that take exactly one request are watched.
    if (info->method() == nullptr || (info->type() != ServerRpcInfo::Type::UNARY &&
                                      info->type() != ServerRpcInfo::Type::SERVER_STREAMING)) {
      return nullptr;
    }
    return new MalformedRequestInterceptor(info->method(), metrics_);
  }

 private:
  Metrics* const metrics_;
};

}  // namespace

std::unique_ptr<grpc::experimental::ServerInterceptorFactoryInterface>
MalformedRequestInterceptorFactory(Metrics* metrics) {
  return std::make_unique<Factory>(metrics);
}

}  // namespace trajopt::server
