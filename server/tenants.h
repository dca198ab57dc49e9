#pragma once
// Tenants: who a call is for, from its bearer token (--tokens), and what one
// tenant may hold at once (--tenant-max-plans).
//
// The token is checked by the services themselves (services.cc) rather
// than by a grpc::AuthMetadataProcessor: gRPC aborts when one is set on
// insecure credentials, which a loopback server with tokens uses, and the
// status it returns carries no details, so the reason would be lost.

#include <array>
#include <chrono>
#include <cstdint>
#include <map>
#include <mutex>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <grpcpp/support/string_ref.h>

#include "engine/common/status.h"

namespace trajopt::server {

// At most this many bytes of [A-Za-z0-9._-] name a tenant: no '/', so that
// a tenant's keys (registry.h ScopedKey) never overlap another's.
inline constexpr size_t kMaxTenantBytes = 64;

// The tokens file: one "TENANT SHA256HEX" per line, the SHA-256 of one of
// the tenant's bearer tokens in hex (`printf %s TOKEN | sha256sum`). A tenant
// may have several lines (tokens being rotated); blank lines and lines
// starting with '#' are skipped. Only hashes are held, so the file and the
// server's memory give no token away.
class TenantTokens {
 public:
  // INVALID_ARGUMENT TOKENS_FILE_INVALID naming the file and line (a bad
  // tenant name, a hash that is not 64 hex digits, a hash listed twice, no
  // token at all), TOKENS_FILE_UNREADABLE.
  static StatusOr<TenantTokens> Load(const std::string& path);

  // The tenant whose token the call's `authorization: Bearer <token>`
  // metadata carries. UNAUTHENTICATED MISSING_TOKEN when there is no bearer
  // token, UNKNOWN_TOKEN when it is not in the file. The token's hash is
  // compared with every entry in constant time, so the time taken says
  // nothing about how close a guess came.
  StatusOr<std::string> Authenticate(
      const std::multimap<grpc::string_ref, grpc::string_ref>& metadata) const;

  int tenant_count() const;

 private:
  using Digest = std::array<unsigned char, 32>;
  struct Entry {
    std::string tenant;
    Digest hash;
  };
  std::vector<Entry> entries_;
};

// Plans (queued or running) per tenant, each tenant held to `max_plans`;
// 0 means no limit.
class TenantPlanLimit {
 public:
  explicit TenantPlanLimit(int max_plans) : max_plans_(max_plans) {}

  // Held while one plan of a tenant is in flight; gives its place back when
  // destroyed.
  class Slot {
   public:
    Slot(Slot&& other) noexcept : limit_(other.limit_), tenant_(std::move(other.tenant_)) {
      other.limit_ = nullptr;
    }
    Slot& operator=(Slot&&) = delete;
    ~Slot();

   private:
    friend class TenantPlanLimit;
    Slot(TenantPlanLimit* limit, std::string tenant) : limit_(limit), tenant_(std::move(tenant)) {}

    TenantPlanLimit* limit_;
    std::string tenant_;
  };

  // A slot for one more plan of `tenant`, or RESOURCE_EXHAUSTED
  // TENANT_PLAN_LIMIT (with `retry_delay`) when it has max_plans in flight.
  StatusOr<Slot> Acquire(const std::string& tenant, std::chrono::milliseconds retry_delay);

 private:
  const int max_plans_;
  std::mutex mu_;
  std::map<std::string, int, std::less<>> in_flight_;  // tenants with plans only
};

}  // namespace trajopt::server
