// FK of every Panda link, and FK plus a point Jacobian on every link, for a
// fixed set of random configurations. The Panda comes from ../shared
// ($TRAJOPT_SHARED_DIR); without it those benchmarks report an error and only
// the demo arm runs. Run from a Release build.

#include <cstdlib>
#include <filesystem>
#include <random>
#include <string>

#include <benchmark/benchmark.h>

#include "engine/kinematics/kinematics_state.h"
#include "engine/kinematics/robot_model.h"

namespace trajopt::kinematics {
namespace {

std::shared_ptr<const RobotModel> LoadBenchRobot(const std::string& urdf) {
  auto source = RobotSourceFromFiles(urdf, "");
  if (!source.ok()) return nullptr;
  auto model = RobotModel::Load(*source);
  return model.ok() ? *model : nullptr;
}

// CMake compiles this file by its absolute path, so __FILE__ locates the
// checkout without a compile definition.
const std::filesystem::path kSourceDir =
    std::filesystem::path(__FILE__).parent_path().parent_path();

std::string PandaUrdf() {
  const char* env = std::getenv("TRAJOPT_SHARED_DIR");
  const std::filesystem::path shared = env != nullptr ? env : kSourceDir / ".." / "shared";
  return (shared / "robots/panda/panda.urdf").string();
}

std::vector<Eigen::VectorXd> Configurations(const RobotModel& model) {
  std::mt19937 rng(42);
  std::vector<Eigen::VectorXd> qs(64, Eigen::VectorXd(model.num_dofs()));
  for (auto& q : qs) {
    for (int d = 0; d < model.num_dofs(); ++d) {
      q(d) = std::uniform_real_distribution<double>(model.lower_limits()(d),
                                                    model.upper_limits()(d))(rng);
    }
  }
  return qs;
}

void RunFk(benchmark::State& bench, const std::string& urdf) {
  auto model = LoadBenchRobot(urdf);
  if (model == nullptr) return bench.SkipWithError(("cannot load " + urdf).c_str());
  const auto qs = Configurations(*model);
  KinematicsState state(*model);
  size_t i = 0;
  for (auto _ : bench) {
    ForwardKinematics(*model, qs[i++ % qs.size()], &state);
    benchmark::DoNotOptimize(state.X_WL(static_cast<int>(model->links().size()) - 1));
  }
  bench.counters["links"] = static_cast<double>(model->links().size());
}

void RunFkAndJacobians(benchmark::State& bench, const std::string& urdf) {
  auto model = LoadBenchRobot(urdf);
  if (model == nullptr) return bench.SkipWithError(("cannot load " + urdf).c_str());
  const auto qs = Configurations(*model);
  KinematicsState state(*model);
  Eigen::MatrixXd J(3, model->num_dofs());
  const Eigen::Vector3d p_LP(0.02, 0.01, 0.05);
  const int links = static_cast<int>(model->links().size());
  size_t i = 0;
  for (auto _ : bench) {
    ForwardKinematics(*model, qs[i++ % qs.size()], &state);
    for (int link = 0; link < links; ++link) {
      PointJacobian(*model, state, link, state.X_WL(link) * p_LP, J);
      benchmark::DoNotOptimize(J.data());
      benchmark::ClobberMemory();
    }
  }
  bench.counters["links"] = links;
}

void BM_PandaForwardKinematicsAllLinks(benchmark::State& s) { RunFk(s, PandaUrdf()); }
void BM_PandaForwardKinematicsAndPointJacobiansAllLinks(benchmark::State& s) {
  RunFkAndJacobians(s, PandaUrdf());
}
void BM_DemoArmForwardKinematicsAllLinks(benchmark::State& s) {
  RunFk(s, (kSourceDir / "models/demo_arm/demo_arm.urdf").string());
}

BENCHMARK(BM_PandaForwardKinematicsAllLinks);
BENCHMARK(BM_PandaForwardKinematicsAndPointJacobiansAllLinks);
BENCHMARK(BM_DemoArmForwardKinematicsAllLinks);

}  // namespace
}  // namespace trajopt::kinematics

BENCHMARK_MAIN();
