// Collision checking micro-benchmarks: every Panda link against the
// bookshelf_tall obstacles (MotionBenchMaker problem 0001, 15 objects), per
// time step, with the btDbvt broadphase. States are spaced along the straight
// line from the problem's start to its goal, which sweeps the arm through
// the shelf. Needs ../shared (or $TRAJOPT_SHARED_DIR), except BM_Build*.
//
// Counters: narrowphase = convex pair computations per query, contacts =
// pairs reported per query (d_check = 0.06 m: d_safe 0.01 + 0.05).

#include <cstdio>
#include <memory>
#include <vector>

#include <benchmark/benchmark.h>

#include "engine/collision/robot_checker.h"
#include "engine/collision/validator.h"
#include "engine/kinematics/kinematics_state.h"
#include "tests/collision/mbm_scene.h"
#include "tests/collision/terrain.h"
#include "tests/support/shared_data.h"

namespace trajopt::collision {
namespace {

constexpr int kSteps = 30;
constexpr double kCheckDistance = 0.06;

struct Fixture {
  std::shared_ptr<const kinematics::RobotModel> model;
  std::shared_ptr<const RobotCollisionModel> robot;
  Scene scene;
  CollisionWorld world;
  std::vector<int> active_links;
  std::vector<Eigen::VectorXd> path;  // kSteps waypoints, start to goal
  std::vector<kinematics::KinematicsState> states;
};

// Loaded once; nullptr (and a message) when ../shared is absent.
const Fixture* GetFixture() {
  static const Fixture* fixture = []() -> const Fixture* {
    const auto shared = trajopt::testing::SharedDir();
    if (!shared) return nullptr;
    const std::string problem = *shared + "/benchmarks/mbm_panda/bookshelf_tall_panda/";
    auto model = trajopt::testing::LoadPanda(*shared);
    auto scene = trajopt::testing::ReadMbmScene(problem + "scene0001.yaml");
    if (!model.ok() || !scene.ok()) return nullptr;
    auto start = trajopt::testing::ReadMbmStart(**model, problem + "request0001.yaml");
    auto goal = trajopt::testing::ReadMbmGoal(**model, problem + "request0001.yaml");
    auto robot = RobotCollisionModel::Build(*model);
    auto world = CollisionWorld::FromScene(*scene);
    if (!start.ok() || !goal.ok() || !robot.ok() || !world.ok()) return nullptr;
    auto* f = new Fixture{*model, *robot, *scene, std::move(*world), {}, {}, {}};
    f->active_links = LinksMovedBy(*f->model, f->model->FindGroup("panda_arm")->dofs);
    for (int t = 0; t < kSteps; ++t) {
      f->path.push_back(*start + (*goal - *start) * (static_cast<double>(t) / (kSteps - 1)));
      f->states.emplace_back(*f->model);
      kinematics::ForwardKinematics(*f->model, f->path.back(), &f->states.back());
    }
    return f;
  }();
  return fixture;
}

#define FIXTURE_OR_SKIP(f)                                                   \
  const Fixture* f = GetFixture();                                           \
  if (f == nullptr) {                                                        \
    state.SkipWithError("../shared (Panda, mbm bookshelf_tall) is missing"); \
    return;                                                                  \
  }

void Report(benchmark::State& state, const RobotCollisionChecker& checker, double contacts) {
  const double queries = static_cast<double>(checker.stats().queries);
  state.counters["narrowphase"] = static_cast<double>(checker.stats().narrowphase_calls) / queries;
  state.counters["contacts"] = contacts / queries;
}

void BM_DiscreteContacts(benchmark::State& state) {
  FIXTURE_OR_SKIP(f);
  const bool self = state.range(0) != 0;
  RobotCollisionChecker checker(f->robot, &f->world);
  checker.SetActiveLinks(f->active_links);
  std::vector<Contact> contacts;
  double reported = 0;
  int t = 0;
  for (auto _ : state) {
    checker.DiscreteContacts(f->states[t], {.check_distance_m = kCheckDistance, .self = self},
                             &contacts);
    reported += static_cast<double>(contacts.size());
    t = (t + 1) % kSteps;
  }
  Report(state, checker, reported);
}
BENCHMARK(BM_DiscreteContacts)->ArgName("self")->Arg(0)->Arg(1)->Unit(benchmark::kMicrosecond);

void BM_SweptContacts(benchmark::State& state) {
  FIXTURE_OR_SKIP(f);
  const bool self = state.range(0) != 0;
  RobotCollisionChecker checker(f->robot, &f->world);
  checker.SetActiveLinks(f->active_links);
  std::vector<SweptContact> contacts;
  double reported = 0;
  int t = 0;
  for (auto _ : state) {
    checker.SweptContacts(f->states[t], f->states[t + 1],
                          {.check_distance_m = kCheckDistance, .self = self}, &contacts);
    reported += static_cast<double>(contacts.size());
    t = (t + 1) % (kSteps - 1);
  }
  Report(state, checker, reported);
}
BENCHMARK(BM_SweptContacts)->ArgName("self")->Arg(0)->Arg(1)->Unit(benchmark::kMicrosecond);

void BM_InCollision(benchmark::State& state) {
  FIXTURE_OR_SKIP(f);
  RobotCollisionChecker checker(f->robot, &f->world);
  checker.SetActiveLinks(f->active_links);
  int t = 0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(checker.InCollision(f->states[t]));
    t = (t + 1) % kSteps;
  }
  Report(state, checker, 0);
}
BENCHMARK(BM_InCollision)->Unit(benchmark::kMicrosecond);

// The validator on the straight-line path: dense FCL checks (0.005 rad) until
// the first contact, on the original meshes (the scene's FCL world built once).
void BM_ValidateStraightLine(benchmark::State& state) {
  FIXTURE_OR_SKIP(f);
  auto robot = ValidatorRobot::Build(f->model);
  auto scene = ValidatorScene::Build(f->scene);
  if (!robot.ok() || !scene.ok()) {
    state.SkipWithError("validator robot or scene failed to build");
    return;
  }
  double states_checked = 0;
  for (auto _ : state) {
    auto verdict = ValidateTrajectory(**robot, **scene, f->path);
    states_checked += verdict.ok() ? verdict->states_checked : 0;
  }
  state.counters["states"] = states_checked / static_cast<double>(state.iterations());
  state.counters["us_per_state"] = benchmark::Counter(
      states_checked * 1e-6, benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
}
BENCHMARK(BM_ValidateStraightLine)->Unit(benchmark::kMillisecond);

// Building the worlds of a scene: the optimizer's (a convex piece per
// triangle or primitive) and the validator's (FCL BVHs and primitives).
template <typename Build>
void BuildScene(benchmark::State& state, const Scene& scene, Build build) {
  for (auto _ : state) {
    auto built = build(scene);
    if (!built.ok()) state.SkipWithError("build failed");
    benchmark::DoNotOptimize(built);
  }
}
auto BuildWorld = [](const Scene& s) { return CollisionWorld::FromScene(s); };
auto BuildValidatorScene = [](const Scene& s) { return ValidatorScene::Build(s); };

// One mesh obstacle of 2 n^2 triangles (tests/collision/terrain.h).
Scene TerrainScene(benchmark::State& state) {
  Scene scene;
  scene.objects.push_back(testing::Terrain(static_cast<int>(state.range(0))));
  state.counters["triangles"] = 2.0 * state.range(0) * state.range(0);
  return scene;
}
void BM_BuildMeshWorld(benchmark::State& state) {
  BuildScene(state, TerrainScene(state), BuildWorld);
}
void BM_BuildMeshValidatorScene(benchmark::State& state) {
  BuildScene(state, TerrainScene(state), BuildValidatorScene);
}
BENCHMARK(BM_BuildMeshWorld)->ArgName("n")->Arg(50)->Arg(150)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_BuildMeshValidatorScene)
    ->ArgName("n")
    ->Arg(50)
    ->Arg(150)
    ->Unit(benchmark::kMillisecond);

// n^2 box obstacles (tests/collision/terrain.h).
Scene VoxelScene(benchmark::State& state) {
  state.counters["objects"] = static_cast<double>(state.range(0) * state.range(0));
  return testing::VoxelGrid(static_cast<int>(state.range(0)));
}
void BM_BuildVoxelWorld(benchmark::State& state) {
  BuildScene(state, VoxelScene(state), BuildWorld);
}
void BM_BuildVoxelValidatorScene(benchmark::State& state) {
  BuildScene(state, VoxelScene(state), BuildValidatorScene);
}
BENCHMARK(BM_BuildVoxelWorld)->ArgName("n")->Arg(100)->Arg(300)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_BuildVoxelValidatorScene)
    ->ArgName("n")
    ->Arg(100)
    ->Arg(300)
    ->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace trajopt::collision

BENCHMARK_MAIN();
