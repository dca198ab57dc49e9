// Planning in a multi-robot cell: two Pandas across a table from
// ../shared, with tasks that cross each other's motion in time.
#include "engine/planning/cell.h"

#include <gtest/gtest.h>

#include "engine/io/cell_file.h"
#include "engine/io/cell_loader.h"
#include "tests/support/shared_data.h"

namespace trajopt::planning {
namespace {

std::shared_ptr<const collision::RobotGeometry> LoadPanda(const std::string& dir) {
  auto source = kinematics::RobotSourceFromFiles(dir + "/panda.urdf", dir + "/panda.srdf");
  EXPECT_TRUE(source.ok()) << source.status();
  if (!source.ok()) return nullptr;
  auto model = kinematics::RobotModel::Load(*source);
  EXPECT_TRUE(model.ok()) << model.status();
  if (!model.ok()) return nullptr;
  auto geometry = collision::RobotGeometry::Build(*model);
  EXPECT_TRUE(geometry.ok()) << geometry.status();
  return geometry.ok() ? *geometry : nullptr;
}

Eigen::VectorXd Arm(std::initializer_list<double> values) {
  Eigen::VectorXd q(static_cast<int>(values.size()));
  int i = 0;
  for (double v : values) q(i++) = v;
  return q;
}

// Two Pandas 1.4 m apart facing each other; `reach` puts a hand over the
// middle, where the other's hand would be too.
struct FacingPair {
  std::shared_ptr<const Cell> cell;
  Eigen::VectorXd reach, ready;
};

FacingPair MakeFacingPair(const std::shared_ptr<const collision::RobotGeometry>& panda) {
  const Eigen::VectorXd ready = Arm({0, -0.785, 0, -2.356, 0, 1.571, 0.785});
  Eigen::VectorXd start = panda->model->default_configuration();
  start.head(7) = ready;
  Eigen::Isometry3d left = Eigen::Isometry3d::Identity(), right = Eigen::Isometry3d::Identity();
  left.translation() = Eigen::Vector3d(-0.7, 0, 0);
  right.translation() = Eigen::Vector3d(0.7, 0, 0);
  right.linear() = Eigen::AngleAxisd(M_PI, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  auto cell = Cell::Create({{"left", panda, left, start}, {"right", panda, right, start}}, {});
  EXPECT_TRUE(cell.ok()) << cell.status();
  const Eigen::VectorXd reach = Arm({0, 0.9, 0, -0.8, 0, 1.8, 0.785});
  return {cell.ok() ? *cell : nullptr, reach, ready};
}

CellTask Task(const std::string& robot, const Eigen::VectorXd& goal, double start_time_s) {
  CellTask task;
  task.robot = robot;
  task.request.group = "panda_arm";
  task.request.goal = JointGoal{goal};
  task.start_time_s = start_time_s;
  return task;
}

// The left arm reaches over the middle and back; the right arm, asked to
// reach there at the same time, must wait until the left one has left.
TEST(CellTest, SecondRobotWaitsForTheFirst) {
  TRAJOPT_REQUIRE_SHARED(dir, "robots/panda");
  const auto panda = LoadPanda(dir);
  ASSERT_NE(panda, nullptr);
  FacingPair pair = MakeFacingPair(panda);
  ASSERT_NE(pair.cell, nullptr);

  std::shared_ptr<const Cell> cell = pair.cell;
  double left_done = 0;
  for (const auto& [goal, start_time] : {std::pair{pair.reach, 0.0}, std::pair{pair.ready, 3.0}}) {
    auto planned = PlanCellTask(*cell, Task("left", goal, start_time));
    ASSERT_TRUE(planned.ok()) << planned.status();
    ASSERT_TRUE(planned->plan.success) << planned->plan.message;
    ASSERT_TRUE(planned->motion.has_value());
    ASSERT_TRUE(cell->CheckCommit(0, *planned->motion).ok());
    left_done = planned->motion->end_s();
    cell = cell->WithMotion(0, *planned->motion);
  }

  auto right = PlanCellTask(*cell, Task("right", pair.reach, 0.0));
  ASSERT_TRUE(right.ok()) << right.status();
  ASSERT_TRUE(right->plan.success) << right->plan.message;
  ASSERT_TRUE(right->motion.has_value());
  // It arrives only once the left arm is back, and nothing touches.
  EXPECT_GT(right->motion->end_s(), 3.0);
  EXPECT_TRUE(cell->CheckCommit(1, *right->motion).ok());
  const auto both = cell->WithMotion(1, *right->motion);
  for (int r = 0; r < 2; ++r) {
    auto v = both->ValidateTimeline(r, both->timeline(r), 0.0);
    ASSERT_TRUE(v.ok()) << v.status();
    EXPECT_TRUE(v->collision_free) << r;
  }
  EXPECT_GT(left_done, 3.0);

  // Had it gone straight there at once, it would have met the left arm.
  auto line = JointTimeline::Create({0.0, 2.0},
                                    {cell->timeline(1).At(0), right->motion->positions().back()});
  ASSERT_TRUE(line.ok());
  EXPECT_EQ(ReasonOf(cell->CheckCommit(1, *line)), "COLLISION");
}

TEST(CellTest, CommitOfACrossingStraightLineIsRefused) {
  TRAJOPT_REQUIRE_SHARED(dir, "robots/panda");
  const auto panda = LoadPanda(dir);
  ASSERT_NE(panda, nullptr);
  FacingPair pair = MakeFacingPair(panda);
  ASSERT_NE(pair.cell, nullptr);
  // Both arms reach for the middle along straight lines at the same time.
  Eigen::VectorXd start = pair.cell->timeline(0).At(0);
  Eigen::VectorXd goal = start;
  goal.head(7) = pair.reach;
  auto line = JointTimeline::Create({0.0, 2.0}, {start, goal});
  ASSERT_TRUE(line.ok());
  ASSERT_TRUE(pair.cell->CheckCommit(0, *line).ok());
  const auto committed = pair.cell->WithMotion(0, *line);
  const Status refused = committed->CheckCommit(1, *line);
  EXPECT_EQ(refused.code(), absl::StatusCode::kFailedPrecondition) << refused;
  EXPECT_EQ(ReasonOf(refused), "COLLISION");
  // The same line after the left arm went back home is clear of it.
  auto back = JointTimeline::Create({2.0, 4.0}, {goal, start});
  ASSERT_TRUE(back.ok());
  ASSERT_TRUE(committed->CheckCommit(0, *back).ok());
  const auto returned = committed->WithMotion(0, *back);
  auto later = JointTimeline::Create({4.5, 6.5}, {start, goal});
  ASSERT_TRUE(later.ok());
  EXPECT_TRUE(returned->CheckCommit(1, *later).ok());
}

TEST(CellTest, CommitChecksStartLimitsAndVelocity) {
  TRAJOPT_REQUIRE_SHARED(dir, "robots/panda");
  const auto panda = LoadPanda(dir);
  ASSERT_NE(panda, nullptr);
  FacingPair pair = MakeFacingPair(panda);
  ASSERT_NE(pair.cell, nullptr);
  const Eigen::VectorXd start = pair.cell->timeline(0).At(0);
  Eigen::VectorXd elsewhere = start;
  elsewhere(0) += 0.5;
  auto jump = JointTimeline::Create({0.0, 1.0}, {elsewhere, start});
  EXPECT_EQ(ReasonOf(pair.cell->CheckCommit(0, *jump)), "START_MISMATCH");
  auto fast = JointTimeline::Create({0.0, 0.01}, {start, elsewhere});
  EXPECT_EQ(ReasonOf(pair.cell->CheckCommit(0, *fast)), "VELOCITY_LIMIT_EXCEEDED");
  Eigen::VectorXd outside = start;
  outside(0) = 5.0;
  auto far = JointTimeline::Create({0.0, 10.0}, {start, outside});
  EXPECT_EQ(ReasonOf(pair.cell->CheckCommit(0, *far)), "OUTSIDE_JOINT_LIMITS");
  auto slow = JointTimeline::Create({0.0, 1.0}, {start, elsewhere});
  ASSERT_TRUE(pair.cell->CheckCommit(0, *slow).ok());
  const auto moved = pair.cell->WithMotion(0, *slow);
  auto overlapping = JointTimeline::Create({0.5, 1.5}, {moved->timeline(0).At(0.5), start});
  EXPECT_EQ(ReasonOf(moved->CheckCommit(0, *overlapping)), "MOTION_IN_PROGRESS");
}

// The left arm rests over the middle where the right arm must go, and goes
// home meanwhile: planned as one problem, both move at once and never meet.
TEST(CellTest, CoordinatedPlanMovesTwoArmsAtOnce) {
  TRAJOPT_REQUIRE_SHARED(dir, "robots/panda");
  const auto panda = LoadPanda(dir);
  ASSERT_NE(panda, nullptr);
  FacingPair pair = MakeFacingPair(panda);
  ASSERT_NE(pair.cell, nullptr);
  Eigen::VectorXd reached = pair.cell->timeline(0).At(0);
  reached.head(7) = pair.reach;
  auto there = JointTimeline::Create({0.0, 2.0}, {pair.cell->timeline(0).At(0), reached});
  ASSERT_TRUE(there.ok());
  ASSERT_TRUE(pair.cell->CheckCommit(0, *there).ok());
  const auto cell = pair.cell->WithMotion(0, *there);

  CoordinatedTask task;
  task.members = {{"left", "panda_arm", pair.ready}, {"right", "panda_arm", pair.reach}};
  task.start_time_s = 2.0;
  auto planned = PlanCoordinated(*cell, task);
  ASSERT_TRUE(planned.ok()) << planned.status();
  ASSERT_TRUE(planned->plan.success) << planned->plan.message;
  ASSERT_EQ(planned->motions.size(), 2u);
  EXPECT_EQ(planned->plan.joint_names.front(), "left/panda_joint1");
  EXPECT_TRUE(cell->CheckCommits(planned->motions).ok());
  // Each motion alone, against the other robot where it was, is refused:
  // the right arm's goal is where the left one rested.
  EXPECT_EQ(ReasonOf(cell->CheckCommit(1, planned->motions[1].second)), "COLLISION");
  auto both =
      cell->WithMotion(0, planned->motions[0].second)->WithMotion(1, planned->motions[1].second);
  for (int r = 0; r < 2; ++r) {
    auto v = both->ValidateTimeline(r, both->timeline(r), 0.0);
    ASSERT_TRUE(v.ok()) << v.status();
    EXPECT_TRUE(v->collision_free) << r;
  }
  CoordinatedTask alone = task;
  alone.members.pop_back();
  EXPECT_EQ(ReasonOf(PlanCoordinated(*cell, alone).status()), "TOO_FEW_MEMBERS");
  CoordinatedTask twice = task;
  twice.members[1].robot = "left";
  EXPECT_EQ(ReasonOf(PlanCoordinated(*cell, twice).status()), "DUPLICATE_MEMBER");
}

TEST(CellTest, BadCells) {
  TRAJOPT_REQUIRE_SHARED(dir, "robots/panda");
  const auto panda = LoadPanda(dir);
  ASSERT_NE(panda, nullptr);
  const Eigen::VectorXd q = panda->model->default_configuration();
  EXPECT_EQ(ReasonOf(Cell::Create({}, {}).status()), "EMPTY_CELL");
  EXPECT_EQ(ReasonOf(Cell::Create({{"a/b", panda, Eigen::Isometry3d::Identity(), q}}, {}).status()),
            "INVALID_ROBOT_NAME");
  Eigen::Isometry3d apart = Eigen::Isometry3d::Identity();
  apart.translation().x() = 2;
  EXPECT_EQ(
      ReasonOf(
          Cell::Create({{"a", panda, Eigen::Isometry3d::Identity(), q}, {"a", panda, apart, q}}, {})
              .status()),
      "DUPLICATE_ROBOT_NAME");
  // Two robots on the same spot.
  EXPECT_EQ(ReasonOf(Cell::Create({{"a", panda, Eigen::Isometry3d::Identity(), q},
                                   {"b", panda, Eigen::Isometry3d::Identity(), q}},
                                  {})
                         .status()),
            "START_IN_COLLISION");
}

// A few real dev cells, end to end: every task that succeeds is committed,
// and afterwards no robot touches another anywhere on the timeline.
TEST(CellTest, DevCellsPlanAndStayClear) {
  TRAJOPT_REQUIRE_SHARED(dir, "benchmarks/cells_panda");
  int tasks = 0, successes = 0;
  for (const char* name : {"pair/cell0001", "side/cell0001", "quad/cell0001"}) {
    auto spec = io::LoadCellYaml(dir + "/" + name + "/cell.yaml");
    ASSERT_TRUE(spec.ok()) << spec.status();
    auto cell = io::BuildCell(*spec);
    ASSERT_TRUE(cell.ok()) << cell.status();
    auto results = io::PlanCellTasks(&*cell);
    ASSERT_TRUE(results.ok()) << results.status();
    for (const CellTaskResult& r : *results) {
      ++tasks;
      successes += r.plan.success;
      EXPECT_EQ(r.plan.success, r.motion.has_value());
    }
    for (int r = 0; r < static_cast<int>(cell->cell->robots().size()); ++r) {
      auto v = cell->cell->ValidateTimeline(r, cell->cell->timeline(r), 0.0);
      ASSERT_TRUE(v.ok()) << v.status();
      EXPECT_TRUE(v->collision_free) << name << " robot " << r;
    }
  }
  // The benchmark's figure is over 100 cells; here: most tasks succeed.
  EXPECT_GE(successes, tasks * 3 / 4) << successes << " of " << tasks;
}

}  // namespace
}  // namespace trajopt::planning
