// Multi-robot cells over the wire: a real trajopt-server on loopback, two
// demo arms (models/demo_arm, loaded at start) facing each other 0.9 m
// apart, driven by the C++ client library.
//
// The left arm starts tilted toward +y and its task swings it, at the same
// tilt, over to -y: half-way it points at the right arm. The right arm's task
// tilts it toward the left arm, into the space the left arm swings through
// half-way, so doing it at the same time on the straight line collides, and
// its goal is clear of the left arm only once that has passed.

#include <array>
#include <atomic>
#include <barrier>
#include <cmath>
#include <map>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <fmt/format.h>
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "client/client.h"
#include "tests/server/server_process.h"
#include "tests/support/shared_data.h"

namespace trajopt::testing {
namespace {

using ::testing::HasSubstr;
namespace v1 = ::trajopt::v1;

constexpr double kTilt = 0.75;       // the left arm's joint_2 throughout its swing
constexpr double kReach = 0.8;       // the right arm's joint_2 at its goal
constexpr double kSeparation = 0.9;  // between the bases, m

double Seconds(const google::protobuf::Duration& d) { return d.seconds() + d.nanos() * 1e-9; }

google::protobuf::Duration Duration(double seconds) {
  google::protobuf::Duration d;
  const auto ns = static_cast<int64_t>(std::llround(seconds * 1e9));
  d.set_seconds(ns / 1'000'000'000);
  d.set_nanos(static_cast<int32_t>(ns % 1'000'000'000));
  return d;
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

// A plan for the demo arm's group to a joint goal (joint_1 .. joint_7).
v1::PlanRequest ArmGoal(const std::array<double, 7>& q) {
  v1::PlanRequest plan;
  plan.set_group("arm");
  v1::JointState* goal = plan.mutable_goal()->mutable_joint()->mutable_state();
  for (int k = 0; k < 7; ++k) {
    goal->add_joint_names(fmt::format("joint_{}", k + 1));
    goal->add_positions(q[k]);
  }
  return plan;
}

const std::array<double, 7> kLeftGoal = {-M_PI / 2, kTilt, 0, 0, 0, 0, 0};
const std::array<double, 7> kRightGoal = {0, kReach, 0, 0, 0, 0, 0};

// `robot` moving the joints `from` names to `to` at constant speed over
// [start_s, start_s + duration_s]; the others keep their values.
v1::TimedMotion Line(const std::string& robot, double start_s, double duration_s,
                     const std::map<std::string, double>& from,
                     const std::map<std::string, double>& to) {
  v1::TimedMotion motion;
  motion.set_robot(robot);
  *motion.mutable_start_time() = Duration(start_s);
  v1::JointTrajectory* trajectory = motion.mutable_trajectory();
  for (const auto& [name, value] : from) trajectory->add_joint_names(name);
  for (const auto* values : {&from, &to}) {
    v1::TrajectoryPoint* point = trajectory->add_points();
    for (const auto& [name, value] : *values) point->add_positions(value);
  }
  *trajectory->mutable_points(1)->mutable_time_from_start() = Duration(duration_s);
  return motion;
}

// The right arm from upright to its goal along the straight line.
v1::TimedMotion RightReach(double start_s, double duration_s) {
  return Line("right", start_s, duration_s, {{"joint_2", 0.0}}, {{"joint_2", kReach}});
}

// When a committed (or planned) motion ends, in cell time.
double EndOf(const v1::TimedMotion& motion) {
  const auto& points = motion.trajectory().points();
  return Seconds(motion.start_time()) + Seconds(points.rbegin()->time_from_start());
}

// The (code, reason, field) of a failed call.
struct Failure {
  absl::StatusCode code;
  std::string reason;
  std::string field;
  bool operator==(const Failure&) const = default;
};
std::ostream& operator<<(std::ostream& os, const Failure& f) {
  return os << absl::StatusCodeToString(f.code) << " / " << f.reason << " / '" << f.field << "'";
}
template <typename T>
Failure FailureOf(const StatusOr<T>& result) {
  EXPECT_FALSE(result.ok());
  return {result.status().code(), ReasonOf(result.status()), FieldOf(result.status())};
}

const auto kInvalid = absl::StatusCode::kInvalidArgument;

class CellServiceTest : public ::testing::Test {
 protected:
  void SetUp() override {
    server_ = std::make_unique<ServerProcess>(std::vector<std::string>{"--workers=2"});
    ASSERT_TRUE(server_->ready()) << server_->logs();
    client_ = server_->Connect();
    // The server loaded the demo arm at start; the same files name its id.
    const DemoFiles demo = Demo();
    auto request = client::RobotRequestFromFiles(demo.urdf, demo.srdf);
    ASSERT_TRUE(request.ok()) << request.status();
    auto robot = client_->RegisterRobot(*request);
    ASSERT_TRUE(robot.ok()) << robot.status();
    robot_id_ = robot->robot_id();
  }
  void TearDown() override {
    if (HasFailure() && server_ != nullptr) std::cerr << "server log:\n" << server_->logs();
  }

  // The facing arms, with a post off to the side as the static scene.
  v1::Cell FacingArms(const std::string& cell_id) const {
    v1::Cell cell;
    cell.set_cell_id(cell_id);
    v1::CellRobot* left = cell.add_robots();
    left->set_name("left");
    left->set_robot_id(robot_id_);
    *left->mutable_start() = State({{"joint_1", M_PI / 2}, {"joint_2", kTilt}});
    v1::CellRobot* right = cell.add_robots();
    right->set_name("right");
    right->set_robot_id(robot_id_);
    right->mutable_base_pose()->mutable_position_m()->set_x(kSeparation);
    right->mutable_base_pose()->mutable_orientation()->set_z(1);  // yaw pi: facing the left arm
    v1::SceneObject* post = cell.add_objects();
    post->set_id("post");
    post->mutable_pose()->mutable_position_m()->set_x(kSeparation / 2);
    post->mutable_pose()->mutable_position_m()->set_y(1.3);
    post->mutable_pose()->mutable_position_m()->set_z(0.5);
    post->mutable_box()->mutable_size_m()->set_x(0.1);
    post->mutable_box()->mutable_size_m()->set_y(0.1);
    post->mutable_box()->mutable_size_m()->set_z(1.0);
    return cell;
  }

  v1::Cell Create(const std::string& cell_id) {
    auto created = client_->CreateCell(FacingArms(cell_id));
    EXPECT_TRUE(created.ok()) << created.status();
    return created.ok() ? *created : v1::Cell();
  }

  v1::PlanInCellRequest Task(const std::string& cell_id, const std::string& robot,
                             const std::array<double, 7>& goal, double start_s = 0) const {
    v1::PlanInCellRequest request;
    request.set_cell_id(cell_id);
    request.set_robot(robot);
    *request.mutable_plan() = ArmGoal(goal);
    *request.mutable_start_time() = Duration(start_s);
    return request;
  }

  v1::CommitMotionRequest Commit(const std::string& cell_id, int64_t expected_revision,
                                 const v1::TimedMotion& motion) const {
    v1::CommitMotionRequest request;
    request.set_cell_id(cell_id);
    request.set_expected_revision(expected_revision);
    *request.mutable_motion() = motion;
    return request;
  }

  // Plans the left arm's swing and commits it in the same call: revision 2.
  v1::PlanInCellResponse CommitLeftSwing(const std::string& cell_id) {
    v1::PlanInCellRequest request = Task(cell_id, "left", kLeftGoal);
    request.set_commit(true);
    auto planned = client_->PlanInCell(request);
    EXPECT_TRUE(planned.ok()) << planned.status();
    if (!planned.ok()) return {};
    EXPECT_TRUE(planned->result().success()) << planned->result().message();
    EXPECT_EQ(planned->revision(), 1);
    EXPECT_EQ(planned->committed_revision(), 2);
    return *planned;
  }

  std::unique_ptr<ServerProcess> server_;
  std::unique_ptr<client::Client> client_;
  std::string robot_id_;
};

TEST_F(CellServiceTest, CreateGetListAndDeleteACell) {
  const v1::Cell created = Create("pair");
  EXPECT_EQ(created.cell_id(), "pair");
  EXPECT_EQ(created.revision(), 1);
  ASSERT_EQ(created.robots_size(), 2);
  EXPECT_EQ(created.motions_size(), 0);
  EXPECT_EQ(created.objects_size(), 1);
  // Starts name every joint: those not given are at 0 (inside the limits).
  const v1::JointState& start = created.robots(0).start();
  ASSERT_EQ(start.joint_names_size(), 7);
  EXPECT_EQ(start.joint_names(0), "joint_1");
  EXPECT_DOUBLE_EQ(start.positions(0), M_PI / 2);
  EXPECT_DOUBLE_EQ(start.positions(1), kTilt);
  for (int k = 2; k < 7; ++k) EXPECT_EQ(start.positions(k), 0) << k;
  EXPECT_EQ(created.robots(1).start().joint_names_size(), 7);
  EXPECT_EQ(created.robots(1).base_pose().position_m().x(), kSeparation);

  auto fetched = client_->GetCell("pair");
  ASSERT_TRUE(fetched.ok()) << fetched.status();
  EXPECT_EQ(fetched->SerializeAsString(), created.SerializeAsString());

  // The server picks ids it is not given.
  v1::Cell unnamed = FacingArms("");
  auto picked = client_->CreateCell(unnamed);
  ASSERT_TRUE(picked.ok()) << picked.status();
  EXPECT_EQ(picked->cell_id().rfind("cell-", 0), 0u) << picked->cell_id();

  auto listed = client_->ListCells();
  ASSERT_TRUE(listed.ok()) << listed.status();
  ASSERT_EQ(listed->size(), 2u);
  const v1::CellSummary& pair = (*listed)[(*listed)[0].cell_id() == "pair" ? 0 : 1];
  EXPECT_EQ(pair.cell_id(), "pair");
  EXPECT_EQ(pair.revision(), 1);
  EXPECT_THAT(pair.robots(), ::testing::ElementsAre("left", "right"));
  EXPECT_EQ(pair.motion_count(), 0);

  ASSERT_TRUE(client_->DeleteCell("pair").ok());
  EXPECT_EQ(FailureOf(client_->GetCell("pair")),
            (Failure{absl::StatusCode::kNotFound, "UNKNOWN_CELL", "cell_id"}));
  auto deleted_again = client_->DeleteCell("pair");
  EXPECT_EQ(deleted_again.code(), absl::StatusCode::kNotFound);
  EXPECT_EQ(ReasonOf(deleted_again), "UNKNOWN_CELL");
  listed = client_->ListCells();
  ASSERT_TRUE(listed.ok());
  ASSERT_EQ(listed->size(), 1u);
  EXPECT_EQ((*listed)[0].cell_id(), picked->cell_id());
  // Taken ids are refused; a deleted one is free again.
  EXPECT_EQ(FailureOf(client_->CreateCell(FacingArms(picked->cell_id()))),
            (Failure{absl::StatusCode::kAlreadyExists, "CELL_EXISTS", "cell.cell_id"}));
  EXPECT_TRUE(client_->CreateCell(FacingArms("pair")).ok());
}

// The scenario of the file's comment, end to end.
TEST_F(CellServiceTest, ASecondPlanAvoidsTheFirstInTimeWhereTheStraightLineCollides) {
  Create("pair");
  const v1::PlanInCellResponse left = CommitLeftSwing("pair");
  ASSERT_TRUE(left.result().success());
  const v1::JointTrajectory& swing = left.result().trajectory();
  ASSERT_GE(swing.points_size(), 2);
  EXPECT_EQ(Seconds(swing.points(0).time_from_start()), 0);
  const double left_end = Seconds(swing.points(swing.points_size() - 1).time_from_start());
  EXPECT_NEAR(left_end, Seconds(left.result().duration()), 1e-9);

  // The cell holds the swing, every joint named, in absolute time.
  auto cell = client_->GetCell("pair");
  ASSERT_TRUE(cell.ok()) << cell.status();
  EXPECT_EQ(cell->revision(), 2);
  ASSERT_EQ(cell->motions_size(), 1);
  const v1::TimedMotion& committed = cell->motions(0);
  EXPECT_EQ(committed.robot(), "left");
  EXPECT_EQ(Seconds(committed.start_time()), 0);
  EXPECT_EQ(committed.trajectory().joint_names_size(), 7);
  ASSERT_EQ(committed.trajectory().points_size(), swing.points_size());
  EXPECT_NEAR(EndOf(committed), left_end, 1e-9);
  const auto& first = committed.trajectory().points(0).positions();
  const auto& last = committed.trajectory().points(swing.points_size() - 1).positions();
  EXPECT_NEAR(first[0], M_PI / 2, 1e-9);
  EXPECT_NEAR(last[0], -M_PI / 2, 1e-3);
  EXPECT_NEAR(last[1], kTilt, 1e-3);

  // The right arm's plan at the same time succeeds: it waits for the swing.
  auto right = client_->PlanInCell(Task("pair", "right", kRightGoal));
  ASSERT_TRUE(right.ok()) << right.status();
  ASSERT_TRUE(right->result().success()) << right->result().message();
  EXPECT_TRUE(right->result().collision_free());
  EXPECT_EQ(right->revision(), 2);
  EXPECT_EQ(right->committed_revision(), 0);  // not asked to
  const double right_duration = Seconds(right->result().duration());
  ASSERT_GT(right_duration, 0);

  // The straight line on the same schedule hits the swinging arm.
  auto straight = client_->CommitMotion(Commit("pair", 2, RightReach(0, right_duration)));
  EXPECT_EQ(FailureOf(straight), (Failure{absl::StatusCode::kFailedPrecondition, "COLLISION", ""}));
  EXPECT_THAT(std::string(straight.status().message()), HasSubstr("left/"));

  // The server's commit check accepts the plan as the response gave it.
  v1::TimedMotion planned;
  planned.set_robot("right");
  *planned.mutable_start_time() = right->start_time();
  *planned.mutable_trajectory() = right->result().trajectory();
  auto accepted = client_->CommitMotion(Commit("pair", 2, planned));
  ASSERT_TRUE(accepted.ok()) << accepted.status();
  EXPECT_EQ(accepted->revision(), 3);

  cell = client_->GetCell("pair");
  ASSERT_TRUE(cell.ok()) << cell.status();
  EXPECT_EQ(cell->revision(), 3);
  ASSERT_EQ(cell->motions_size(), 2);
  EXPECT_EQ(cell->motions(1).robot(), "right");
  EXPECT_NEAR(EndOf(cell->motions(1)), right_duration, 1e-9);
  EXPECT_NEAR(cell->motions(1).trajectory().points().rbegin()->positions(1), kReach, 1e-3);
}

TEST_F(CellServiceTest, AStraightLineIsAcceptedOnceTheOtherArmHasPassed) {
  Create("pair");
  const v1::PlanInCellResponse left = CommitLeftSwing("pair");
  const double left_end = Seconds(left.result().duration());
  ASSERT_GT(left_end, 0);
  // Resting at its goal through the swing is refused as well.
  EXPECT_EQ(FailureOf(client_->CommitMotion(Commit("pair", 2, RightReach(0, 1.0)))).reason,
            "COLLISION");
  auto later = client_->CommitMotion(Commit("pair", 2, RightReach(left_end + 0.5, 1.0)));
  ASSERT_TRUE(later.ok()) << later.status();
  EXPECT_EQ(later->revision(), 3);
  // The right arm is now at its goal: a motion from upright does not start
  // where it is.
  EXPECT_EQ(FailureOf(client_->CommitMotion(Commit("pair", 3, RightReach(left_end + 2, 1.0)))),
            (Failure{kInvalid, "START_MISMATCH", "motion.trajectory.points"}));
}

// Of two commits on one revision exactly one wins, round after round.
TEST_F(CellServiceTest, RacingCommitsOnOneRevisionHaveExactlyOneWinner) {
  Create("race");
  constexpr int kRounds = 20;
  const std::array<std::string, 2> robots = {"left", "right"};
  std::array<std::vector<Status>, 2> outcomes;
  std::barrier sync(2);
  const std::array<double, 2> joint_1 = {M_PI / 2, 0};  // where each starts
  auto racer = [&](int i) {
    auto client = server_->Connect();
    for (int round = 0; round < kRounds; ++round) {
      // A turn there and back, so that every round starts from the cell's
      // starts. Its commit check takes long enough that both checks run and
      // the swap decides (a wait in place was checked so fast that the loser
      // always saw the new revision first). One second per round, so that
      // no motion overlaps the robot's previous one.
      v1::TimedMotion turn;
      turn.set_robot(robots[i]);
      *turn.mutable_start_time() = Duration(round);
      v1::JointTrajectory* trajectory = turn.mutable_trajectory();
      trajectory->add_joint_names("joint_1");
      for (const auto& [t, offset] : {std::pair{0.0, 0.0}, {0.45, 0.3}, {0.9, 0.0}}) {
        v1::TrajectoryPoint* point = trajectory->add_points();
        point->add_positions(joint_1[i] - offset);
        *point->mutable_time_from_start() = Duration(t);
      }
      sync.arrive_and_wait();
      outcomes[i].push_back(client->CommitMotion(Commit("race", 1 + round, turn)).status());
      sync.arrive_and_wait();
    }
  };
  std::thread first(racer, 0), second(racer, 1);
  first.join();
  second.join();
  for (int round = 0; round < kRounds; ++round) {
    SCOPED_TRACE(round);
    const Status& a = outcomes[0][round];
    const Status& b = outcomes[1][round];
    ASSERT_NE(a.ok(), b.ok()) << a << " | " << b;
    const Status& lost = a.ok() ? b : a;
    EXPECT_EQ(lost.code(), absl::StatusCode::kAborted) << lost;
    EXPECT_EQ(ReasonOf(lost), "CELL_REVISION_STALE");
    EXPECT_EQ(FieldOf(lost), "expected_revision");
  }
  auto cell = client_->GetCell("race");
  ASSERT_TRUE(cell.ok()) << cell.status();
  EXPECT_EQ(cell->revision(), 1 + kRounds);
  EXPECT_EQ(cell->motions_size(), kRounds);
}

// Two plans against one revision, each committing in the same call: the one
// that finishes second lost its revision.
TEST_F(CellServiceTest, APlanCommittedAgainstARevisionThatMovedOnIsAborted) {
  Create("pair");
  v1::PlanInCellRequest left = Task("pair", "left", kLeftGoal);
  v1::PlanInCellRequest right = Task("pair", "right", kRightGoal);
  for (v1::PlanInCellRequest* request : {&left, &right}) {
    request->set_expected_revision(1);
    request->set_commit(true);
  }
  StatusOr<v1::PlanInCellResponse> left_planned, right_planned;
  std::thread left_thread([&] { left_planned = server_->Connect()->PlanInCell(left); });
  std::thread right_thread([&] { right_planned = server_->Connect()->PlanInCell(right); });
  left_thread.join();
  right_thread.join();
  ASSERT_NE(left_planned.ok(), right_planned.ok())
      << left_planned.status() << " | " << right_planned.status();
  const auto& won = left_planned.ok() ? left_planned : right_planned;
  const auto& lost = left_planned.ok() ? right_planned : left_planned;
  EXPECT_TRUE(won->result().success()) << won->result().message();
  EXPECT_EQ(won->revision(), 1);
  EXPECT_EQ(won->committed_revision(), 2);
  EXPECT_EQ(lost.status().code(), absl::StatusCode::kAborted) << lost.status();
  EXPECT_EQ(ReasonOf(lost.status()), "CELL_REVISION_STALE");
  auto cell = client_->GetCell("pair");
  ASSERT_TRUE(cell.ok()) << cell.status();
  EXPECT_EQ(cell->revision(), 2);
  EXPECT_EQ(cell->motions_size(), 1);

  // Naming the revision that is gone is refused before planning; the
  // current one (0) is planned against.
  v1::PlanInCellRequest again = left_planned.ok() ? right : left;
  EXPECT_EQ(FailureOf(client_->PlanInCell(again)),
            (Failure{absl::StatusCode::kAborted, "CELL_REVISION_STALE", "expected_revision"}));
  again.set_expected_revision(0);
  again.set_commit(false);
  auto current = client_->PlanInCell(again);
  ASSERT_TRUE(current.ok()) << current.status();
  EXPECT_EQ(current->revision(), 2);
  EXPECT_EQ(current->committed_revision(), 0);
}

// PlanInCell runs as Plan does: the call's deadline ends the solve, and the
// server answers DEADLINE_EXCEEDED itself, having committed nothing.
TEST_F(CellServiceTest, ADeadlineEndsAPlanInACellAndNothingIsCommitted) {
  Create("pair");
  v1::PlanInCellRequest request = Task("pair", "left", kLeftGoal);
  request.set_commit(true);
  v1::PlanRequest* plan = request.mutable_plan();
  plan->set_num_steps(1000);
  plan->mutable_sco()->mutable_max_iterations()->set_value(1000);
  plan->mutable_sco()->mutable_function_tolerance()->set_value(1e-12);
  plan->mutable_sco()->mutable_step_tolerance()->set_value(1e-12);
  auto late = server_->Connect(std::chrono::milliseconds(300))->PlanInCell(request);
  EXPECT_EQ(late.status().code(), absl::StatusCode::kDeadlineExceeded) << late.status();
  const auto answered = [&] {
    std::istringstream lines(server_->logs());
    for (std::string line; std::getline(lines, line);) {
      if (line.find("method=PlanInCell") != std::string::npos &&
          line.find("code=DEADLINE_EXCEEDED") != std::string::npos) {
        return true;
      }
    }
    return false;
  };
  const auto give_up = std::chrono::steady_clock::now() + std::chrono::seconds(60);
  while (!answered() && std::chrono::steady_clock::now() < give_up) {
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  ASSERT_TRUE(answered());
  auto cell = client_->GetCell("pair");
  ASSERT_TRUE(cell.ok()) << cell.status();
  EXPECT_EQ(cell->revision(), 1);
  EXPECT_EQ(cell->motions_size(), 0);
}

TEST_F(CellServiceTest, BadMotionsNameTheirReasonAndField) {
  Create("pair");
  const auto commit = [&](const v1::TimedMotion& motion, int64_t revision = 1) {
    return FailureOf(client_->CommitMotion(Commit("pair", revision, motion)));
  };
  const v1::TimedMotion good = RightReach(0, 1.0);
  ASSERT_EQ(commit(good, 7),
            (Failure{absl::StatusCode::kAborted, "CELL_REVISION_STALE", "expected_revision"}));
  EXPECT_EQ(commit(good, 0).reason, "CELL_REVISION_STALE");  // a commit names its revision
  EXPECT_EQ(FailureOf(client_->CommitMotion(Commit("nowhere", 1, good))),
            (Failure{absl::StatusCode::kNotFound, "UNKNOWN_CELL", "cell_id"}));

  v1::TimedMotion motion = good;
  motion.set_robot("middle");
  EXPECT_EQ(commit(motion), (Failure{kInvalid, "UNKNOWN_CELL_ROBOT", "motion.robot"}));

  // Not from where the right arm rests (upright).
  motion = Line("right", 0, 1.0, {{"joint_2", 0.3}}, {{"joint_2", kReach}});
  EXPECT_EQ(commit(motion), (Failure{kInvalid, "START_MISMATCH", "motion.trajectory.points"}));

  motion = good;
  *motion.mutable_trajectory()->mutable_points(1)->mutable_time_from_start() = Duration(0);
  EXPECT_EQ(commit(motion),
            (Failure{kInvalid, "TIMES_NOT_INCREASING", "motion.trajectory.points"}));
  motion = good;
  *motion.mutable_trajectory()->mutable_points(0)->mutable_time_from_start() = Duration(0.1);
  EXPECT_EQ(commit(motion), (Failure{kInvalid, "FIRST_TIME_NOT_ZERO",
                                     "motion.trajectory.points[0].time_from_start"}));
  motion = good;
  motion.mutable_trajectory()->clear_points();
  EXPECT_EQ(commit(motion), (Failure{kInvalid, "EMPTY_TRAJECTORY", "motion.trajectory.points"}));
  motion = good;
  motion.mutable_start_time()->set_seconds(-1);
  EXPECT_EQ(commit(motion), (Failure{kInvalid, "INVALID_DURATION", "motion.start_time"}));

  // joint_2 may move 1.7 rad/s: 0.8 rad in 0.2 s is twice that.
  EXPECT_EQ(commit(RightReach(0, 0.2)),
            (Failure{kInvalid, "VELOCITY_LIMIT_EXCEEDED", "motion.trajectory.points"}));
  EXPECT_EQ(commit(Line("right", 0, 10, {{"joint_2", 0.0}}, {{"joint_2", 2.5}})),
            (Failure{kInvalid, "OUTSIDE_JOINT_LIMITS", "motion.trajectory.points"}));

  motion = good;
  motion.mutable_trajectory()->set_joint_names(0, "elbow");
  EXPECT_EQ(commit(motion),
            (Failure{kInvalid, "UNKNOWN_JOINT", "motion.trajectory.joint_names[0]"}));
  motion = good;
  motion.mutable_trajectory()->mutable_points(1)->add_positions(0);
  EXPECT_EQ(commit(motion),
            (Failure{kInvalid, "JOINT_COUNT_MISMATCH", "motion.trajectory.points[1].positions"}));
  motion = good;
  motion.mutable_trajectory()->mutable_points(1)->set_positions(0, std::nan(""));
  EXPECT_EQ(commit(motion),
            (Failure{kInvalid, "NON_FINITE_VALUE", "motion.trajectory.points[1].positions[0]"}));

  // After a motion, the next may start only once it has ended.
  auto committed = client_->CommitMotion(Commit("pair", 1, good));
  ASSERT_TRUE(committed.ok()) << committed.status();
  EXPECT_EQ(
      commit(Line("right", 0.5, 1.0, {{"joint_2", kReach / 2}}, {{"joint_2", 0.0}}), 2),
      (Failure{absl::StatusCode::kFailedPrecondition, "MOTION_IN_PROGRESS", "motion.start_time"}));
  // Nothing refused was committed.
  auto cell = client_->GetCell("pair");
  ASSERT_TRUE(cell.ok()) << cell.status();
  EXPECT_EQ(cell->revision(), 2);
  EXPECT_EQ(cell->motions_size(), 1);
}

TEST_F(CellServiceTest, BadPlansInACellNameTheirReasonAndField) {
  Create("pair");
  const auto plan = [&](const v1::PlanInCellRequest& request) {
    return FailureOf(client_->PlanInCell(request));
  };
  const v1::PlanInCellRequest good = Task("pair", "right", kRightGoal);
  v1::PlanInCellRequest request = good;
  request.set_cell_id("nowhere");
  EXPECT_EQ(plan(request), (Failure{absl::StatusCode::kNotFound, "UNKNOWN_CELL", "cell_id"}));
  request = good;
  request.set_robot("middle");
  EXPECT_EQ(plan(request), (Failure{kInvalid, "UNKNOWN_CELL_ROBOT", "robot"}));
  request = good;
  request.set_expected_revision(5);
  EXPECT_EQ(plan(request),
            (Failure{absl::StatusCode::kAborted, "CELL_REVISION_STALE", "expected_revision"}));

  // What the cell supplies must be left unset.
  request = good;
  request.mutable_plan()->set_robot_id(robot_id_);
  EXPECT_EQ(plan(request), (Failure{kInvalid, "FIELD_SET_BY_CELL", "plan.robot_id"}));
  request = good;
  *request.mutable_plan()->mutable_start() = State({{"joint_2", 0.0}});
  EXPECT_EQ(plan(request), (Failure{kInvalid, "FIELD_SET_BY_CELL", "plan.start"}));
  request = good;
  request.mutable_plan()->mutable_scene()->set_scene_id("s");
  EXPECT_EQ(plan(request), (Failure{kInvalid, "FIELD_SET_BY_CELL", "plan.scene"}));
  request = good;
  *request.mutable_plan()->mutable_fixed_joints() = State({{"joint_7", 0.0}});
  EXPECT_EQ(plan(request), (Failure{kInvalid, "FIELD_SET_BY_CELL", "plan.fixed_joints"}));

  // The plan's own fields, named under plan.
  request = good;
  request.mutable_plan()->set_group("legs");
  EXPECT_EQ(plan(request), (Failure{kInvalid, "UNKNOWN_GROUP", "plan.group"}));
  request = good;
  request.mutable_plan()->set_num_steps(1);
  EXPECT_EQ(plan(request), (Failure{kInvalid, "NUM_STEPS_OUT_OF_RANGE", "plan.num_steps"}));
  request = good;
  request.mutable_plan()->mutable_goal()->mutable_joint()->mutable_state()->set_positions(1, 9);
  EXPECT_EQ(plan(request),
            (Failure{kInvalid, "OUTSIDE_JOINT_LIMITS", "plan.goal.joint.state.positions"}));
  request = good;
  request.mutable_plan()->mutable_sco()->mutable_max_iterations()->set_value(1'000'000);
  EXPECT_EQ(plan(request), (Failure{kInvalid, "ABOVE_SERVER_LIMIT", "plan.sco.max_iterations"}));
  // Moving robots are checked between waypoints: discrete collision cannot do that.
  request = good;
  request.mutable_plan()->mutable_collision()->mutable_continuous()->set_value(false);
  EXPECT_EQ(plan(request),
            (Failure{kInvalid, "MOVING_OBSTACLES_NEED_CONTINUOUS", "plan.collision.continuous"}));
  request = good;
  request.mutable_start_time()->set_nanos(-1);
  EXPECT_EQ(plan(request), (Failure{kInvalid, "INVALID_DURATION", "start_time"}));
  request = good;
  *request.mutable_end_by() = Duration(0);
  EXPECT_EQ(plan(request), (Failure{kInvalid, "INVALID_END_TIME", "end_by"}));

  // A task while the robot is still moving.
  ASSERT_TRUE(client_->CommitMotion(Commit("pair", 1, RightReach(0, 1.0))).ok());
  request = good;
  *request.mutable_start_time() = Duration(0.5);
  EXPECT_EQ(plan(request),
            (Failure{absl::StatusCode::kFailedPrecondition, "MOTION_IN_PROGRESS", ""}));
}

TEST_F(CellServiceTest, BadCellsNameTheirReasonAndField) {
  const auto create = [&](const v1::Cell& cell) { return FailureOf(client_->CreateCell(cell)); };
  v1::Cell cell = FacingArms("bad");
  cell.mutable_robots(1)->set_robot_id("sha256:0000");
  EXPECT_EQ(create(cell),
            (Failure{absl::StatusCode::kNotFound, "UNKNOWN_ROBOT", "cell.robots[1].robot_id"}));
  cell = FacingArms("bad");
  cell.clear_robots();
  EXPECT_EQ(create(cell), (Failure{kInvalid, "EMPTY_CELL", "cell.robots"}));
  cell = FacingArms("bad");
  cell.mutable_robots(1)->set_name("left");
  EXPECT_EQ(create(cell), (Failure{kInvalid, "DUPLICATE_ROBOT_NAME", "cell.robots[1].name"}));
  cell.mutable_robots(1)->set_name("right/arm");
  EXPECT_EQ(create(cell), (Failure{kInvalid, "INVALID_ROBOT_NAME", "cell.robots[1].name"}));
  cell = FacingArms("bad");
  cell.mutable_robots(1)->clear_base_pose();  // on top of the left arm
  EXPECT_EQ(create(cell), (Failure{kInvalid, "START_IN_COLLISION", "cell.robots[0]"}));
  cell = FacingArms("bad");
  *cell.mutable_robots(0)->mutable_start() = State({{"joint_2", 3.0}});
  EXPECT_EQ(create(cell), (Failure{kInvalid, "OUTSIDE_JOINT_LIMITS", "cell.robots[0].start"}));
  *cell.mutable_robots(0)->mutable_start() = State({{"elbow", 0.0}});
  EXPECT_EQ(create(cell),
            (Failure{kInvalid, "UNKNOWN_JOINT", "cell.robots[0].start.joint_names[0]"}));
  cell = FacingArms("bad");
  cell.mutable_robots(0)->mutable_base_pose()->mutable_position_m()->set_z(INFINITY);
  EXPECT_EQ(create(cell),
            (Failure{kInvalid, "NON_FINITE_VALUE", "cell.robots[0].base_pose.position_m.z"}));
  cell = FacingArms("bad");
  cell.mutable_objects(0)->clear_box();
  EXPECT_EQ(create(cell), (Failure{kInvalid, "MISSING_SHAPE", "cell.objects[0]"}));
  cell = FacingArms(std::string(300, 'c'));
  EXPECT_EQ(create(cell), (Failure{kInvalid, "ID_TOO_LONG", "cell.cell_id"}));
  auto listed = client_->ListCells();
  ASSERT_TRUE(listed.ok());
  EXPECT_TRUE(listed->empty());
}

// `trajopt cell plan` over the server and in-process: the same tasks, the
// same successes and the same timed trajectories.
TEST_F(CellServiceTest, CliPlansACellFileOverTheServerAndInProcessAlike) {
  TRAJOPT_REQUIRE_SHARED(cell, "benchmarks/cells_panda/pair/cell0001/cell.yaml");
  const std::string cli = BinDir() + "/trajopt";
  std::vector<nlohmann::json> runs;
  for (const std::string& where : {" --server " + server_->address(), std::string()}) {
    auto [code, output] = RunCommand(cli + where + " cell plan " + cell + " --json");
    EXPECT_EQ(code, 0) << output;
    runs.push_back(nlohmann::json::parse(output, nullptr, false));
    ASSERT_FALSE(runs.back().is_discarded()) << output;
  }
  const auto& remote = runs[0]["tasks"];
  const auto& local = runs[1]["tasks"];
  ASSERT_EQ(remote.size(), 6u);
  ASSERT_EQ(local.size(), remote.size());
  for (size_t i = 0; i < remote.size(); ++i) {
    for (const char* key : {"robot", "group", "success", "collision_free", "time_s", "joint_names",
                            "time_from_start_s", "trajectory", "start_time_s"}) {
      EXPECT_TRUE(remote[i].contains(key)) << key;
    }
    EXPECT_TRUE(remote[i]["success"].get<bool>()) << i;
    EXPECT_EQ(remote[i]["robot"], local[i]["robot"]);
    EXPECT_EQ(remote[i]["success"], local[i]["success"]);
    EXPECT_EQ(remote[i]["trajectory"], local[i]["trajectory"]) << i;
    EXPECT_EQ(remote[i]["time_from_start_s"].size(), local[i]["time_from_start_s"].size());
  }
  // The run's cell is gone from the server afterwards.
  auto listed = client_->ListCells();
  ASSERT_TRUE(listed.ok()) << listed.status();
  EXPECT_TRUE(listed->empty());
}

}  // namespace
}  // namespace trajopt::testing
