// The etcd client against a real etcd-server (/usr/bin/etcd) started on free
// loopback ports with a temporary data directory.

#include <arpa/inet.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <array>
#include <atomic>
#include <barrier>
#include <chrono>
#include <condition_variable>
#include <filesystem>
#include <fstream>
#include <map>
#include <mutex>
#include <sstream>
#include <thread>

#include <gmock/gmock.h>
#include <grpcpp/grpcpp.h>
#include <gtest/gtest.h>

#include "etcd/etcdserver/etcdserverpb/rpc.grpc.pb.h"
#include "server/etcd_client.h"
#include "tests/server/etcd_process.h"
#include "tests/support/free_port.h"

namespace trajopt::etcd {
namespace {

using ::testing::HasSubstr;
using ::trajopt::testing::EtcdProcess;
using ::trajopt::testing::FreePort;
using ::trajopt::testing::kEtcdBinary;
using namespace std::chrono_literals;
using Steady = std::chrono::steady_clock;

// The (code, reason) a failed call carries.
std::pair<absl::StatusCode, std::string> CodeAndReason(const Status& status) {
  return {status.code(), ReasonOf(status)};
}
const std::pair<absl::StatusCode, std::string> kUnavailable = {absl::StatusCode::kUnavailable,
                                                               kUnavailableReason};

bool Eventually(const std::function<bool()>& condition, std::chrono::milliseconds timeout) {
  const auto give_up = Steady::now() + timeout;
  while (Steady::now() < give_up) {
    if (condition()) return true;
    std::this_thread::sleep_for(10ms);
  }
  return condition();
}

// What a watch delivered, for the test thread to wait on.
class Events {
 public:
  struct Event {
    KeyValue kv;
    bool deleted;
  };
  std::function<void(const KeyValue&, bool)> Callback() {
    return [this](const KeyValue& kv, bool deleted) {
      std::lock_guard lock(mutex_);
      events_.push_back({kv, deleted});
      changed_.notify_all();
    };
  }
  // The events once `done` holds for them, or what arrived within `timeout`.
  std::vector<Event> WaitFor(const std::function<bool(const std::vector<Event>&)>& done,
                             std::chrono::milliseconds timeout = 10s) {
    std::unique_lock lock(mutex_);
    changed_.wait_for(lock, timeout, [&] { return done(events_); });
    return events_;
  }
  std::vector<Event> Seen() {
    std::lock_guard lock(mutex_);
    return events_;
  }
  std::vector<Event> WaitForCount(size_t count) {
    return WaitFor([count](const std::vector<Event>& events) { return events.size() >= count; });
  }

 private:
  std::mutex mutex_;
  std::condition_variable changed_;
  std::vector<Event> events_;
};

class EtcdClientTest : public ::testing::Test {
 protected:
  void SetUp() override {
    if (access(kEtcdBinary, X_OK) != 0) {
      GTEST_SKIP() << kEtcdBinary << " is missing: install etcd-server (deploy/install-deps.sh)";
    }
    etcd_ = std::make_unique<EtcdProcess>();
    ASSERT_TRUE(etcd_->Start()) << "etcd did not start:\n" << etcd_->logs();
    client_ = Connect(2s);
    ASSERT_NE(client_, nullptr);
  }
  void TearDown() override {
    if (HasFailure() && etcd_ != nullptr) std::cerr << "etcd's log:\n" << etcd_->logs();
  }

  std::unique_ptr<Client> Connect(std::chrono::milliseconds timeout) {
    auto client = Client::Connect(etcd_->endpoint(), timeout);
    EXPECT_TRUE(client.ok()) << client.status();
    return client.ok() ? std::move(*client) : nullptr;
  }

