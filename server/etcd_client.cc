#include "server/etcd_client.h"

#include <algorithm>
#include <atomic>
#include <condition_variable>
#include <mutex>
#include <optional>
#include <string_view>
#include <thread>
#include <utility>

#include <grpcpp/grpcpp.h>

#include "etcd/etcdserver/etcdserverpb/rpc.grpc.pb.h"

namespace trajopt::etcd {
namespace {

namespace pb = ::etcdserverpb;

// gRPC takes deadlines as system_clock time points.
using Clock = std::chrono::system_clock;
using std::chrono::milliseconds;

// How long Pick waits for one endpoint to connect before the next one gets a
// turn: an endpoint that drops packets keeps its channel CONNECTING for up to
// 20 s, which must not hold up a live one.
constexpr milliseconds kConnectTurn{250};
// Pause before a read is retried after an UNAVAILABLE answer (e.g. "no
// leader" during an election, which takes about an election timeout).
constexpr milliseconds kRetryPause{50};
// Reconnection backoff of a watch whose stream broke.
constexpr milliseconds kWatchMinBackoff{50};
constexpr milliseconds kWatchMaxBackoff{1000};

// etcd 3.4 cancels a watch stream carrying this metadata when its member has
// no leader, instead of leaving it silent while the others carry on; the
// watch then reconnects to another endpoint.
constexpr char kRequireLeaderKey[] = "hasleader";

Status Error(absl::StatusCode code, std::string_view reason, const std::string& message) {
  return WithReason(Status(code, message), reason);
}

Status Unavailable(const std::string& message) {
  return Error(absl::StatusCode::kUnavailable, kUnavailableReason, message);
}

enum class Retry {
  kSafe,    // reads, and writes whose repetition is harmless
  kUnsafe,  // writes whose repetition would be visible (a second revision, a wrong answer)
};

// The absl status for a failed call of `what` (e.g. "etcd Put 'cells/a'").
Status FromGrpc(const std::string& what, const std::string& address, const grpc::Status& status,
                Retry retry, milliseconds timeout) {
  const std::string detail = " (" + address + ": " + status.error_message() + ")";
  const std::string unknown =
      retry == Retry::kUnsafe ? "; the write may or may not have been applied" : "";
  switch (status.error_code()) {
    case grpc::StatusCode::UNAVAILABLE:
      return Unavailable(what + ": etcd is unavailable" + detail + unknown);
    case grpc::StatusCode::DEADLINE_EXCEEDED:
      return Unavailable(what + ": no answer within " + std::to_string(timeout.count()) + " ms" +
                         detail + unknown);
    case grpc::StatusCode::NOT_FOUND:
      // The only NOT_FOUND of the KV and Lease services: "etcdserver:
      // requested lease not found".
      return Error(absl::StatusCode::kNotFound, kLeaseNotFoundReason, what + detail);
    default:
      return Error(static_cast<absl::StatusCode>(status.error_code()), kRequestFailedReason,
                   what + detail);
  }
}

std::string Quote(const std::string& key) { return "'" + key + "'"; }

std::string LeaseName(int64_t lease) { return "lease " + std::to_string(lease); }

// The end of the range of keys that start with `prefix`: `prefix` with its
// last byte below 0xff incremented and the rest dropped.
std::string PrefixEnd(const std::string& prefix) {
  std::string end = prefix;
  while (!end.empty()) {
    const auto last = static_cast<unsigned char>(end.back());
    if (last < 0xff) {
      end.back() = static_cast<char>(last + 1);
      return end;
    }
    end.pop_back();
  }
  return std::string(1, '\0');  // etcd's "to the end of the keyspace"
}

// Sets the [key, range_end) of a range request; etcd reads key "\0" with
// range_end "\0" as the whole keyspace.
template <typename Request>
void SetRange(const std::string& key, bool prefix, Request& request) {
  if (!prefix) {
    request.set_key(key);
    return;
  }
  request.set_key(key.empty() ? std::string(1, '\0') : key);
  request.set_range_end(PrefixEnd(key));
}

KeyValue FromProto(const mvccpb::KeyValue& kv) {
  return {kv.key(), kv.value(), kv.create_revision(), kv.mod_revision(), kv.version(), kv.lease()};
}

StatusOr<std::vector<std::string>> ParseEndpoints(const std::string& endpoints) {
  std::vector<std::string> addresses;
  size_t begin = 0;
  while (begin <= endpoints.size()) {
    size_t end = endpoints.find(',', begin);
    if (end == std::string::npos) end = endpoints.size();
    std::string endpoint = endpoints.substr(begin, end - begin);
    begin = end + 1;
    endpoint.erase(0, endpoint.find_first_not_of(" \t"));
    endpoint.erase(endpoint.find_last_not_of(" \t/") + 1);
    if (endpoint.empty()) continue;
    std::string address = endpoint;
    if (address.rfind("http://", 0) == 0) address.erase(0, 7);
    const size_t colon = address.rfind(':');
    const bool has_port = colon != std::string::npos && colon > 0 && colon + 1 < address.size() &&
                          address.find_first_not_of("0123456789", colon + 1) == std::string::npos;
    if (address.find("://") != std::string::npos || address.find('/') != std::string::npos ||
        !has_port) {
      return InvalidArgument(kBadEndpointReason,
                             "etcd endpoint '" + endpoint + "': expected http://host:port");
    }
    addresses.push_back(address);
  }
  if (addresses.empty()) {
    return InvalidArgument(kBadEndpointReason,
                           "etcd endpoints '" + endpoints + "': expected http://host:port[,...]");
  }
  return addresses;
}

}  // namespace

// The channels to every endpoint, shared by a Client and its watches.
class Connection {
 public:
  struct Endpoint {
    std::string address;
    std::shared_ptr<grpc::Channel> channel;
    std::unique_ptr<pb::KV::Stub> kv;
    std::unique_ptr<pb::Watch::Stub> watch;
    std::unique_ptr<pb::Lease::Stub> lease;
  };

