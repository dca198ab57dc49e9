#pragma once
// A client of etcd's v3 API over gRPC, through which replicas of the service
// share state (multi-robot cells). It speaks to etcd-server 3.4 through stubs
// generated from Debian's golang-etcd-server-dev (proto/etcd).
//
// Revisions are etcd's: one store-wide counter that every write (a Put, a
// Delete that removed something, a successful PutIf) increments once; every
// key remembers the revision that created it and the one that last changed it.
//
// Errors carry a stable reason (engine/common/status.h ReasonOf):
//   UNAVAILABLE        ETCD_UNAVAILABLE: no endpoint connected, or none
//                      answered within the client's timeout. For a write
//                      (Put, PutIf, Delete, RevokeLease) the outcome is then
//                      unknown: it may have been applied; re-read to find out.
//   ABORTED            REVISION_CONFLICT: PutIf found another mod_revision.
//   NOT_FOUND          ETCD_LEASE_NOT_FOUND: the lease expired or was revoked.
//   INVALID_ARGUMENT   ETCD_BAD_ENDPOINT: Connect could not parse an endpoint.
//   OUT_OF_RANGE       ETCD_COMPACTED: a watch's next revision was compacted.
//   INTERNAL           ETCD_WATCH_CANCELED: etcd cancelled a watch (e.g. auth).
//   etcd's own code    ETCD_REQUEST_FAILED: etcd refused the request, e.g.
//                      INVALID_ARGUMENT "etcdserver: request is too large"
//                      (--max-request-bytes, 1.5 MiB by default) or "too many
//                      operations in txn request" (--max-txn-ops, 128).
//
// Every call is bounded by the timeout given to Connect (connecting included)
// and is thread-safe.

#include <chrono>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "engine/common/status.h"

namespace trajopt::etcd {

inline constexpr char kUnavailableReason[] = "ETCD_UNAVAILABLE";
inline constexpr char kRevisionConflictReason[] = "REVISION_CONFLICT";
inline constexpr char kLeaseNotFoundReason[] = "ETCD_LEASE_NOT_FOUND";
inline constexpr char kBadEndpointReason[] = "ETCD_BAD_ENDPOINT";
inline constexpr char kCompactedReason[] = "ETCD_COMPACTED";
inline constexpr char kWatchCanceledReason[] = "ETCD_WATCH_CANCELED";
inline constexpr char kRequestFailedReason[] = "ETCD_REQUEST_FAILED";

struct KeyValue {
  std::string key;
  std::string value;            // "" in a delete event
  int64_t create_revision = 0;  // the revision that created the key; 0 in a delete event
  int64_t mod_revision = 0;     // the revision of its last change (in a delete event: the delete)
  int64_t version = 0;          // puts since it was created, 1 for a new key; 0 in a delete event
  int64_t lease = 0;            // the lease it dies with, 0 for none
};

// One put of a PutIf; lease 0 attaches none.
struct PutOp {
  std::string key;
  std::string value;
  int64_t lease = 0;
};

class Client;

// A running watch (Client::WatchPrefix). Destroying it cancels the stream and
// joins its thread (within 250 ms while it is waiting for an endpoint to
// connect): no callback runs once the destructor has returned. It must not be
// destroyed from its own callbacks. It may outlive its Client.
class Watch {
 public:
  ~Watch();
  Watch(const Watch&) = delete;
  Watch& operator=(const Watch&) = delete;

 private:
  friend class Client;
  class Impl;
  explicit Watch(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

class Connection;

class Client {
 public:
  // `endpoints`: comma-separated "http://host:port" (the scheme may be left
  // out; TLS is not supported). Returns once one endpoint has connected
  // (UNAVAILABLE ETCD_UNAVAILABLE when none does within `timeout`). Calls go
  // to the endpoint that last answered and move on to the next one when it
  // cannot be reached; reads also move on when it answers UNAVAILABLE (e.g.
  // "etcdserver: no leader" on a member cut off from the others), writes do
  // not, since etcd may have applied them.
  static StatusOr<std::unique_ptr<Client>> Connect(const std::string& endpoints,
                                                   std::chrono::milliseconds timeout);
  ~Client();
  Client(const Client&) = delete;
  Client& operator=(const Client&) = delete;

  // The value of `key`, or of every key that starts with it when `prefix`
  // (every key of the store for an empty prefix), in key order; empty when
  // there is none. `header_revision` receives the store revision the read saw,
  // from which a watch continues without a gap (WatchPrefix from it + 1).
  StatusOr<std::vector<KeyValue>> Get(const std::string& key, bool prefix = false,
                                      int64_t* header_revision = nullptr);

  // Sets `key`, attached to `lease` unless it is 0 (NOT_FOUND
  // ETCD_LEASE_NOT_FOUND when that lease is gone). Returns the revision of
  // the write, which is the key's new mod_revision.
  StatusOr<int64_t> Put(const std::string& key, const std::string& value, int64_t lease = 0);

  // In one transaction: when `key`'s mod_revision is `expected_mod_revision`
  // (0: `key` does not exist), applies `puts` and returns the revision of the
  // write (the mod_revision of every key put); otherwise ABORTED
  // REVISION_CONFLICT, with the mod_revision found in the message, and
  // nothing is written. `key` itself is only compared: put it too (usually
  // the case) to bump its mod_revision.
  StatusOr<int64_t> PutIf(const std::string& key, int64_t expected_mod_revision,
                          const std::vector<PutOp>& puts);

  // Removes `key`, or every key that starts with it when `prefix`; true when
  // something was removed.
  StatusOr<bool> Delete(const std::string& key, bool prefix = false);

  // A new lease that expires `ttl` after it was granted or last kept alive,
  // deleting the keys attached to it. etcd raises a TTL below its minimum
  // (1.5 election timeouts, rounded up to whole seconds: 2 s by default).
  StatusOr<int64_t> GrantLease(std::chrono::seconds ttl);
  // Restarts `lease`'s TTL; NOT_FOUND ETCD_LEASE_NOT_FOUND when it is gone.
  Status KeepAliveOnce(int64_t lease);
  // Ends `lease` now, deleting its keys; NOT_FOUND ETCD_LEASE_NOT_FOUND when
  // it is already gone.
  Status RevokeLease(int64_t lease);

  // Calls `on_event(kv, deleted)` on a background thread for every change of
  // a key under `prefix` from `start_revision` on (0: from now), in revision
  // order, each exactly once: when the stream breaks (etcd restarted, an
  // endpoint went away) it reconnects, to any endpoint, and resumes after the
  // last revision delivered. Changes made by one PutIf arrive one call per key
  // with the same mod_revision. When etcd ends the watch for good, `on_end`
  // (if set) is called once with why: OUT_OF_RANGE ETCD_COMPACTED when the
  // revisions to resume from were compacted away (re-read with Get and watch
  // anew), INTERNAL ETCD_WATCH_CANCELED otherwise. Destroying the Watch stops
  // it without calling `on_end`.
  //
  // The stream has no deadline; a dead connection is noticed by HTTP/2
  // keepalive pings within ~15 s.
  std::unique_ptr<Watch> WatchPrefix(const std::string& prefix, int64_t start_revision,
                                     std::function<void(const KeyValue&, bool deleted)> on_event,
                                     std::function<void(const Status&)> on_end = nullptr);

 private:
  explicit Client(std::shared_ptr<Connection> connection);
  std::shared_ptr<Connection> connection_;
};

}  // namespace trajopt::etcd
