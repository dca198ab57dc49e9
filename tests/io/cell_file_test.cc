#include "engine/io/cell_file.h"

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>

#include <fmt/format.h>
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "tests/support/shared_data.h"

namespace trajopt::io {
namespace {

namespace fs = std::filesystem;
using ::testing::ElementsAre;
using ::testing::HasSubstr;
using ::testing::IsEmpty;
using ::testing::Pair;

// One robot with a task: every error case below edits a copy of it.
constexpr char kCell[] = R"(
robots:
  - name: left
    urdf: robots/panda.urdf
    srdf: robots/panda.srdf
    base_pose: {position: [0, -0.5, 0], orientation: [0, 0, 0, 1]}
    start: {j1: 0.5, j2: -0.25}
tasks:
  - robot: left
    group: arm
    goal: {j1: 0.1, j2: 0.2}
    start_time_s: 0
)";

StatusOr<CellSpec> Parse(std::string_view yaml) {
  return ParseCellYaml(yaml, "/cells/cell0007", "cell.yaml");
}

// Checks `yaml` is rejected as INVALID_ARGUMENT with `reason`, the message
// naming `where` (source and field path).
void ExpectRejected(std::string_view yaml, std::string_view reason, std::string_view where) {
  auto cell = Parse(yaml);
  ASSERT_FALSE(cell.ok()) << yaml;
  EXPECT_EQ(cell.status().code(), absl::StatusCode::kInvalidArgument) << cell.status();
  EXPECT_EQ(ReasonOf(cell.status()), reason) << cell.status();
  EXPECT_THAT(std::string(cell.status().message()), HasSubstr(where));
}

TEST(CellYaml, ReadsRobotsAndTasksInFileOrder) {
  auto cell = Parse(kCell);
  ASSERT_TRUE(cell.ok()) << cell.status();
  EXPECT_EQ(cell->name, "cell0007");
  ASSERT_EQ(cell->robots.size(), 1u);
  const CellRobotSpec& robot = cell->robots[0];
  EXPECT_EQ(robot.name, "left");
  EXPECT_TRUE(robot.X_WB.translation().isApprox(Eigen::Vector3d(0, -0.5, 0)));
  EXPECT_TRUE(robot.X_WB.linear().isIdentity());
  EXPECT_THAT(robot.start, ElementsAre(Pair("j1", 0.5), Pair("j2", -0.25)));
  ASSERT_EQ(cell->tasks.size(), 1u);
  EXPECT_EQ(cell->tasks[0].robot, "left");
  EXPECT_EQ(cell->tasks[0].group, "arm");
  EXPECT_THAT(cell->tasks[0].goal, ElementsAre(Pair("j1", 0.1), Pair("j2", 0.2)));
  EXPECT_EQ(cell->tasks[0].start_time_s, 0.0);
  EXPECT_FALSE(cell->scene.has_value());
  EXPECT_THAT(cell->warnings, IsEmpty());
}

TEST(CellYaml, DefaultsToIdentityPoseNoSrdfNoStartAndNoTasks) {
  auto cell = Parse("robots: [{name: solo, urdf: a.urdf}]");
  ASSERT_TRUE(cell.ok()) << cell.status();
  ASSERT_EQ(cell->robots.size(), 1u);
  EXPECT_TRUE(cell->robots[0].X_WB.isApprox(Eigen::Isometry3d::Identity()));
  EXPECT_EQ(cell->robots[0].srdf_path, "");
  EXPECT_THAT(cell->robots[0].start, IsEmpty());
  EXPECT_THAT(cell->tasks, IsEmpty());
}

TEST(CellYaml, TakesTheGivenNameOverTheFolders) {
  auto cell = Parse("name: demo\nrobots: [{name: solo, urdf: a.urdf}]");
  ASSERT_TRUE(cell.ok()) << cell.status();
  EXPECT_EQ(cell->name, "demo");
}

TEST(CellYaml, NamesTheCellAfterItsFolderEvenWithATrailingSlash) {
  auto cell =
      ParseCellYaml("robots: [{name: solo, urdf: a.urdf}]", "cells/pair/cell0003/", "cell.yaml");
  ASSERT_TRUE(cell.ok()) << cell.status();
  EXPECT_EQ(cell->name, "cell0003");
}

TEST(CellYaml, ResolvesRelativePathsAgainstTheFolderAndKeepsAbsoluteOnes) {
  auto cell = Parse(R"(
robots:
  - {name: a, urdf: ../../robots/panda.urdf, srdf: panda.srdf}
  - {name: b, urdf: /opt/robots/ur5.urdf, srdf: /opt/robots/ur5.srdf}
)");
  ASSERT_TRUE(cell.ok()) << cell.status();
  EXPECT_EQ(cell->robots[0].urdf_path, "/cells/cell0007/../../robots/panda.urdf");
  EXPECT_EQ(cell->robots[0].srdf_path, "/cells/cell0007/panda.srdf");
  EXPECT_EQ(cell->robots[1].urdf_path, "/opt/robots/ur5.urdf");
  EXPECT_EQ(cell->robots[1].srdf_path, "/opt/robots/ur5.srdf");
}

TEST(CellYaml, ReadsBasePoseAsListsOrAsAxisMapsAndNormalisesTheQuaternion) {
  // A quarter turn about z, written unnormalised (norm 2).
  for (std::string_view pose :
       {"{position: [1, 2, 3], orientation: [0, 0, 1.4142135623730951, 1.4142135623730951]}",
        "{position: {x: 1, y: 2, z: 3}, orientation: {x: 0, y: 0, z: 1.4142135623730951, "
        "w: 1.4142135623730951}}",
        "{position: {z: 3, x: 1, y: 2}, orientation: [0, 0, 1.4142135623730951, "
        "1.4142135623730951]}"}) {
    SCOPED_TRACE(pose);
    auto cell = Parse(fmt::format("robots: [{{name: a, urdf: a.urdf, base_pose: {}}}]", pose));
    ASSERT_TRUE(cell.ok()) << cell.status();
    const Eigen::Isometry3d& X_WB = cell->robots[0].X_WB;
    EXPECT_TRUE(X_WB.translation().isApprox(Eigen::Vector3d(1, 2, 3)));
    EXPECT_TRUE((X_WB.linear() * Eigen::Vector3d::UnitX()).isApprox(Eigen::Vector3d::UnitY()));
    EXPECT_NEAR(X_WB.linear().determinant(), 1.0, 1e-12);
    EXPECT_THAT(cell->warnings, IsEmpty());
  }
}

TEST(CellYaml, ReadsAbsentBasePoseKeysAsIdentity) {
  auto cell = Parse("robots: [{name: a, urdf: a.urdf, base_pose: {position: [1, 0, 0]}}]");
  ASSERT_TRUE(cell.ok()) << cell.status();
  EXPECT_TRUE(cell->robots[0].X_WB.translation().isApprox(Eigen::Vector3d(1, 0, 0)));
  EXPECT_TRUE(cell->robots[0].X_WB.linear().isIdentity());
}

TEST(CellYaml, WarnsAboutUnknownKeysWithTheirPathAndStillParses) {
  auto cell = Parse(R"(
robots:
  - name: left
    urdf: a.urdf
    srdf: a.srdf
    colour: red
    base_pose: {position: {x: 0, y: 0, z: 0, w: 1}, frame: world}
tasks:
  - {robot: left, group: arm, goal: {j1: 0}, start_time_s: 0, priority: 3}
comment: made by hand
)");
  ASSERT_TRUE(cell.ok()) << cell.status();
  EXPECT_THAT(cell->warnings,
              ElementsAre("cell.yaml: comment: unknown key, ignored",
                          "cell.yaml: robots[0].colour: unknown key, ignored",
                          "cell.yaml: robots[0].base_pose.frame: unknown key, ignored",
                          "cell.yaml: robots[0].base_pose.position.w: unknown key, ignored",
                          "cell.yaml: tasks[0].priority: unknown key, ignored"));
}

TEST(CellYaml, AllowsTasksOfDifferentRobotsInAnyTimeOrder) {
  auto cell = Parse(R"(
robots:
  - {name: a, urdf: a.urdf, srdf: a.srdf}
  - {name: b, urdf: b.urdf, srdf: b.srdf}
tasks:
  - {robot: a, group: arm, goal: {j: 0}, start_time_s: 5}
  - {robot: b, group: arm, goal: {j: 0}, start_time_s: 1}
  - {robot: a, group: arm, goal: {j: 0}, start_time_s: 6}
  - {robot: b, group: arm, goal: {j: 0}, start_time_s: 2}
)");
  ASSERT_TRUE(cell.ok()) << cell.status();
  ASSERT_EQ(cell->tasks.size(), 4u);
  EXPECT_EQ(cell->tasks[1].robot, "b");
  EXPECT_EQ(cell->tasks[1].start_time_s, 1.0);
}

TEST(CellYaml, RejectsTextThatIsNotAYamlMap) {
  ExpectRejected("robots: [", kCellParseError, "cell.yaml: YAML parse error");
  ExpectRejected("- a\n- b", kCellParseError, "cell.yaml: expected a YAML map at the top");
  ExpectRejected("", kCellParseError, "cell.yaml: expected a YAML map at the top");
}

TEST(CellYaml, RejectsMissingRequiredKeys) {
  ExpectRejected("tasks: []", kCellMissingField, "cell.yaml: robots: missing");
  ExpectRejected("robots: [{urdf: a.urdf}]", kCellMissingField,
                 "cell.yaml: robots[0].name: missing");
  ExpectRejected("robots: [{name: a}]", kCellMissingField, "cell.yaml: robots[0].urdf: missing");
  const std::string robot = "robots: [{name: a, urdf: a.urdf, srdf: a.srdf}]\n";
  ExpectRejected(robot + "tasks: [{group: g, goal: {j: 0}, start_time_s: 0}]", kCellMissingField,
                 "cell.yaml: tasks[0].robot: missing");
  ExpectRejected(robot + "tasks: [{robot: a, goal: {j: 0}, start_time_s: 0}]", kCellMissingField,
                 "cell.yaml: tasks[0].group: missing");
  ExpectRejected(robot + "tasks: [{robot: a, group: g, start_time_s: 0}]", kCellMissingField,
                 "cell.yaml: tasks[0].goal: missing");
  ExpectRejected(robot + "tasks: [{robot: a, group: g, goal: {j: 0}}]", kCellMissingField,
                 "cell.yaml: tasks[0].start_time_s: missing");
  ExpectRejected("robots: [{name: a, urdf: a.urdf, base_pose: {orientation: {x: 0, y: 0, z: 0}}}]",
                 kCellMissingField, "cell.yaml: robots[0].base_pose.orientation.w: missing");
}

TEST(CellYaml, RejectsValuesOfTheWrongKind) {
  ExpectRejected("robots: {name: a}", kCellInvalidField, "cell.yaml: robots: expected a list");
  ExpectRejected("robots: []", kCellInvalidField, "cell.yaml: robots: expected at least one robot");
  ExpectRejected("robots: [{name: a, urdf: a.urdf, start: [1, 2]}]", kCellInvalidField,
                 "cell.yaml: robots[0].start: expected a map");
  ExpectRejected("robots: [{name: a, urdf: a.urdf, start: {j1: high}}]", kCellInvalidField,
                 "cell.yaml: robots[0].start.j1: expected a number");
  ExpectRejected("robots: [{name: a, urdf: ''}]", kCellInvalidField,
                 "cell.yaml: robots[0].urdf: empty");
  ExpectRejected("robots: [{name: a, urdf: a.urdf, base_pose: {position: [1, 2]}}]",
                 kCellInvalidField,
                 "cell.yaml: robots[0].base_pose.position: expected 3 numbers [x, y, z]");
  ExpectRejected("robots: [{name: a, urdf: a.urdf, base_pose: {orientation: 1}}]",
                 kCellInvalidField, "cell.yaml: robots[0].base_pose.orientation: expected a list");
  ExpectRejected("robots: [{name: a, urdf: a.urdf}]\nscene: [scene.yaml]", kCellInvalidField,
                 "cell.yaml: scene: expected a string");
  ExpectRejected("robots: [{name: a, urdf: a.urdf}]\ntasks: {robot: a}", kCellInvalidField,
                 "cell.yaml: tasks: expected a list");
}

TEST(CellYaml, RejectsKeysAndJointsGivenTwice) {
  // yaml-cpp would keep the first value and drop the second silently.
  ExpectRejected("robots: [{name: a, urdf: a.urdf, start: {j1: 0, j1: 1}}]", kCellInvalidField,
                 "cell.yaml: robots[0].start.j1: given twice");
  ExpectRejected("robots: [{name: a, urdf: a.urdf}]\nrobots: [{name: b, urdf: b.urdf}]",
                 kCellInvalidField, "cell.yaml: robots: given twice");
}

TEST(CellYaml, RejectsEmptyDuplicateAndSlashedRobotNames) {
  ExpectRejected("robots: [{name: '', urdf: a.urdf}]", kCellInvalidField,
                 "cell.yaml: robots[0].name: empty");
  ExpectRejected("robots: [{name: a/b, urdf: a.urdf}]", kCellInvalidField,
                 "cell.yaml: robots[0].name: 'a/b' contains '/'");
  ExpectRejected(
      "robots: [{name: a, urdf: a.urdf}, {name: b, urdf: b.urdf},"
      "         {name: a, urdf: c.urdf}]",
      kCellDuplicateRobot, "cell.yaml: robots[2].name: 'a' is also the name of robots[0]");
}

TEST(CellYaml, RejectsAZeroQuaternionInEitherSpelling) {
  ExpectRejected(
      "robots: [{name: a, urdf: a.urdf},"
      "         {name: b, urdf: b.urdf, base_pose: {orientation: [0, 0, 0, 0]}}]",
      kCellInvalidField, "cell.yaml: robots[1].base_pose.orientation: zero quaternion");
  ExpectRejected(
      "robots: [{name: a, urdf: a.urdf, base_pose: {orientation: {x: 0, y: 0, z: 0, w: 0}}}]",
      kCellInvalidField, "cell.yaml: robots[0].base_pose.orientation: zero quaternion");
}

TEST(CellYaml, RejectsNonFiniteNumbersWherever) {
  ExpectRejected("robots: [{name: a, urdf: a.urdf, base_pose: {position: [0, .nan, 0]}}]",
                 kCellInvalidField,
                 "cell.yaml: robots[0].base_pose.position[1]: .nan is not finite");
  ExpectRejected(
      "robots: [{name: a, urdf: a.urdf, base_pose: {orientation: {x: 0, y: 0, z: 0, w: .inf}}}]",
      kCellInvalidField, "cell.yaml: robots[0].base_pose.orientation.w: .inf is not finite");
  ExpectRejected("robots: [{name: a, urdf: a.urdf, start: {j1: -.inf}}]", kCellInvalidField,
                 "cell.yaml: robots[0].start.j1: -.inf is not finite");
  const std::string robot = "robots: [{name: a, urdf: a.urdf, srdf: a.srdf}]\n";
  ExpectRejected(robot + "tasks: [{robot: a, group: g, goal: {j: .NaN}, start_time_s: 0}]",
                 kCellInvalidField, "cell.yaml: tasks[0].goal.j: .NaN is not finite");
  ExpectRejected(robot + "tasks: [{robot: a, group: g, goal: {j: 0}, start_time_s: .inf}]",
                 kCellInvalidField, "cell.yaml: tasks[0].start_time_s: .inf is not finite");
}

TEST(CellYaml, RejectsATaskNamingAnUnknownRobot) {
  ExpectRejected(
      "robots: [{name: a, urdf: a.urdf, srdf: a.srdf}]\n"
      "tasks: [{robot: a, group: g, goal: {j: 0}, start_time_s: 0},"
      "        {robot: c, group: g, goal: {j: 0}, start_time_s: 0}]",
      kCellUnknownRobot, "cell.yaml: tasks[1].robot: no robot named 'c'");
}

TEST(CellYaml, RejectsARobotWithTasksButNoSrdf) {
  ExpectRejected(
      "robots: [{name: a, urdf: a.urdf, srdf: a.srdf}, {name: b, urdf: b.urdf}]\n"
      "tasks: [{robot: a, group: g, goal: {j: 0}, start_time_s: 0},"
      "        {robot: b, group: g, goal: {j: 0}, start_time_s: 0}]",
      kCellMissingSrdf, "cell.yaml: robots[1].srdf: missing, but tasks[1] plans robot 'b'");
}

TEST(CellYaml, RejectsANegativeStartTime) {
  ExpectRejected(
      "robots: [{name: a, urdf: a.urdf, srdf: a.srdf}]\n"
      "tasks: [{robot: a, group: g, goal: {j: 0}, start_time_s: -0.5}]",
      kCellInvalidField, "cell.yaml: tasks[0].start_time_s: -0.5 is negative");
}

TEST(CellYaml, RejectsARobotsTasksNotInStrictlyIncreasingStartTime) {
  const std::string robots =
      "robots: [{name: a, urdf: a.urdf, srdf: a.srdf}, {name: b, urdf: b.urdf, srdf: b.srdf}]\n";
  // Equal times are not increasing: the first task would have no time to run.
  ExpectRejected(robots +
                     "tasks: [{robot: a, group: g, goal: {j: 0}, start_time_s: 1},"
                     "        {robot: b, group: g, goal: {j: 0}, start_time_s: 0},"
                     "        {robot: a, group: g, goal: {j: 0}, start_time_s: 1}]",
                 kCellTaskOrder,
                 "cell.yaml: tasks[2].start_time_s: 1 is not after 1, the start of tasks[0]");
  ExpectRejected(robots +
                     "tasks: [{robot: b, group: g, goal: {j: 0}, start_time_s: 1},"
                     "        {robot: b, group: g, goal: {j: 0}, start_time_s: 3},"
                     "        {robot: b, group: g, goal: {j: 0}, start_time_s: 2}]",
                 kCellTaskOrder,
                 "cell.yaml: tasks[2].start_time_s: 2 is not after 3, the start of tasks[1]");
}

// A scratch folder removed at the end of the test.
class ScratchDir {
 public:
  ScratchDir() {
    std::string pattern = ::testing::TempDir() + "/trajopt-cell-XXXXXX";
    path_ = mkdtemp(pattern.data()) != nullptr ? pattern : "";
  }
  ~ScratchDir() {
    if (!path_.empty()) fs::remove_all(path_);
  }
  const std::string& path() const { return path_; }
  void Write(const std::string& name, std::string_view text) const {
    std::ofstream(fs::path(path_) / name) << text;
  }

