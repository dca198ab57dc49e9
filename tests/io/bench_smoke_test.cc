// Runs the real bin/trajopt-bench on two MotionBenchMaker problems and checks
// the results file: structure, and values that make sense together.

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <set>
#include <string>

#include <unistd.h>

#include <fmt/format.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "tests/support/shared_data.h"

namespace trajopt::io {
namespace {

using nlohmann::json;

// Runs the real bin/trajopt-bench on box_panda problems; skips without
// ../shared or outside ctest.
class TrajOptBench : public ::testing::Test {
 protected:
  void SetUp() override {
    TRAJOPT_REQUIRE_SHARED(shared_problems, "benchmarks/mbm_panda/box_panda");
    TRAJOPT_REQUIRE_SHARED(shared_robot, "robots/panda");
    const char* bin_dir = std::getenv("TRAJOPT_BIN_DIR");
    if (bin_dir == nullptr) GTEST_SKIP() << "TRAJOPT_BIN_DIR is not set (run through ctest)";
    bench = std::string(bin_dir) + "/trajopt-bench";
    if (!std::filesystem::exists(bench)) GTEST_SKIP() << bench << " is not built";
    problems = shared_problems;
    robot = shared_robot;
  }

  std::string problems, robot, bench;
};

TEST_F(TrajOptBench, PlansTwoProblemsAndWritesPerProblemAndSummaryRows) {
  const std::string out = (std::filesystem::temp_directory_path() /
                           fmt::format("trajopt_bench_smoke_{}.json", getpid()))
                              .string();
  const std::string command = fmt::format(
      "'{}' --robot '{}/panda.urdf' --srdf '{}/panda.srdf' --group panda_arm --problems '{}' "
      "--planner trajopt --limit 2 --out '{}' 2>/dev/null",
      bench, robot, robot, problems, out);
  ASSERT_EQ(std::system(command.c_str()), 0) << command;

  std::ifstream in(out);
  const json results = json::parse(in, nullptr, /*allow_exceptions=*/false);
  std::filesystem::remove(out);
  ASSERT_FALSE(results.is_discarded()) << "the output is not JSON";

  EXPECT_TRUE(results["machine"]["cpu_model"].is_string());
  EXPECT_GE(results["machine"]["cores"].get<int>(), 1);
  EXPECT_TRUE(results["commit"].is_string());

  ASSERT_EQ(results["problems"].size(), 2u);
  std::set<std::string> ids;
  for (const json& p : results["problems"]) {
    EXPECT_EQ(p["scene"], "box_panda");
    EXPECT_EQ(p["planner"], "trajopt");
    EXPECT_FALSE(p.contains("error")) << p.dump();
    ids.insert(p["problem"].get<std::string>());
    const double time = p["time_s"].get<double>();
    EXPECT_GT(time, 0);
    EXPECT_LT(time, 60);
    EXPECT_GE(p["iterations"].get<int>(), 0);
    EXPECT_FALSE(p["termination"].get<std::string>().empty());
    // A success is collision-free; any path from start to a distinct goal
    // has positive length.
    if (p["success"].get<bool>()) {
      EXPECT_TRUE(p["collision_free"].get<bool>());
    }
    EXPECT_GT(p["path_length_rad"].get<double>(), 0);
  }
  EXPECT_EQ(ids, (std::set<std::string>{"0001", "0002"}));

  // One row for the scene and one for "all", with identical figures.
  ASSERT_EQ(results["summary"].size(), 2u);
  const json& scene = results["summary"][0];
  const json& all = results["summary"][1];
  EXPECT_EQ(scene["scene"], "box_panda");
  EXPECT_EQ(all["scene"], "all");
  for (const char* key : {"count", "success_rate", "median_time_s", "mean_time_s", "p95_time_s",
                          "mean_path_length_rad", "mean_normalized_length"}) {
    EXPECT_EQ(scene[key], all[key]) << key;
  }
  EXPECT_EQ(scene["count"].get<int>(), 2);
  const double rate = scene["success_rate"].get<double>();
  EXPECT_GE(rate, 0);
  EXPECT_LE(rate, 1);
  EXPECT_LE(scene["median_time_s"].get<double>(), scene["p95_time_s"].get<double>());
  // One planner: every success is the shortest for its problem.
  if (rate > 0) {
    EXPECT_DOUBLE_EQ(scene["mean_normalized_length"].get<double>(), 1.0);
  }
}

TEST_F(TrajOptBench, ReportsAnUnreadableProblemAndGoesOn) {
  // A folder with one good problem and one broken scene.
  const std::filesystem::path dir = std::filesystem::temp_directory_path() /
                                    fmt::format("trajopt_bench_bad_{}", getpid()) / "mixed";
  std::filesystem::create_directories(dir);
  std::filesystem::copy_file(problems + "/scene0001.yaml", dir / "scene0001.yaml");
  std::filesystem::copy_file(problems + "/request0001.yaml", dir / "request0001.yaml");
  std::ofstream(dir / "scene0002.yaml") << "world: {collision_objects: [{id: x, primitives: [";
  std::filesystem::copy_file(problems + "/request0002.yaml", dir / "request0002.yaml");
  const std::string out = (dir / "results.json").string();
  const std::string command = fmt::format(
      "'{}' --robot '{}/panda.urdf' --srdf '{}/panda.srdf' --problems '{}' --planner trajopt "
      "--out '{}' 2>/dev/null",
      bench, robot, robot, dir.string(), out);
  const int status = std::system(command.c_str());
  std::ifstream in(out);
  const json results = json::parse(in, nullptr, false);
  std::filesystem::remove_all(dir.parent_path());
  ASSERT_EQ(status, 0) << command;
  ASSERT_FALSE(results.is_discarded());
  ASSERT_EQ(results["problems"].size(), 2u);
  const json& bad = results["problems"][1];
  EXPECT_EQ(bad["problem"], "0002");
  EXPECT_FALSE(bad["success"].get<bool>());
  EXPECT_NE(bad["error"].get<std::string>().find("scene0002.yaml"), std::string::npos)
      << bad.dump();
  EXPECT_EQ(results["summary"][0]["count"].get<int>(), 2);
  EXPECT_FALSE(results["problems"][0].contains("error"));
}

}  // namespace
}  // namespace trajopt::io
