#pragma once
// spdlog setup and the one-line-per-request log. In json format every line
// is one JSON object (built with nlohmann::json, so values are escaped);
// in text format lines are "key=value" pairs after spdlog's prefix.

#include <chrono>
#include <string>
#include <utility>
#include <vector>

#include "engine/common/status.h"

namespace trajopt::server {

enum class LogFormat { kText, kJson };

// Sets the default spdlog logger's level ("trace" ... "off") and format.
Status ConfigureLogging(const std::string& level, LogFormat format);

// An event with fields, e.g. LogInfo("robot_loaded", {{"robot_id", id}}).
using LogFields = std::vector<std::pair<std::string, std::string>>;
void LogInfo(const std::string& event, const LogFields& fields = {});
void LogWarn(const std::string& event, const LogFields& fields = {});

struct RequestLog {
  std::string request_id;
  std::string method;
  std::string tenant;  // empty without --tokens
  std::string robot_id;
  std::chrono::duration<double> duration{0};
  std::string code;         // gRPC code name
  std::string reason;       // ErrorInfo reason; empty for OK
  std::string termination;  // SCO termination for plans
  int iterations = -1;      // -1: not a plan
};
void LogRequest(const RequestLog& entry);

}  // namespace trajopt::server
