// Convex decomposition (engine/collision/convex_decomposition.h) of the test
// shelf and of every STL or OBJ mesh of the Panda, the PR2 and Atlas in ../shared
// ($TRAJOPT_SHARED_DIR) that the default rule finds far from convex. Each
// iteration moves one vertex by a few nanometres, so that it misses the
// content cache and measures HACD; *_Cached measures a cache hit. The
// counters give the pieces and the mesh's volume over its hull's. Run from a
// Release build.

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <memory>
#include <string>

#include <benchmark/benchmark.h>

#include "engine/collision/convex_decomposition.h"
#include "engine/kinematics/mesh_loader.h"
#include "tests/collision/shelf_mesh.h"

namespace trajopt::collision {
namespace {

void Decompose(benchmark::State& state, const Mesh& mesh, bool cached) {
  auto triangles = std::make_shared<TriangleMesh>(*mesh.triangles);
  Mesh moved = mesh;
  moved.triangles = triangles;
  size_t pieces = 0;
  static long step = 0;  // across repetitions too: each iteration is new bytes
  for (auto _ : state) {
    if (!cached) triangles->vertices[0].x() = mesh.triangles->vertices[0].x() + 1e-9 * ++step;
    auto d = DecomposeMesh(moved, DecompositionOptions{}, mesh.source);
    if (!d.ok()) {
      state.SkipWithError(d.status().ToString().c_str());
      return;
    }
    pieces = (*d)->pieces.size();
  }
  state.counters["pieces"] = static_cast<double>(pieces);
  state.counters["triangles"] = static_cast<double>(mesh.triangles->triangles.size());
  state.counters["volume_over_hull"] =
      ClosedMeshVolume(*mesh.triangles).value_or(0) / HullVolume(*mesh.hull);
}

void RegisterRobotMeshes(const std::filesystem::path& dir) {
  if (!std::filesystem::exists(dir)) return;
  for (const auto& entry : std::filesystem::recursive_directory_iterator(dir)) {
    const std::string ext = entry.path().extension().string();
    if (ext != ".stl" && ext != ".STL" && ext != ".obj") continue;
    std::ifstream in(entry.path(), std::ios::binary);
    const std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    auto mesh = kinematics::LoadMesh(bytes, entry.path().string(), Eigen::Vector3d::Ones(), 0);
    if (!mesh.ok() || !IsFarFromConvex(*mesh)) continue;
    const std::string name =
        "BM_Decompose/" + std::filesystem::relative(entry.path(), dir.parent_path()).string();
    benchmark::RegisterBenchmark(name.c_str(), [m = *mesh](benchmark::State& state) {
      Decompose(state, m, /*cached=*/false);
    })->Unit(benchmark::kMillisecond);
  }
}

}  // namespace
}  // namespace trajopt::collision

int main(int argc, char** argv) {
  using trajopt::collision::Decompose;
  const trajopt::Mesh shelf = trajopt::testing::ShelfMesh({});
  benchmark::RegisterBenchmark("BM_DecomposeShelf", [&](benchmark::State& state) {
    Decompose(state, shelf, false);
  })->Unit(benchmark::kMillisecond);
  benchmark::RegisterBenchmark("BM_DecomposeShelf_Cached",
                               [&](benchmark::State& state) { Decompose(state, shelf, true); });
  const char* env = std::getenv("TRAJOPT_SHARED_DIR");
  const std::filesystem::path shared =
      env != nullptr ? env : std::filesystem::path(__FILE__).parent_path() / "../../shared";
  for (const char* robot : {"robots/panda", "robots/pr2", "robots/atlas_v3"}) {
    trajopt::collision::RegisterRobotMeshes(shared / robot);
  }
  benchmark::Initialize(&argc, argv);
  benchmark::RunSpecifiedBenchmarks();
  return 0;
}