 private:
  std::string path_;
};

TEST(CellYaml, LoadsTheSceneRelativeToTheCellFile) {
  ScratchDir dir;
  ASSERT_FALSE(dir.path().empty());
  fs::create_directory(fs::path(dir.path()) / "objects");
  dir.Write("objects/scene.yaml", R"(
world:
  collision_objects:
    - id: table
      primitives: [{type: box, dimensions: [1, 1, 0.1]}]
      primitive_poses: [{position: [0, 0, 0.5], orientation: [0, 0, 0, 1]}]
)");
  dir.Write("cell.yaml", "robots: [{name: a, urdf: a.urdf}]\nscene: objects/scene.yaml\n");
  auto cell = LoadCellYaml(dir.path() + "/cell.yaml");
  ASSERT_TRUE(cell.ok()) << cell.status();
  EXPECT_EQ(cell->name, fs::path(dir.path()).filename().string());
  EXPECT_EQ(cell->robots[0].urdf_path, (fs::path(dir.path()) / "a.urdf").string());
  ASSERT_TRUE(cell->scene.has_value());
  ASSERT_EQ(cell->scene->objects.size(), 1u);
  EXPECT_EQ(cell->scene->objects[0].id, "table");
}

TEST(CellYaml, ReportsSceneErrorsUnderTheSceneKeyWithTheirReason) {
  ScratchDir dir;
  ASSERT_FALSE(dir.path().empty());
  dir.Write("scene.yaml", "world: {collision_objects: [{id: ''}]}\n");
  auto bad = ParseCellYaml("robots: [{name: a, urdf: a.urdf}]\nscene: scene.yaml", dir.path(),
                           "cell.yaml");
  ASSERT_FALSE(bad.ok());
  EXPECT_EQ(bad.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(ReasonOf(bad.status()), "MOVEIT_YAML_INVALID_FIELD");
  EXPECT_THAT(std::string(bad.status().message()), HasSubstr("cell.yaml: scene: scene.yaml: "));

  auto missing = ParseCellYaml("robots: [{name: a, urdf: a.urdf}]\nscene: nowhere.yaml", dir.path(),
                               "cell.yaml");
  ASSERT_FALSE(missing.ok());
  EXPECT_EQ(missing.status().code(), absl::StatusCode::kNotFound);
  EXPECT_EQ(ReasonOf(missing.status()), "FILE_NOT_FOUND");
  EXPECT_THAT(std::string(missing.status().message()), HasSubstr("nowhere.yaml"));
}

TEST(CellYaml, ReportsAMissingCellFileAsNotFound) {
  auto cell = LoadCellYaml("/nonexistent/cell0001/cell.yaml");
  ASSERT_FALSE(cell.ok());
  EXPECT_EQ(cell.status().code(), absl::StatusCode::kNotFound);
  EXPECT_EQ(ReasonOf(cell.status()), "FILE_NOT_FOUND");
}

TEST(CellYaml, ParsesADevCellWithItsRobotsSceneAndTasks) {
  TRAJOPT_REQUIRE_SHARED(path, "benchmarks/cells_panda/pair/cell0001/cell.yaml");
  auto cell = LoadCellYaml(path);
  ASSERT_TRUE(cell.ok()) << cell.status();
  EXPECT_EQ(cell->name, "cell0001");
  EXPECT_THAT(cell->warnings, IsEmpty());
  ASSERT_EQ(cell->robots.size(), 2u);
  EXPECT_EQ(cell->robots[0].name, "left");
  EXPECT_EQ(cell->robots[1].name, "right");
  for (const CellRobotSpec& robot : cell->robots) {
    EXPECT_TRUE(fs::exists(robot.urdf_path)) << robot.urdf_path;
    EXPECT_TRUE(fs::exists(robot.srdf_path)) << robot.srdf_path;
    ASSERT_EQ(robot.start.size(), 7u);
    EXPECT_EQ(robot.start.front().first, "panda_joint1");
    EXPECT_EQ(robot.start.back().first, "panda_joint7");
  }
  EXPECT_EQ(fs::path(cell->robots[0].urdf_path).filename(), "panda.urdf");
  // `right` faces `left`: half a turn about z, across the table.
  const Eigen::Isometry3d& X_WR = cell->robots[1].X_WB;
  EXPECT_TRUE(X_WR.translation().isApprox(Eigen::Vector3d(0.5158, 0, 0)));
  EXPECT_TRUE((X_WR.linear() * Eigen::Vector3d::UnitX()).isApprox(-Eigen::Vector3d::UnitX()));
  EXPECT_DOUBLE_EQ(cell->robots[0].start[0].second, 0.1643);
  ASSERT_TRUE(cell->scene.has_value());
  EXPECT_EQ(cell->scene->objects.size(), 10u);  // table top, four legs, five objects
  ASSERT_EQ(cell->tasks.size(), 6u);
  EXPECT_EQ(cell->tasks[0].robot, "left");
  EXPECT_EQ(cell->tasks[0].group, "panda_arm");
  EXPECT_EQ(cell->tasks[0].goal.size(), 7u);
  EXPECT_DOUBLE_EQ(cell->tasks[0].start_time_s, 0.24);
  EXPECT_EQ(cell->tasks[5].robot, "right");
  EXPECT_DOUBLE_EQ(cell->tasks[5].start_time_s, 11.51);
}

TEST(CellYaml, ParsesEveryDevCellWithoutWarnings) {
  TRAJOPT_REQUIRE_SHARED(root, "benchmarks/cells_panda");
  int count = 0;
  for (const auto& layout : fs::directory_iterator(root)) {
    if (!layout.is_directory()) continue;
    for (const auto& folder : fs::directory_iterator(layout.path())) {
      const fs::path path = folder.path() / "cell.yaml";
      if (!fs::exists(path)) continue;
      SCOPED_TRACE(path.string());
      auto cell = LoadCellYaml(path.string());
      ASSERT_TRUE(cell.ok()) << cell.status();
      EXPECT_THAT(cell->warnings, IsEmpty());
      EXPECT_EQ(cell->name, folder.path().filename().string());
      EXPECT_GE(cell->robots.size(), 2u);
      EXPECT_TRUE(cell->scene.has_value());
      ++count;
    }
  }
  EXPECT_EQ(count, 100);  // README.md: 40 pair, 40 side, 20 quad
}

}  // namespace
}  // namespace trajopt::io
