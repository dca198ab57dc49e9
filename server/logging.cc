#include "server/logging.h"

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <chrono>
#include <nlohmann/json.hpp>

namespace trajopt::server {
namespace {

LogFormat g_format = LogFormat::kText;

std::string NowIso8601() {
  const auto now = std::chrono::system_clock::now();
  const auto ms =
      std::chrono::duration_cast<std::chrono::milliseconds>(now.time_since_epoch()) % 1000;
  const std::time_t t = std::chrono::system_clock::to_time_t(now);
  std::tm tm{};
  gmtime_r(&t, &tm);
  char buffer[32];
  std::strftime(buffer, sizeof(buffer), "%Y-%m-%dT%H:%M:%S", &tm);
  return fmt::format("{}.{:03d}Z", buffer, static_cast<int>(ms.count()));
}

void Log(spdlog::level::level_enum level, const std::string& event, const LogFields& fields) {
  if (!spdlog::should_log(level)) return;
  if (g_format == LogFormat::kJson) {
    nlohmann::json line;
    line["time"] = NowIso8601();
    line["level"] = std::string(spdlog::level::to_string_view(level).data(),
                                spdlog::level::to_string_view(level).size());
    line["event"] = event;
    for (const auto& [key, value] : fields) line[key] = value;
    spdlog::log(level, "{}", line.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace));
    return;
  }
  std::string text = event;
  for (const auto& [key, value] : fields) {
    // Quoted as JSON, which escapes them, when a value holds a separator or
    // a control byte: a client's request_id with a newline or an ANSI escape
    // must not forge a line or repaint a terminal.
    const bool quote = value.empty() || std::any_of(value.begin(), value.end(), [](char c) {
                         const auto byte = static_cast<unsigned char>(c);
                         return byte <= ' ' || byte == 0x7F || c == '"' || c == '=';
                       });
    text += quote ? fmt::format(" {}={}", key,
                                nlohmann::json(value).dump(
                                    -1, ' ', false, nlohmann::json::error_handler_t::replace))
                  : fmt::format(" {}={}", key, value);
  }
  spdlog::log(level, "{}", text);
}

}  // namespace

Status ConfigureLogging(const std::string& level, LogFormat format) {
  const spdlog::level::level_enum parsed = spdlog::level::from_str(level);
  if (parsed == spdlog::level::off && level != "off") {
    return InvalidArgument("INVALID_LOG_LEVEL",
                           fmt::format("--log-level = '{}'; expected trace, debug, info, warn, "
                                       "error, critical or off",
                                       level));
  }
  g_format = format;
  spdlog::set_level(parsed);
  // JSON lines carry their own time and level.
  spdlog::set_pattern(format == LogFormat::kJson ? "%v" : "%Y-%m-%dT%H:%M:%S.%e %^%l%$ %v");
  return absl::OkStatus();
}

void LogInfo(const std::string& event, const LogFields& fields) {
  Log(spdlog::level::info, event, fields);
}

void LogWarn(const std::string& event, const LogFields& fields) {
  Log(spdlog::level::warn, event, fields);
}

void LogRequest(const RequestLog& entry) {
  LogFields fields = {{"request_id", entry.request_id},
                      {"method", entry.method},
                      {"duration_ms", fmt::format("{:.3f}", entry.duration.count() * 1e3)},
                      {"code", entry.code}};
  if (!entry.tenant.empty()) fields.emplace_back("tenant", entry.tenant);
  if (!entry.robot_id.empty()) fields.emplace_back("robot_id", entry.robot_id);
  if (!entry.reason.empty()) fields.emplace_back("reason", entry.reason);
  if (!entry.termination.empty()) fields.emplace_back("termination", entry.termination);
  if (entry.iterations >= 0) fields.emplace_back("iterations", std::to_string(entry.iterations));
  Log(entry.code == "OK" ? spdlog::level::info : spdlog::level::warn, "request", fields);
}

}  // namespace trajopt::server
