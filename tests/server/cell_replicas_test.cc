// Two trajopt-server replicas sharing their cells through one real etcd
// (/usr/bin/etcd on free loopback ports, a temporary data directory), each
// with the demo arm loaded at start, driven by the C++ client library: what
// one replica commits the other serves at once, commits racing through both
// have exactly one winner, and etcd going down loses no acknowledged commit
// while both replicas answer UNAVAILABLE rather than from what they built.
//
// TRAJOPT_CELL_RACES sets the number of races: 300 by default, which take
// 35 to 45 s in the ASan Debug build; the 1,000 of the target are a Release
// run (server/README.md has the figures).

#include <fcntl.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <barrier>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <mutex>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <fmt/format.h>
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "client/client.h"
#include "server/etcd_client.h"
#include "tests/server/etcd_process.h"
#include "tests/server/server_process.h"

namespace trajopt::testing {
namespace {

namespace v1 = ::trajopt::v1;
using namespace std::chrono_literals;
using Steady = std::chrono::steady_clock;

double Seconds(const google::protobuf::Duration& d) { return d.seconds() + d.nanos() * 1e-9; }

google::protobuf::Duration Duration(double seconds) {
  google::protobuf::Duration d;
  const auto ns = static_cast<int64_t>(std::llround(seconds * 1e9));
  d.set_seconds(ns / 1'000'000'000);
  d.set_nanos(static_cast<int32_t>(ns % 1'000'000'000));
  return d;
}

double Milliseconds(Steady::duration d) {
  return std::chrono::duration<double, std::milli>(d).count();
}

// The q-quantile of `values` (nearest rank).
double Quantile(std::vector<double> values, double q) {
  std::sort(values.begin(), values.end());
  const auto rank = static_cast<size_t>(std::ceil(q * static_cast<double>(values.size())));
  return values[std::clamp<size_t>(rank, 1, values.size()) - 1];
}

// Joint values by name.
v1::JointState State(const std::map<std::string, double>& values) {
  v1::JointState state;
  for (const auto& [name, value] : values) {
    state.add_joint_names(name);
    state.add_positions(value);
  }
  return state;
}

// Where each arm's joint_1 rests (the left one is turned toward +y).
constexpr std::array<double, 2> kJoint1 = {M_PI / 2, 0};
const std::array<std::string, 2> kArms = {"left", "right"};

// Arm a turning joint_1 by 0.3 rad and back over [start_s, start_s + 0.9]:
// cheap to check, and it leaves the cell resting as it was.
v1::TimedMotion Turn(int a, double start_s) {
  v1::TimedMotion turn;
  turn.set_robot(kArms[a]);
  *turn.mutable_start_time() = Duration(start_s);
  v1::JointTrajectory* trajectory = turn.mutable_trajectory();
  trajectory->add_joint_names("joint_1");
  for (const auto& [t, offset] : {std::pair{0.0, 0.0}, {0.45, 0.3}, {0.9, 0.0}}) {
    v1::TrajectoryPoint* point = trajectory->add_points();
    point->add_positions(kJoint1[a] - offset);
    *point->mutable_time_from_start() = Duration(t);
  }
  return turn;
}

v1::CommitMotionRequest Commit(const std::string& cell_id, int64_t expected_revision,
                               const v1::TimedMotion& motion) {
  v1::CommitMotionRequest request;
  request.set_cell_id(cell_id);
  request.set_expected_revision(expected_revision);
  *request.mutable_motion() = motion;
  return request;
}

// When the cell's last motion ends (0: none).
double LastEnd(const v1::Cell& cell) {
  if (cell.motions_size() == 0) return 0;
  const v1::TimedMotion& last = *cell.motions().rbegin();
  return Seconds(last.start_time()) +
         Seconds(last.trajectory().points().rbegin()->time_from_start());
}

// The right arm tilting toward the left one: a small plan.
v1::PlanInCellRequest RightTask(const std::string& cell_id, double start_s) {
  v1::PlanInCellRequest request;
  request.set_cell_id(cell_id);
  request.set_robot("right");
  v1::PlanRequest* plan = request.mutable_plan();
  plan->set_group("arm");
  v1::JointState* goal = plan->mutable_goal()->mutable_joint()->mutable_state();
  for (int k = 0; k < 7; ++k) {
    goal->add_joint_names(fmt::format("joint_{}", k + 1));
    goal->add_positions(k == 1 ? 0.5 : 0.0);
  }
  *request.mutable_start_time() = Duration(start_s);
  return request;
}

std::pair<absl::StatusCode, std::string> CodeAndReason(const Status& status) {
  return {status.code(), ReasonOf(status)};
}
const std::pair<absl::StatusCode, std::string> kEtcdUnavailable = {absl::StatusCode::kUnavailable,
                                                                   "ETCD_UNAVAILABLE"};

class CellReplicasTest : public ::testing::Test {
 protected:
  void SetUp() override {
    if (access(kEtcdBinary, X_OK) != 0) {
      GTEST_SKIP() << kEtcdBinary << " is missing: install etcd-server (deploy/install-deps.sh)";
    }
    etcd_ = std::make_unique<EtcdProcess>();
    ASSERT_TRUE(etcd_->Start()) << "etcd did not start:\n" << etcd_->logs();
    for (auto& replica : replicas_) {
      replica = std::make_unique<ServerProcess>(
          std::vector<std::string>{"--workers=2", "--etcd=" + etcd_->endpoint()});
      ASSERT_TRUE(replica->ready()) << replica->logs();
    }
    for (int i = 0; i < 2; ++i) clients_[i] = replicas_[i]->Connect();
    // Both replicas loaded the demo arm at start; the same files name its id.
    const DemoFiles demo = Demo();
    auto request = client::RobotRequestFromFiles(demo.urdf, demo.srdf);
    ASSERT_TRUE(request.ok()) << request.status();
    auto robot = clients_[0]->RegisterRobot(*request);
    ASSERT_TRUE(robot.ok()) << robot.status();
    robot_id_ = robot->robot_id();
  }
  void TearDown() override {
    if (!HasFailure()) return;
    for (const auto& replica : replicas_) {
      if (replica != nullptr) std::cerr << "replica log:\n" << replica->logs();
    }
    if (etcd_ != nullptr) std::cerr << "etcd's log:\n" << etcd_->logs();
  }

  // Two demo arms facing each other 0.9 m apart (tests/server/cell_service_test.cc).
  v1::Cell FacingArms(const std::string& cell_id) const {
    v1::Cell cell;
    cell.set_cell_id(cell_id);
    v1::CellRobot* left = cell.add_robots();
    left->set_name("left");
    left->set_robot_id(robot_id_);
    *left->mutable_start() = State({{"joint_1", kJoint1[0]}, {"joint_2", 0.75}});
    v1::CellRobot* right = cell.add_robots();
    right->set_name("right");
    right->set_robot_id(robot_id_);
    right->mutable_base_pose()->mutable_position_m()->set_x(0.9);
    right->mutable_base_pose()->mutable_orientation()->set_z(1);  // yaw pi: facing the left arm
    return cell;
  }

  // Whether the replica's trajopt_cells_loaded (the cells it has built)
  // reaches `count` within 10 s.
  bool CellsLoadedBecomes(int replica, double count) const {
    const auto give_up = Steady::now() + 10s;
    for (;;) {
      const std::string exposition = HttpGet(replicas_[replica]->metrics_port(), "/metrics");
      if (MetricValue(exposition, "trajopt_cells_loaded") == count) return true;
      if (Steady::now() > give_up) return false;
      std::this_thread::sleep_for(10ms);
    }
  }

  void Create(int replica, const std::string& cell_id) {
    auto created = clients_[replica]->CreateCell(FacingArms(cell_id));
    ASSERT_TRUE(created.ok()) << created.status();
    ASSERT_EQ(created->revision(), 1);
  }

  std::unique_ptr<EtcdProcess> etcd_;
  std::array<std::unique_ptr<ServerProcess>, 2> replicas_;
  std::array<std::unique_ptr<client::Client>, 2> clients_;
  std::string robot_id_;
};

TEST_F(CellReplicasTest, ACellCreatedOnOneReplicaIsServedAndDeletedOnTheOther) {
  Create(0, "pair");
  // B's watch builds the cell before anyone asks B for it.
  EXPECT_TRUE(CellsLoadedBecomes(1, 1));
  auto fetched = clients_[1]->GetCell("pair");
  ASSERT_TRUE(fetched.ok()) << fetched.status();
  EXPECT_EQ(fetched->revision(), 1);
  ASSERT_EQ(fetched->robots_size(), 2);
  EXPECT_EQ(fetched->robots(0).start().joint_names_size(), 7);

  auto taken = clients_[1]->CreateCell(FacingArms("pair"));
  EXPECT_EQ(CodeAndReason(taken.status()),
            std::pair(absl::StatusCode::kAlreadyExists, std::string("CELL_EXISTS")));

  auto listed = clients_[1]->ListCells();
  ASSERT_TRUE(listed.ok()) << listed.status();
  ASSERT_EQ(listed->size(), 1u);
  EXPECT_EQ((*listed)[0].cell_id(), "pair");
  EXPECT_THAT((*listed)[0].robots(), ::testing::ElementsAre("left", "right"));

  ASSERT_TRUE(clients_[1]->DeleteCell("pair").ok());
  EXPECT_TRUE(CellsLoadedBecomes(0, 0));
  EXPECT_EQ(CodeAndReason(clients_[0]->GetCell("pair").status()),
            std::pair(absl::StatusCode::kNotFound, std::string("UNKNOWN_CELL")));
  EXPECT_EQ(CodeAndReason(clients_[0]->CommitMotion(Commit("pair", 1, Turn(0, 0))).status()),
            std::pair(absl::StatusCode::kNotFound, std::string("UNKNOWN_CELL")));
  // A cell created again under the id starts over, on both replicas.
  Create(1, "pair");
  auto again = clients_[0]->GetCell("pair");
  ASSERT_TRUE(again.ok()) << again.status();
  EXPECT_EQ(again->revision(), 1);
  EXPECT_EQ(again->motions_size(), 0);
}

// A commit acknowledged by one replica is what the other serves on its next
// read (the latency is printed: the 100 ms p99 target is the benchmark's,
// measured in a Release run, not a timed assertion here).
TEST_F(CellReplicasTest, ACommitThroughOneReplicaIsSeenByTheOtherAtOnce) {
  Create(0, "seen");
  constexpr int kCommits = 200;
  std::vector<double> latencies_ms;
  int extra_reads = 0;
  for (int k = 0; k < kCommits; ++k) {
    const int64_t revision = 1 + k;
    auto committed = clients_[0]->CommitMotion(Commit("seen", revision, Turn(k % 2, k)));
    const auto acked = Steady::now();
    ASSERT_TRUE(committed.ok()) << committed.status();
    ASSERT_EQ(committed->revision(), revision + 1);
    for (;;) {
      auto fetched = clients_[1]->GetCell("seen");
      ASSERT_TRUE(fetched.ok()) << fetched.status();
      if (fetched->revision() == revision + 1) {
        latencies_ms.push_back(Milliseconds(Steady::now() - acked));
        ASSERT_EQ(fetched->motions_size(), k + 1);
        EXPECT_EQ(Seconds(fetched->motions(k).start_time()), k);
        break;
      }
      ++extra_reads;
      ASSERT_LT(Milliseconds(Steady::now() - acked), 10'000) << "replica B never saw it";
    }
  }
  const double p50 = Quantile(latencies_ms, 0.5);
  const double p99 = Quantile(latencies_ms, 0.99);
  const double max = Quantile(latencies_ms, 1.0);
  std::printf(
      "commit on A -> GetCell on B shows it, %d commits: p50 %.2f ms, p99 %.2f ms, "
      "max %.2f ms; reads that still showed the old revision: %d\n",
      kCommits, p50, p99, max, extra_reads);
  // A linearizable read serves the new revision on the first try.
  EXPECT_EQ(extra_reads, 0);

  // A plan on B is made against the last commit, and B commits after it.
  v1::PlanInCellRequest task = RightTask("seen", kCommits);
  task.set_expected_revision(1 + kCommits);
  task.set_commit(true);
  auto planned = clients_[1]->PlanInCell(task);
  ASSERT_TRUE(planned.ok()) << planned.status();
  ASSERT_TRUE(planned->result().success()) << planned->result().message();
  EXPECT_EQ(planned->revision(), 1 + kCommits);
  EXPECT_EQ(planned->committed_revision(), 2 + kCommits);
  auto fetched = clients_[0]->GetCell("seen");
  ASSERT_TRUE(fetched.ok()) << fetched.status();
  EXPECT_EQ(fetched->revision(), 2 + kCommits);
  EXPECT_EQ(fetched->motions().rbegin()->robot(), "right");
}

// Two clients commit on one revision, one through each replica, each for
// its own arm: the etcd transaction lets exactly one of them win.
TEST_F(CellReplicasTest, RacingCommitsThroughTwoReplicasHaveExactlyOneWinner) {
  const char* races_env = std::getenv("TRAJOPT_CELL_RACES");
  const int races = races_env != nullptr ? std::atoi(races_env) : 300;
  // The races spread over cells, so that no cell's description (every motion
  // in full, rewritten by each commit) grows large.
  constexpr int kRacesPerCell = 50;
  const int cells = (races + kRacesPerCell - 1) / kRacesPerCell;
  for (int c = 0; c < cells; ++c) Create(c % 2, fmt::format("race-{}", c));

  std::array<std::vector<Status>, 2> outcomes;
  std::barrier sync(2);
  const auto start = Steady::now();
  auto racer = [&](int i) {
    for (int race = 0; race < races; ++race) {
      const int round = race / cells;  // the cell's revision is 1 + round
      const std::string cell_id = fmt::format("race-{}", race % cells);
      const v1::CommitMotionRequest request = Commit(cell_id, 1 + round, Turn(i, round));
      sync.arrive_and_wait();
      outcomes[i].push_back(clients_[i]->CommitMotion(request).status());
    }
  };
  std::thread first(racer, 0), second(racer, 1);
  first.join();
  second.join();
  const double seconds = std::chrono::duration<double>(Steady::now() - start).count();

  std::array<int, 2> wins = {0, 0};
  int exactly_one = 0;
  int decided_by_transaction = 0;  // the loser's read still saw the revision both named
  for (int race = 0; race < races; ++race) {
    SCOPED_TRACE(race);
    const Status& a = outcomes[0][race];
    const Status& b = outcomes[1][race];
    ASSERT_NE(a.ok(), b.ok()) << a << " | " << b;
    const Status& lost = a.ok() ? b : a;
    ASSERT_EQ(CodeAndReason(lost),
              std::pair(absl::StatusCode::kAborted, std::string("CELL_REVISION_STALE")))
        << lost;
    EXPECT_EQ(FieldOf(lost), "expected_revision");
    ++wins[a.ok() ? 0 : 1];
    ++exactly_one;
    if (std::string(lost.message()).find("while this commit was checked") != std::string::npos) {
      ++decided_by_transaction;
    }
  }
  std::printf(
      "%d races over %d cells in %.1f s: exactly one winner in %d; replica A won %d, B %d; "
      "%d lost at the etcd transaction, the others at the read\n",
      races, cells, seconds, exactly_one, wins[0], wins[1], decided_by_transaction);
  // Each winner's motion is in its cell, on both replicas, in race order.
  for (int c = 0; c < cells; ++c) {
    const std::string cell_id = fmt::format("race-{}", c);
    const int rounds = (races - c + cells - 1) / cells;
    for (int replica = 0; replica < 2; ++replica) {
      auto cell = clients_[replica]->GetCell(cell_id);
      ASSERT_TRUE(cell.ok()) << cell.status();
      ASSERT_EQ(cell->revision(), 1 + rounds) << cell_id;
      ASSERT_EQ(cell->motions_size(), rounds) << cell_id;
      for (int round = 0; round < rounds; ++round) {
        const int race = round * cells + c;
        EXPECT_EQ(cell->motions(round).robot(), kArms[outcomes[0][race].ok() ? 0 : 1]);
      }
    }
  }
}

// etcd SIGKILLed in the middle of a run of commits and restarted on the same
// data directory: while it is down both replicas answer UNAVAILABLE (never a
// plan or a cell from what they built before), and afterwards every commit
// that was acknowledged is there.
TEST_F(CellReplicasTest, EtcdRestartedDuringCommitsLosesNoAcknowledgedCommit) {
  Create(0, "durable");
  struct Acked {
    int64_t revision;
    double start_s;
  };
  std::mutex mu;  // guards the three below
  std::vector<Acked> acked;
  int unavailable = 0;
  std::vector<std::string> unexpected;
  std::atomic<bool> stop{false};
  // Alternating replicas: read the cell, commit the next turn of the left
  // arm after its last motion; an outcome lost with etcd shows in the next read.
  std::thread committer([&] {
    const std::array<std::unique_ptr<client::Client>, 2> clients = {replicas_[0]->Connect(),
                                                                    replicas_[1]->Connect()};
    for (int k = 0; !stop; ++k) {
      client::Client& client = *clients[k % 2];
      auto cell = client.GetCell("durable");
      if (!cell.ok()) {
        std::lock_guard lock(mu);
        if (CodeAndReason(cell.status()) == kEtcdUnavailable) {
          ++unavailable;
        } else {
          unexpected.push_back(cell.status().ToString());
        }
        continue;
      }
      const double start_s = std::floor(LastEnd(*cell)) + 1;
      auto committed = client.CommitMotion(Commit("durable", cell->revision(), Turn(0, start_s)));
      std::lock_guard lock(mu);
      if (committed.ok()) {
        acked.push_back({committed->revision(), start_s});
      } else if (CodeAndReason(committed.status()) == kEtcdUnavailable) {
        ++unavailable;
      } else {
        unexpected.push_back(committed.status().ToString());
      }
    }
  });
  const auto acked_count = [&] {
    std::lock_guard lock(mu);
    return acked.size();
  };
  const auto wait_for_acks = [&](size_t count) {
    const auto give_up = Steady::now() + 60s;
    while (acked_count() < count && Steady::now() < give_up) std::this_thread::sleep_for(5ms);
    return acked_count() >= count;
  };
  ASSERT_TRUE(wait_for_acks(30));

  etcd_->Kill();
  const size_t acked_before = acked_count();
  // Every cell call on both replicas, once etcd is gone.
  std::vector<std::string> down_answers;
  for (int replica = 0; replica < 2; ++replica) {
    SCOPED_TRACE(replica);
    client::Client& client = *clients_[replica];
    const Status get = client.GetCell("durable").status();
    EXPECT_EQ(CodeAndReason(get), kEtcdUnavailable) << get;
    const Status commit =
        client.CommitMotion(Commit("durable", 1 + acked_before, Turn(1, 1e4))).status();
    EXPECT_EQ(CodeAndReason(commit), kEtcdUnavailable) << commit;
    const Status plan = client.PlanInCell(RightTask("durable", 1e4)).status();
    EXPECT_EQ(CodeAndReason(plan), kEtcdUnavailable) << plan;
    const Status list = client.ListCells().status();
    EXPECT_EQ(CodeAndReason(list), kEtcdUnavailable) << list;
    down_answers.push_back(std::string(plan.message()));
  }
  const auto restarted = Steady::now();
  ASSERT_TRUE(etcd_->Start()) << etcd_->logs();
  // Commits go on through both replicas once etcd is back.
  const size_t acked_at_restart = acked_count();
  ASSERT_TRUE(wait_for_acks(acked_at_restart + 1));
  const double back_ms = Milliseconds(Steady::now() - restarted);
  ASSERT_TRUE(wait_for_acks(acked_at_restart + 30));
  stop = true;
  committer.join();

  std::lock_guard lock(mu);
  EXPECT_THAT(unexpected, ::testing::IsEmpty());
  auto final_a = clients_[0]->GetCell("durable");
  auto final_b = clients_[1]->GetCell("durable");
  ASSERT_TRUE(final_a.ok()) << final_a.status();
  ASSERT_TRUE(final_b.ok()) << final_b.status();
  EXPECT_EQ(final_a->SerializeAsString(), final_b->SerializeAsString());
  // Revision n holds n - 1 motions: the commit acknowledged as revision n is
  // motion n - 2.
  int lost = 0;
  for (const Acked& commit : acked) {
    ASSERT_LE(commit.revision, final_a->revision());
    const v1::TimedMotion& motion = final_a->motions(static_cast<int>(commit.revision - 2));
    if (motion.robot() != "left" || Seconds(motion.start_time()) != commit.start_s) ++lost;
  }
  EXPECT_EQ(lost, 0);
  const int64_t unacknowledged = final_a->revision() - 1 - static_cast<int64_t>(acked.size());
  std::printf(
      "etcd killed after %zu acknowledged commits, restarted after the probes; "
      "%zu acknowledged in all, %d lost; %d calls answered UNAVAILABLE "
      "ETCD_UNAVAILABLE meanwhile; %lld commits applied without an acknowledgement; "
      "first commit acknowledged %.0f ms after etcd was started again\n",
      acked_before, acked.size(), lost, unavailable, static_cast<long long>(unacknowledged),
      back_ms);
  std::printf("PlanInCell while etcd was down: %s\n", down_answers[0].c_str());
}

}  // namespace
}  // namespace trajopt::testing
