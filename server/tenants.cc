#include "server/tenants.h"

#include <openssl/crypto.h>
#include <openssl/evp.h>

#include <fmt/format.h>

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cstring>
#include <fstream>
#include <sstream>

#include "server/status_mapping.h"

namespace trajopt::server {
namespace {

bool IsTenantName(std::string_view name) {
  return !name.empty() && name.size() <= kMaxTenantBytes &&
         std::all_of(name.begin(), name.end(), [](char c) {
           return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') ||
                  c == '.' || c == '_' || c == '-';
         });
}

int HexDigit(char c) {
  if (c >= '0' && c <= '9') return c - '0';
  if (c >= 'a' && c <= 'f') return c - 'a' + 10;
  if (c >= 'A' && c <= 'F') return c - 'A' + 10;
  return -1;
}

Status BadLine(const std::string& path, int line, std::string_view what) {
  return InvalidArgument("TOKENS_FILE_INVALID",
                         fmt::format("--tokens '{}' line {}: {}", path, line, what));
}

}  // namespace

StatusOr<TenantTokens> TenantTokens::Load(const std::string& path) {
  std::ifstream file(path);
  if (!file) {
    return InvalidArgument(
        "TOKENS_FILE_UNREADABLE",
        fmt::format("--tokens '{}': cannot read it: {}", path, std::strerror(errno)));
  }
  TenantTokens tokens;
  std::string text;
  for (int line = 1; std::getline(file, text); ++line) {
    std::istringstream words(text);
    std::string tenant, hex, extra;
    if (!(words >> tenant) || tenant.front() == '#') continue;
    if (!(words >> hex) || (words >> extra)) {
      return BadLine(path, line, "expected 'TENANT SHA256HEX'");
    }
    if (!IsTenantName(tenant)) {
      return BadLine(
          path, line,
          fmt::format("the tenant name must be 1 to {} of A-Z a-z 0-9 . _ -", kMaxTenantBytes));
    }
    Entry entry{tenant, {}};
    bool valid = hex.size() == 2 * entry.hash.size();
    for (size_t i = 0; valid && i < entry.hash.size(); ++i) {
      const int high = HexDigit(hex[2 * i]);
      const int low = HexDigit(hex[2 * i + 1]);
      valid = high >= 0 && low >= 0;
      entry.hash[i] = static_cast<unsigned char>(high * 16 + low);
    }
    if (!valid) {
      return BadLine(path, line,
                     "the hash must be 64 hex digits: the SHA-256 of the token, "
                     "`printf %s TOKEN | sha256sum`");
    }
    for (const Entry& other : tokens.entries_) {
      if (other.hash == entry.hash) {
        return BadLine(path, line,
                       fmt::format("this hash is listed already (tenant '{}')", other.tenant));
      }
    }
    tokens.entries_.push_back(std::move(entry));
  }
  if (tokens.entries_.empty()) {
    return InvalidArgument(
        "TOKENS_FILE_INVALID",
        fmt::format("--tokens '{}' lists no token: every call would be refused", path));
  }
  return tokens;
}

StatusOr<std::string> TenantTokens::Authenticate(
    const std::multimap<grpc::string_ref, grpc::string_ref>& metadata) const {
  constexpr std::string_view kScheme = "bearer ";
  auto it = metadata.find("authorization");
  std::string_view value;
  if (it != metadata.end()) value = std::string_view(it->second.data(), it->second.size());
  // RFC 7235: the scheme is case-insensitive.
  const bool bearer = value.size() > kScheme.size() &&
                      std::equal(kScheme.begin(), kScheme.end(), value.begin(), [](char a, char b) {
                        return a == std::tolower(static_cast<unsigned char>(b));
                      });
  if (!bearer) {
    return Unauthenticated("MISSING_TOKEN",
                           "this server needs 'authorization: Bearer <token>' metadata on every "
                           "call (trajopt --token, or TRAJOPT_TOKEN)");
  }
  const std::string_view token = value.substr(kScheme.size());
  Digest digest{};
  unsigned int length = 0;
  EVP_Digest(token.data(), token.size(), digest.data(), &length, EVP_sha256(), nullptr);
  const Entry* match = nullptr;
  for (const Entry& entry : entries_) {
    const bool same = CRYPTO_memcmp(entry.hash.data(), digest.data(), digest.size()) == 0;
    if (same) match = &entry;
  }
  if (match == nullptr) {
    return Unauthenticated("UNKNOWN_TOKEN", "the bearer token is not one this server knows");
  }
  return match->tenant;
}

int TenantTokens::tenant_count() const {
  std::vector<std::string_view> names;
  for (const Entry& entry : entries_) names.push_back(entry.tenant);
  std::sort(names.begin(), names.end());
  return static_cast<int>(std::unique(names.begin(), names.end()) - names.begin());
}

TenantPlanLimit::Slot::~Slot() {
  if (limit_ == nullptr) return;
  std::lock_guard lock(limit_->mu_);
  auto it = limit_->in_flight_.find(tenant_);
  if (--it->second == 0) limit_->in_flight_.erase(it);
}

StatusOr<TenantPlanLimit::Slot> TenantPlanLimit::Acquire(const std::string& tenant,
                                                         std::chrono::milliseconds retry_delay) {
  std::lock_guard lock(mu_);
  int& plans = in_flight_[tenant];
  if (max_plans_ > 0 && plans >= max_plans_) {
    return ResourceExhausted(
        "TENANT_PLAN_LIMIT",
        fmt::format("{} plans of this tenant are queued or running; at most {} at once "
                    "(--tenant-max-plans): retry later",
                    plans, max_plans_),
        retry_delay);
  }
  ++plans;
  return Slot(this, tenant);
}

}  // namespace trajopt::server