  Connection(const std::vector<std::string>& addresses, milliseconds timeout) : timeout_(timeout) {
    grpc::ChannelArguments args;
    // gRPC's default backoff grows to 120 s: after an etcd restart a channel
    // would stay down long after etcd is back.
    args.SetInt(GRPC_ARG_INITIAL_RECONNECT_BACKOFF_MS, 100);
    args.SetInt(GRPC_ARG_MAX_RECONNECT_BACKOFF_MS, 1000);
    // Pings find a dead connection under a silent watch stream. etcd answers
    // pings more often than --grpc-keepalive-min-time (5 s) or outside of
    // calls (PermitWithoutStream false) with GOAWAY.
    args.SetInt(GRPC_ARG_KEEPALIVE_TIME_MS, 10'000);
    args.SetInt(GRPC_ARG_KEEPALIVE_TIMEOUT_MS, 5'000);
    args.SetInt(GRPC_ARG_KEEPALIVE_PERMIT_WITHOUT_CALLS, 0);
    args.SetInt(GRPC_ARG_HTTP2_MAX_PINGS_WITHOUT_DATA, 0);
    // A prefix read or a watch batch may exceed gRPC's 4 MiB default; etcd
    // bounds requests (--max-request-bytes), not responses.
    args.SetMaxReceiveMessageSize(-1);
    for (const std::string& address : addresses) {
      Endpoint endpoint;
      endpoint.address = address;
      endpoint.channel =
          grpc::CreateCustomChannel(address, grpc::InsecureChannelCredentials(), args);
      endpoint.kv = pb::KV::NewStub(endpoint.channel);
      endpoint.watch = pb::Watch::NewStub(endpoint.channel);
      endpoint.lease = pb::Lease::NewStub(endpoint.channel);
      endpoints_.push_back(std::move(endpoint));
    }
  }

  milliseconds timeout() const { return timeout_; }
  const Endpoint& endpoint(size_t index) const { return endpoints_[index]; }

  std::string Addresses() const {
    std::string joined;
    for (const Endpoint& endpoint : endpoints_) {
      joined += (joined.empty() ? "" : ",") + endpoint.address;
    }
    return joined;
  }

  // An endpoint whose channel is connected, the preferred one if it is;
  // nullopt when none connects before `deadline`.
  std::optional<size_t> Pick(Clock::time_point deadline) const {
    const size_t n = endpoints_.size();
    const size_t first = preferred_.load() % n;
    // Asking every channel's state also starts connecting the idle ones, so
    // that the waits below overlap.
    for (size_t i = 0; i < n; ++i) {
      const size_t index = (first + i) % n;
      if (endpoints_[index].channel->GetState(/*try_to_connect=*/true) == GRPC_CHANNEL_READY) {
        return index;
      }
    }
    for (size_t i = 0; Clock::now() < deadline; ++i) {
      const size_t index = (first + i) % n;
      const Clock::time_point turn =
          n == 1 ? deadline : std::min(deadline, Clock::now() + kConnectTurn);
      if (endpoints_[index].channel->WaitForConnected(turn)) return index;
    }
    return std::nullopt;
  }

  void Prefer(size_t index) { preferred_.store(index); }

  // Steers later calls away from `index` unless another call already did.
  void Demote(size_t index) {
    size_t expected = index;
    preferred_.compare_exchange_strong(expected, (index + 1) % endpoints_.size());
  }

  // Runs `call(endpoint, context)` (returning a grpc::Status) on a connected
  // endpoint, all attempts within the timeout.
  template <typename Call>
  Status Unary(const std::string& what, Retry retry, Call&& call) {
    const Clock::time_point deadline = Clock::now() + timeout_;
    std::string last_error = "no endpoint of " + Addresses() + " connected within " +
                             std::to_string(timeout_.count()) + " ms";
    for (;;) {
      const std::optional<size_t> index = Pick(deadline);
      if (!index) return Unavailable(what + ": " + last_error);
      grpc::ClientContext context;
      context.set_deadline(deadline);
      const grpc::Status status = call(endpoints_[*index], context);
      if (status.ok()) {
        Prefer(*index);
        return absl::OkStatus();
      }
      const Endpoint& endpoint = endpoints_[*index];
      if (status.error_code() != grpc::StatusCode::UNAVAILABLE) {
        return FromGrpc(what, endpoint.address, status, retry, timeout_);
      }
      Demote(*index);
      if (retry == Retry::kUnsafe || Clock::now() + kRetryPause >= deadline) {
        return FromGrpc(what, endpoint.address, status, retry, timeout_);
      }
      last_error = "etcd is unavailable (" + endpoint.address + ": " + status.error_message() + ")";
      std::this_thread::sleep_for(kRetryPause);
    }
  }

 private:
  const milliseconds timeout_;
  std::vector<Endpoint> endpoints_;
  std::atomic<size_t> preferred_{0};
};

// The watch's thread and the state it resumes from.
class Watch::Impl {
 public:
  Impl(std::shared_ptr<Connection> connection, std::string prefix, int64_t start_revision,
       std::function<void(const KeyValue&, bool)> on_event,
       std::function<void(const Status&)> on_end)
      : connection_(std::move(connection)),
        prefix_(std::move(prefix)),
        next_revision_(start_revision),
        on_event_(std::move(on_event)),
        on_end_(std::move(on_end)),
        thread_([this] { Run(); }) {}

  ~Impl() {
    {
      std::lock_guard lock(mutex_);
      stopped_ = true;
      if (context_ != nullptr) context_->TryCancel();
    }
    wake_.notify_all();
    thread_.join();
  }

 private:
  void Run() {
    milliseconds backoff = kWatchMinBackoff;
    for (;;) {
      bool created = false;
      const std::optional<Status> end = StreamOnce(created);
      std::unique_lock lock(mutex_);
      if (stopped_) return;
      if (end) {
        lock.unlock();
        if (on_end_) on_end_(*end);
        return;
      }
      if (created) backoff = kWatchMinBackoff;
      if (wake_.wait_for(lock, backoff, [this] { return stopped_; })) return;
      backoff = std::min(backoff * 2, kWatchMaxBackoff);
    }
  }

  // One stream, until it breaks (nullopt: reconnect) or etcd ends the watch
  // (the reason). `created` tells whether etcd confirmed the watch.
  std::optional<Status> StreamOnce(bool& created) {
    const std::optional<size_t> index =
        connection_->Pick(Clock::now() + std::min(connection_->timeout(), kConnectTurn));
    if (!index) return std::nullopt;
    const Connection::Endpoint& endpoint = connection_->endpoint(*index);

    grpc::ClientContext context;
    context.AddMetadata(kRequireLeaderKey, "true");
    {
      std::lock_guard lock(mutex_);
      if (stopped_) return std::nullopt;
      context_ = &context;
    }
    std::unique_ptr<grpc::ClientReaderWriter<pb::WatchRequest, pb::WatchResponse>> stream =
        endpoint.watch->Watch(&context);
    pb::WatchRequest request;
    pb::WatchCreateRequest& create = *request.mutable_create_request();
    SetRange(prefix_, /*prefix=*/true, create);
    create.set_start_revision(next_revision_);
    // Progress notifications move next_revision_ along while nothing changes,
    // so that a reconnection resumes from a revision not yet compacted.
    create.set_progress_notify(true);

    std::optional<Status> end;
    if (stream->Write(request)) {
      pb::WatchResponse response;
      while (!end && stream->Read(&response)) end = Handle(response, created);
    }
    // etcd keeps the stream open after cancelling the watch.
    if (end) context.TryCancel();
    const grpc::Status status = stream->Finish();
    {
      std::lock_guard lock(mutex_);
      context_ = nullptr;
    }
    if (!end && status.error_code() == grpc::StatusCode::UNAVAILABLE) connection_->Demote(*index);
    return end;
  }

  std::optional<Status> Handle(const pb::WatchResponse& response, bool& created) {
    if (response.canceled()) {
      const std::string what = "etcd Watch " + Quote(prefix_);
      if (response.compact_revision() > 0) {
        return Error(absl::StatusCode::kOutOfRange, kCompactedReason,
                     what + ": revision " + std::to_string(next_revision_) +
                         " was compacted (the oldest left is " +
                         std::to_string(response.compact_revision()) + ")");
      }
      return Error(absl::StatusCode::kInternal, kWatchCanceledReason,
                   what + ": cancelled by etcd: " + response.cancel_reason());
    }
    if (response.created()) {
      created = true;
      // "From now" is fixed at the first creation, so that a reconnection
      // resumes from there instead of skipping what happened in between.
      if (next_revision_ == 0) next_revision_ = response.header().revision() + 1;
      return std::nullopt;
    }
    if (response.events().empty()) {
      // A progress notification: every change up to this revision was sent.
      next_revision_ = std::max(next_revision_, response.header().revision() + 1);
      return std::nullopt;
    }
    // etcd never splits one revision's events over two responses (without
    // the fragment option), so resuming after the last one loses nothing.
    for (const mvccpb::Event& event : response.events()) {
      on_event_(FromProto(event.kv()), event.type() == mvccpb::Event::DELETE);
    }
    next_revision_ = response.events().rbegin()->kv().mod_revision() + 1;
    return std::nullopt;
  }

  const std::shared_ptr<Connection> connection_;
  const std::string prefix_;
  int64_t next_revision_;  // touched by the thread only
  const std::function<void(const KeyValue&, bool)> on_event_;
  const std::function<void(const Status&)> on_end_;

  std::mutex mutex_;
  std::condition_variable wake_;
  bool stopped_ = false;
  grpc::ClientContext* context_ = nullptr;  // the live stream's, to cancel it

  std::thread thread_;  // last: it starts running in the constructor
};

Watch::Watch(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
Watch::~Watch() = default;

Client::Client(std::shared_ptr<Connection> connection) : connection_(std::move(connection)) {}
Client::~Client() = default;

StatusOr<std::unique_ptr<Client>> Client::Connect(const std::string& endpoints,
                                                  milliseconds timeout) {
  TRAJOPT_ASSIGN_OR_RETURN(const std::vector<std::string> addresses, ParseEndpoints(endpoints));
  auto connection = std::make_shared<Connection>(addresses, timeout);
  const std::optional<size_t> index = connection->Pick(Clock::now() + timeout);
  if (!index) {
    return Unavailable("etcd " + connection->Addresses() + ": no endpoint connected within " +
                       std::to_string(timeout.count()) + " ms");
  }
  connection->Prefer(*index);
  return std::unique_ptr<Client>(new Client(std::move(connection)));
}

StatusOr<std::vector<KeyValue>> Client::Get(const std::string& key, bool prefix,
                                            int64_t* header_revision) {
  pb::RangeRequest request;
  SetRange(key, prefix, request);
  pb::RangeResponse response;
  TRAJOPT_RETURN_IF_ERROR(
      connection_->Unary("etcd Get " + Quote(key), Retry::kSafe,
                         [&](const Connection::Endpoint& endpoint, grpc::ClientContext& context) {
                           return endpoint.kv->Range(&context, request, &response);
                         }));
  if (header_revision != nullptr) *header_revision = response.header().revision();
  std::vector<KeyValue> kvs;
  kvs.reserve(response.kvs_size());
  for (const mvccpb::KeyValue& kv : response.kvs()) kvs.push_back(FromProto(kv));
  return kvs;
}

StatusOr<int64_t> Client::Put(const std::string& key, const std::string& value, int64_t lease) {
  pb::PutRequest request;
  request.set_key(key);
  request.set_value(value);
  request.set_lease(lease);
  pb::PutResponse response;
  TRAJOPT_RETURN_IF_ERROR(
      connection_->Unary("etcd Put " + Quote(key), Retry::kUnsafe,
                         [&](const Connection::Endpoint& endpoint, grpc::ClientContext& context) {
                           return endpoint.kv->Put(&context, request, &response);
                         }));
  return response.header().revision();
}

StatusOr<int64_t> Client::PutIf(const std::string& key, int64_t expected_mod_revision,
                                const std::vector<PutOp>& puts) {
  pb::TxnRequest request;
  // A missing key compares as mod_revision 0 (etcd compares non-value
  // targets of an absent key against a zero KeyValue).
  pb::Compare& compare = *request.add_compare();
  compare.set_key(key);
  compare.set_target(pb::Compare::MOD);
  compare.set_result(pb::Compare::EQUAL);
  compare.set_mod_revision(expected_mod_revision);
  for (const PutOp& put : puts) {
    pb::PutRequest& op = *request.add_success()->mutable_request_put();
    op.set_key(put.key);
    op.set_value(put.value);
    op.set_lease(put.lease);
  }
  // On failure, read the key in the same transaction to tell what was found.
  request.add_failure()->mutable_request_range()->set_key(key);
  pb::TxnResponse response;
  const std::string what = "etcd PutIf " + Quote(key);
  TRAJOPT_RETURN_IF_ERROR(
      connection_->Unary(what, Retry::kUnsafe,
                         [&](const Connection::Endpoint& endpoint, grpc::ClientContext& context) {
                           return endpoint.kv->Txn(&context, request, &response);
                         }));
  if (response.succeeded()) return response.header().revision();

  std::string found = "it does not exist";
  if (response.responses_size() == 1 && response.responses(0).response_range().kvs_size() == 1) {
    found = "its mod_revision is " +
            std::to_string(response.responses(0).response_range().kvs(0).mod_revision());
  }
  return Error(absl::StatusCode::kAborted, kRevisionConflictReason,
               what + ": expected mod_revision " + std::to_string(expected_mod_revision) +
                   (expected_mod_revision == 0 ? " (absent)" : "") + ", but " + found);
}

StatusOr<bool> Client::Delete(const std::string& key, bool prefix) {
  pb::DeleteRangeRequest request;
  SetRange(key, prefix, request);
  pb::DeleteRangeResponse response;
  TRAJOPT_RETURN_IF_ERROR(
      connection_->Unary("etcd Delete " + Quote(key), Retry::kUnsafe,
                         [&](const Connection::Endpoint& endpoint, grpc::ClientContext& context) {
                           return endpoint.kv->DeleteRange(&context, request, &response);
                         }));
  return response.deleted() > 0;
}

StatusOr<int64_t> Client::GrantLease(std::chrono::seconds ttl) {
  pb::LeaseGrantRequest request;
  request.set_ttl(ttl.count());
  pb::LeaseGrantResponse response;
  const std::string what = "etcd GrantLease ttl " + std::to_string(ttl.count()) + " s";
  // A repeated grant leaves an unused lease behind, which expires.
  TRAJOPT_RETURN_IF_ERROR(connection_->Unary(
      what, Retry::kSafe, [&](const Connection::Endpoint& endpoint, grpc::ClientContext& context) {
        return endpoint.lease->LeaseGrant(&context, request, &response);
      }));
  if (!response.error().empty()) {
    return Error(absl::StatusCode::kInternal, kRequestFailedReason, what + ": " + response.error());
  }
  return response.id();
}

Status Client::KeepAliveOnce(int64_t lease) {
  pb::LeaseKeepAliveRequest request;
  request.set_id(lease);
  pb::LeaseKeepAliveResponse response;
  const std::string what = "etcd KeepAlive " + LeaseName(lease);
  TRAJOPT_RETURN_IF_ERROR(connection_->Unary(
      what, Retry::kSafe, [&](const Connection::Endpoint& endpoint, grpc::ClientContext& context) {
        // etcd renews leases only through this stream: one request, one
        // answer, then the half-close ends it on both sides.
        auto stream = endpoint.lease->LeaseKeepAlive(&context);
        if (stream->Write(request) && stream->Read(&response)) stream->WritesDone();
        return stream->Finish();
      }));
  if (response.ttl() <= 0) {
    return NotFound(kLeaseNotFoundReason, what + ": the lease expired or was revoked");
  }
  return absl::OkStatus();
}

Status Client::RevokeLease(int64_t lease) {
  pb::LeaseRevokeRequest request;
  request.set_id(lease);
  pb::LeaseRevokeResponse response;
  return connection_->Unary(
      "etcd RevokeLease " + LeaseName(lease), Retry::kUnsafe,
      [&](const Connection::Endpoint& endpoint, grpc::ClientContext& context) {
        return endpoint.lease->LeaseRevoke(&context, request, &response);
      });
}

std::unique_ptr<Watch> Client::WatchPrefix(const std::string& prefix, int64_t start_revision,
                                           std::function<void(const KeyValue&, bool)> on_event,
                                           std::function<void(const Status&)> on_end) {
  return std::unique_ptr<Watch>(new Watch(std::make_unique<Watch::Impl>(
      connection_, prefix, start_revision, std::move(on_event), std::move(on_end))));
}

}  // namespace trajopt::etcd