  std::unique_ptr<EtcdProcess> etcd_;
  std::unique_ptr<Client> client_;
};

TEST(EtcdClient, RejectsMalformedEndpoints) {
  for (const std::string endpoints :
       {"", " , ", "https://127.0.0.1:2379", "unix:///tmp/etcd.sock", "127.0.0.1",
        "http://host:", "http://127.0.0.1:2379,host:port"}) {
    auto client = Client::Connect(endpoints, 100ms);
    ASSERT_FALSE(client.ok()) << endpoints;
    EXPECT_EQ(CodeAndReason(client.status()),
              std::make_pair(absl::StatusCode::kInvalidArgument, std::string(kBadEndpointReason)))
        << client.status();
  }
}

TEST_F(EtcdClientTest, PutsAndGetsKeysAndPrefixes) {
  auto first = client_->Put("cells/a", "1");
  ASSERT_TRUE(first.ok()) << first.status();
  auto second = client_->Put("cells/b", "2");
  ASSERT_TRUE(second.ok()) << second.status();
  ASSERT_TRUE(client_->Put("other", "x").ok());
  auto update = client_->Put("cells/a", "1b");
  ASSERT_TRUE(update.ok()) << update.status();
  EXPECT_LT(*first, *second);
  EXPECT_LT(*second, *update);

  int64_t header_revision = 0;
  auto a = client_->Get("cells/a", false, &header_revision);
  ASSERT_TRUE(a.ok()) << a.status();
  ASSERT_EQ(a->size(), 1u);
  EXPECT_EQ((*a)[0].key, "cells/a");
  EXPECT_EQ((*a)[0].value, "1b");
  EXPECT_EQ((*a)[0].create_revision, *first);
  EXPECT_EQ((*a)[0].mod_revision, *update);
  EXPECT_EQ((*a)[0].version, 2);
  EXPECT_EQ((*a)[0].lease, 0);
  EXPECT_EQ(header_revision, *update);

  auto cells = client_->Get("cells/", true);
  ASSERT_TRUE(cells.ok()) << cells.status();
  ASSERT_EQ(cells->size(), 2u);
  EXPECT_EQ((*cells)[0].key, "cells/a");
  EXPECT_EQ((*cells)[1].key, "cells/b");
  EXPECT_EQ((*cells)[1].value, "2");

  auto everything = client_->Get("", true);
  ASSERT_TRUE(everything.ok()) << everything.status();
  EXPECT_EQ(everything->size(), 3u);
  auto none = client_->Get("cells/", false);
  ASSERT_TRUE(none.ok()) << none.status();
  EXPECT_TRUE(none->empty());

  // A prefix ending in 0xff: the range ends after the byte before it.
  const std::string binary = "bin\xff";
  ASSERT_TRUE(client_->Put(binary + "1", "in").ok());
  ASSERT_TRUE(client_->Put("bio", "out").ok());
  auto under_binary = client_->Get(binary, true);
  ASSERT_TRUE(under_binary.ok()) << under_binary.status();
  ASSERT_EQ(under_binary->size(), 1u);
  EXPECT_EQ((*under_binary)[0].value, "in");

  auto bad_lease = client_->Put("cells/c", "3", /*lease=*/12345);
  EXPECT_EQ(CodeAndReason(bad_lease.status()),
            std::make_pair(absl::StatusCode::kNotFound, std::string(kLeaseNotFoundReason)))
      << bad_lease.status();
}

TEST_F(EtcdClientTest, PutIfWritesOnlyAtTheExpectedRevision) {
  auto created = client_->PutIf("cell", 0, {{"cell", "v1"}, {"cell/robots", "r1"}});
  ASSERT_TRUE(created.ok()) << created.status();
  auto cell = client_->Get("cell", true);
  ASSERT_TRUE(cell.ok()) << cell.status();
  ASSERT_EQ(cell->size(), 2u);
  EXPECT_EQ((*cell)[0].mod_revision, *created);
  EXPECT_EQ((*cell)[1].mod_revision, *created);

  auto again = client_->PutIf("cell", 0, {{"cell", "v1 again"}});
  EXPECT_EQ(CodeAndReason(again.status()),
            std::make_pair(absl::StatusCode::kAborted, std::string(kRevisionConflictReason)))
      << again.status();
  EXPECT_THAT(again.status().message(),
              HasSubstr("its mod_revision is " + std::to_string(*created)));

  auto updated = client_->PutIf("cell", *created, {{"cell", "v2"}, {"cell/robots", "r2"}});
  ASSERT_TRUE(updated.ok()) << updated.status();
  EXPECT_GT(*updated, *created);

  auto stale = client_->PutIf("cell", *created, {{"cell", "v3"}, {"cell/robots", "r3"}});
  EXPECT_EQ(CodeAndReason(stale.status()),
            std::make_pair(absl::StatusCode::kAborted, std::string(kRevisionConflictReason)))
      << stale.status();
  auto robots = client_->Get("cell/robots");
  ASSERT_TRUE(robots.ok()) << robots.status();
  ASSERT_EQ(robots->size(), 1u);
  EXPECT_EQ((*robots)[0].value, "r2");

  auto absent = client_->PutIf("missing", 7, {{"missing", "x"}});
  EXPECT_EQ(ReasonOf(absent.status()), kRevisionConflictReason);
  EXPECT_THAT(absent.status().message(), HasSubstr("it does not exist"));
}

TEST_F(EtcdClientTest, ExactlyOneOfTwoRacingPutIfsWins) {
  constexpr int kRounds = 200;
  auto start = client_->Put("race", "start");
  ASSERT_TRUE(start.ok()) << start.status();
  int64_t expected = *start;
  std::array<StatusOr<int64_t>, 2> results;
  // The main thread and both racers meet before and after every round.
  std::barrier meet(3);
  std::vector<std::thread> racers;
  for (int t = 0; t < 2; ++t) {
    racers.emplace_back([&, t] {
      for (int round = 0; round < kRounds; ++round) {
        meet.arrive_and_wait();
        results[t] = client_->PutIf("race", expected,
                                    {{"race", std::to_string(round) + "/" + std::to_string(t)}});
        meet.arrive_and_wait();
      }
    });
  }
  // EXPECT and carry on, not ASSERT: the racers wait for every round.
  int wins[2] = {0, 0};
  for (int round = 0; round < kRounds; ++round) {
    meet.arrive_and_wait();
    meet.arrive_and_wait();
    const int winners = results[0].ok() + results[1].ok();
    EXPECT_EQ(winners, 1) << "round " << round << ": " << results[0].status() << " / "
                          << results[1].status();
    if (winners != 1) continue;
    const int winner = results[0].ok() ? 0 : 1;
    ++wins[winner];
    EXPECT_EQ(CodeAndReason(results[1 - winner].status()),
              std::make_pair(absl::StatusCode::kAborted, std::string(kRevisionConflictReason)));
    auto race = client_->Get("race");
    EXPECT_TRUE(race.ok() && race->size() == 1) << race.status();
    if (race.ok() && race->size() == 1) {
      EXPECT_EQ((*race)[0].value, std::to_string(round) + "/" + std::to_string(winner));
      EXPECT_EQ((*race)[0].mod_revision, *results[winner]);
    }
    expected = *results[winner];
  }
  for (std::thread& racer : racers) racer.join();
  std::cout << "wins: " << wins[0] << " / " << wins[1] << "\n";
}

TEST_F(EtcdClientTest, DeletesKeysAndPrefixes) {
  for (const char* key : {"d/1", "d/2", "d/3/x", "e"}) ASSERT_TRUE(client_->Put(key, "v").ok());
  auto missing = client_->Delete("d/0");
  ASSERT_TRUE(missing.ok()) << missing.status();
  EXPECT_FALSE(*missing);
  auto one = client_->Delete("d/1");
  ASSERT_TRUE(one.ok()) << one.status();
  EXPECT_TRUE(*one);
  auto rest = client_->Delete("d/", true);
  ASSERT_TRUE(rest.ok()) << rest.status();
  EXPECT_TRUE(*rest);
  auto left = client_->Get("", true);
  ASSERT_TRUE(left.ok()) << left.status();
  ASSERT_EQ(left->size(), 1u);
  EXPECT_EQ((*left)[0].key, "e");
}

TEST_F(EtcdClientTest, KeysDieWithTheirLease) {
  auto lease = client_->GrantLease(1s);
  ASSERT_TRUE(lease.ok()) << lease.status();
  ASSERT_TRUE(client_->Put("alive", "v", *lease).ok());
  auto alive = client_->Get("alive");
  ASSERT_TRUE(alive.ok()) << alive.status();
  ASSERT_EQ(alive->size(), 1u);
  EXPECT_EQ((*alive)[0].lease, *lease);

  // Kept alive for twice its TTL, it is still there.
  const auto granted = Steady::now();
  while (Steady::now() - granted < 2s) {
    ASSERT_TRUE(client_->KeepAliveOnce(*lease).ok());
    std::this_thread::sleep_for(250ms);
  }
  alive = client_->Get("alive");
  ASSERT_TRUE(alive.ok()) << alive.status();
  EXPECT_EQ(alive->size(), 1u);

  // Left alone, it expires (etcd checks leases every 500 ms).
  EXPECT_TRUE(Eventually([&] { return client_->Get("alive").value().empty(); }, 4s));
  EXPECT_EQ(CodeAndReason(client_->KeepAliveOnce(*lease)),
            std::make_pair(absl::StatusCode::kNotFound, std::string(kLeaseNotFoundReason)));

  auto revoked = client_->GrantLease(60s);
  ASSERT_TRUE(revoked.ok()) << revoked.status();
  ASSERT_TRUE(client_->Put("revoked", "v", *revoked).ok());
  ASSERT_TRUE(client_->RevokeLease(*revoked).ok());
  EXPECT_TRUE(client_->Get("revoked").value().empty());
  EXPECT_EQ(CodeAndReason(client_->RevokeLease(*revoked)),
            std::make_pair(absl::StatusCode::kNotFound, std::string(kLeaseNotFoundReason)));
}

TEST_F(EtcdClientTest, WatchDeliversEveryChangeInOrder) {
  ASSERT_TRUE(client_->Put("w/before", "old").ok());
  int64_t revision = 0;
  ASSERT_TRUE(client_->Get("w/", true, &revision).ok());

  Events events;
  std::unique_ptr<Watch> watch = client_->WatchPrefix("w/", revision + 1, events.Callback());
  // From an earlier revision, a watch replays history first.
  Events replayed;
  std::unique_ptr<Watch> replay = client_->WatchPrefix("w/", revision, replayed.Callback());

  std::vector<int64_t> revisions;
  for (int i = 0; i < 20; ++i) {
    auto put = client_->Put("w/" + std::to_string(i % 3), std::to_string(i));
    ASSERT_TRUE(put.ok()) << put.status();
    revisions.push_back(*put);
  }
  ASSERT_TRUE(client_->Put("x/outside", "not watched").ok());
  auto txn = client_->PutIf("w/0", revisions[18], {{"w/0", "txn"}, {"w/9", "txn"}});
  ASSERT_TRUE(txn.ok()) << txn.status();
  auto deleted = client_->Delete("w/1");
  ASSERT_TRUE(deleted.ok() && *deleted);

  const std::vector<Events::Event> seen = events.WaitForCount(23);
  ASSERT_EQ(seen.size(), 23u);
  for (int i = 0; i < 20; ++i) {
    EXPECT_EQ(seen[i].kv.key, "w/" + std::to_string(i % 3));
    EXPECT_EQ(seen[i].kv.value, std::to_string(i));
    EXPECT_EQ(seen[i].kv.mod_revision, revisions[i]);
    EXPECT_FALSE(seen[i].deleted);
  }
  EXPECT_EQ(seen[20].kv.key, "w/0");
  EXPECT_EQ(seen[21].kv.key, "w/9");
  EXPECT_EQ(seen[20].kv.mod_revision, *txn);
  EXPECT_EQ(seen[21].kv.mod_revision, *txn);
  EXPECT_EQ(seen[22].kv.key, "w/1");
  EXPECT_TRUE(seen[22].deleted);
  EXPECT_GT(seen[22].kv.mod_revision, *txn);

  const std::vector<Events::Event> history = replayed.WaitForCount(24);
  ASSERT_EQ(history.size(), 24u);
  EXPECT_EQ(history[0].kv.key, "w/before");
  EXPECT_EQ(history[23].kv.key, "w/1");

  // Nothing more arrives (e.g. the key outside the prefix).
  std::this_thread::sleep_for(100ms);
  EXPECT_EQ(events.Seen().size(), 23u);
}

TEST_F(EtcdClientTest, WatchResumesAfterEtcdRestartsWithoutLosingAcknowledgedPuts) {
  int64_t revision = 0;
  ASSERT_TRUE(client_->Get("r/", true, &revision).ok());
  Events events;
  std::unique_ptr<Watch> watch = client_->WatchPrefix("r/", revision + 1, events.Callback());

  std::unique_ptr<Client> writer_client = Connect(500ms);
  ASSERT_NE(writer_client, nullptr);
  std::mutex mutex;
  std::map<std::string, int64_t> acknowledged;  // key -> revision of its put
  std::atomic<int> failed{0};
  // A jthread: an ASSERT that returns early stops and joins it too.
  std::jthread writer([&](std::stop_token stop) {
    for (int i = 0; !stop.stop_requested(); ++i) {
      const std::string key = "r/" + std::to_string(i);
      auto put = writer_client->Put(key, "v");
      std::lock_guard lock(mutex);
      if (put.ok()) {
        acknowledged[key] = *put;
      } else {
        ++failed;
      }
    }
  });
  auto acknowledged_count = [&] {
    std::lock_guard lock(mutex);
    return acknowledged.size();
  };

  ASSERT_TRUE(Eventually([&] { return acknowledged_count() >= 100; }, 10s));
  etcd_->Kill();
  std::this_thread::sleep_for(300ms);
  const size_t before_restart = acknowledged_count();
  ASSERT_TRUE(etcd_->Start()) << "etcd did not restart:\n" << etcd_->logs();
  const bool wrote_after_restart =
      Eventually([&] { return acknowledged_count() >= before_restart + 100; }, 10s);
  writer.request_stop();
  writer.join();
  ASSERT_TRUE(wrote_after_restart);
  EXPECT_GT(failed, 0) << "no put fell into the downtime";

  int64_t last_revision = 0;
  for (const auto& [key, put_revision] : acknowledged) {
    last_revision = std::max(last_revision, put_revision);
  }
  const std::vector<Events::Event> seen = events.WaitFor(
      [&](const std::vector<Events::Event>& events) {
        return !events.empty() && events.back().kv.mod_revision >= last_revision;
      },
      15s);
  std::map<std::string, int64_t> delivered;
  int64_t previous = revision;
  for (const Events::Event& event : seen) {
    EXPECT_GT(event.kv.mod_revision, previous) << event.kv.key << " out of order or repeated";
    previous = event.kv.mod_revision;
    delivered[event.kv.key] = event.kv.mod_revision;
  }
  for (const auto& [key, put_revision] : acknowledged) {
    auto found = delivered.find(key);
    ASSERT_NE(found, delivered.end()) << key << " (revision " << put_revision << ") was lost";
    EXPECT_EQ(found->second, put_revision) << key;
  }
  std::cout << acknowledged.size() << " acknowledged puts, " << failed
            << " failed while etcd was down, " << seen.size() << " events\n";
}

TEST_F(EtcdClientTest, WatchEndsWhenItsRevisionWasCompacted) {
  auto first = client_->Put("c/a", "1");
  ASSERT_TRUE(first.ok());
  ASSERT_TRUE(client_->Put("c/a", "2").ok());
  auto last = client_->Put("c/a", "3");
  ASSERT_TRUE(last.ok());
  // The client has no Compact: call the stub directly.
  auto kv = etcdserverpb::KV::NewStub(
      grpc::CreateChannel(etcd_->address(), grpc::InsecureChannelCredentials()));
  etcdserverpb::CompactionRequest compaction;
  compaction.set_revision(*last);
  compaction.set_physical(true);
  etcdserverpb::CompactionResponse compacted;
  grpc::ClientContext context;
  context.set_deadline(std::chrono::system_clock::now() + 5s);
  ASSERT_TRUE(kv->Compact(&context, compaction, &compacted).ok());

  Events events;
  std::mutex mutex;
  std::condition_variable ended;
  std::optional<Status> end;
  std::unique_ptr<Watch> watch =
      client_->WatchPrefix("c/", *first, events.Callback(), [&](const Status& status) {
        std::lock_guard lock(mutex);
        end = status;
        ended.notify_all();
      });
  std::unique_lock lock(mutex);
  ASSERT_TRUE(ended.wait_for(lock, 5s, [&] { return end.has_value(); }));
  EXPECT_EQ(CodeAndReason(*end),
            std::make_pair(absl::StatusCode::kOutOfRange, std::string(kCompactedReason)))
      << *end;
  EXPECT_THAT(end->message(), HasSubstr(std::to_string(*last)));
  EXPECT_TRUE(events.Seen().empty());
}

TEST_F(EtcdClientTest, ReportsUnavailableWithinTheDeadlineWhileEtcdIsDown) {
  constexpr auto kTimeout = 300ms;
  constexpr auto kSlack = 2s;  // for a loaded CI machine: the point is that nothing hangs
  std::unique_ptr<Client> client = Connect(kTimeout);
  ASSERT_NE(client, nullptr);
  auto lease = client->GrantLease(60s);
  ASSERT_TRUE(lease.ok()) << lease.status();

  auto expect_unavailable = [&](const char* call, const std::function<Status()>& run,
                                const char* message_part = "") {
    const auto start = Steady::now();
    const Status status = run();
    const auto elapsed = Steady::now() - start;
    EXPECT_EQ(CodeAndReason(status), kUnavailable) << call << ": " << status;
    EXPECT_THAT(status.message(), HasSubstr(message_part)) << call;
    EXPECT_LT(elapsed, kTimeout + kSlack) << call;
  };
  // `put_message`: a Put sent to a hung etcd may yet be applied, one that
  // found nothing to connect to was not.
  auto all_calls = [&](const char* put_message) {
    expect_unavailable("Get", [&] { return client->Get("k").status(); });
    expect_unavailable(
        "Put", [&] { return client->Put("k", "v").status(); }, put_message);
    expect_unavailable("PutIf", [&] { return client->PutIf("k", 0, {{"k", "v"}}).status(); });
    expect_unavailable("Delete", [&] { return client->Delete("k").status(); });
    expect_unavailable("GrantLease", [&] { return client->GrantLease(5s).status(); });
    expect_unavailable("KeepAliveOnce", [&] { return client->KeepAliveOnce(*lease); });
    expect_unavailable("RevokeLease", [&] { return client->RevokeLease(*lease); });
  };

  // Hung: connected, but no answer.
  etcd_->Signal(SIGSTOP);
  all_calls("may or may not have been applied");
  etcd_->Signal(SIGCONT);
  // Gone: nothing to connect to.
  etcd_->Kill();
  all_calls("connected within");
  expect_unavailable("Connect",
                     [&] { return Client::Connect(etcd_->endpoint(), kTimeout).status(); });
}

TEST_F(EtcdClientTest, FailsOverToAReachableEndpoint) {
  const std::string dead = "http://127.0.0.1:" + std::to_string(FreePort());
  auto client = Client::Connect(dead + "," + etcd_->endpoint(), 2s);
  ASSERT_TRUE(client.ok()) << client.status();
  auto put = (*client)->Put("f/k", "v");
  ASSERT_TRUE(put.ok()) << put.status();
  auto got = (*client)->Get("f/k");
  ASSERT_TRUE(got.ok()) << got.status();
  ASSERT_EQ(got->size(), 1u);

  Events events;
  std::unique_ptr<Watch> watch = (*client)->WatchPrefix("f/", *put, events.Callback());
  // The watch may outlive its client.
  client->reset();
  EXPECT_EQ(events.WaitForCount(1).size(), 1u);
}

}  // namespace
}  // namespace trajopt::etcd
