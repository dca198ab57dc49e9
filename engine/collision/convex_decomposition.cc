#include "engine/collision/convex_decomposition.h"

#include <algorithm>
#include <cmath>
#include <deque>
#include <functional>
#include <future>
#include <mutex>
#include <string>
#include <unordered_map>
#include <utility>

#include <HACD/hacdHACD.h>
#include <fmt/format.h>

#include "engine/common/convex_hull.h"

namespace trajopt::collision {
namespace {

// HACD shifts and scales the mesh into [0, 1000] (its NormalizeData) before
// it measures concavity, so its concavity bound is in those units.
constexpr double kHacdNormalizedSize = 1000;
// The hull size HACD uses while clustering (its own hulls, not the pieces').
constexpr int kHacdVerticesPerHull = 100;
// The cache holds at most this many bytes of keys (mesh contents); the
// oldest entries go first.
constexpr size_t kMaxCacheKeyBytes = size_t{64} << 20;

using Result = StatusOr<std::shared_ptr<const ConvexDecomposition>>;

template <typename T>
void AppendBytes(std::string* key, const T& value) {
  key->append(reinterpret_cast<const char*>(&value), sizeof(value));
}

// The cache key: the options and the mesh's vertex and triangle bytes.
std::string ContentKey(const TriangleMesh& mesh, const DecompositionOptions& o) {
  std::string key;
  key.reserve(40 + mesh.vertices.size() * 24 + mesh.triangles.size() * 12);
  AppendBytes(&key, o.max_concavity_fraction);
  AppendBytes(&key, o.min_pieces);
  AppendBytes(&key, mesh.vertices.size());
  for (const auto& v : mesh.vertices) {
    for (int i = 0; i < 3; ++i) AppendBytes(&key, v(i));
  }
  for (const auto& t : mesh.triangles) AppendBytes(&key, t);
  return key;
}

StatusOr<ConvexDecomposition> RunHacd(const TriangleMesh& mesh, const DecompositionOptions& o,
                                      std::string_view what) {
  // HACD scales its input in place: it gets copies. Triangles of zero area
  // add nothing to a piece and upset its normals.
  std::vector<HACD::Vec3<HACD::Real>> points;
  points.reserve(mesh.vertices.size());
  for (const auto& v : mesh.vertices) points.emplace_back(v.x(), v.y(), v.z());
  std::vector<HACD::Vec3<long>> triangles;
  std::vector<int> source;  // mesh triangle of each HACD triangle
  for (int k = 0; k < static_cast<int>(mesh.triangles.size()); ++k) {
    const auto& t = mesh.triangles[k];
    if (HasZeroArea(mesh, t)) continue;
    triangles.emplace_back(t[0], t[1], t[2]);
    source.push_back(k);
  }
  HACD::HACD hacd;
  hacd.SetPoints(points.data());
  hacd.SetNPoints(points.size());
  hacd.SetTriangles(triangles.data());
  hacd.SetNTriangles(triangles.size());
  hacd.SetCompacityWeight(0.1);  // HACD's defaults in Bullet's own decomposition demo
  hacd.SetVolumeWeight(0.0);
  hacd.SetNClusters(o.min_pieces);
  hacd.SetNVerticesPerCH(kHacdVerticesPerHull);
  hacd.SetConcavity(o.max_concavity_fraction * kHacdNormalizedSize);
  hacd.SetAddExtraDistPoints(true);  // measures concavity inside closed concave shapes
  hacd.SetAddNeighboursDistPoints(false);
  hacd.SetAddFacesPoints(true);
  if (!hacd.Compute() || hacd.GetNClusters() == 0) {
    return InvalidArgument("DECOMPOSITION_FAILED",
                           fmt::format("{}: HACD could not decompose the mesh", what));
  }
  // Each piece: the hull of the vertices of its cluster's triangles.
  const long* partition = hacd.GetPartition();
  std::vector<std::vector<Eigen::Vector3d>> cluster_points(hacd.GetNClusters());
  std::vector<std::vector<char>> used(cluster_points.size(),
                                      std::vector<char>(mesh.vertices.size(), 0));
  for (size_t k = 0; k < triangles.size(); ++k) {
    const long c = partition[k];
    if (c < 0 || c >= static_cast<long>(cluster_points.size())) {
      return InvalidArgument(
          "DECOMPOSITION_FAILED",
          fmt::format("{}: HACD left triangle {} in no cluster", what, source[k]));
    }
    for (int i : mesh.triangles[source[k]]) {
      if (used[c][i] == 0) {
        used[c][i] = 1;
        cluster_points[c].push_back(mesh.vertices[i]);
      }
    }
  }
  ConvexDecomposition decomposition;
  for (size_t c = 0; c < cluster_points.size(); ++c) {
    if (cluster_points[c].empty()) continue;
    TRAJOPT_ASSIGN_OR_RETURN(
        ConvexHull hull,
        ComputeConvexHull(cluster_points[c], 0, fmt::format("{} (convex piece {})", what, c)));
    decomposition.pieces.push_back(std::move(hull));
  }
  return decomposition;
}

// Decompositions by content key. A key being computed holds a future that
// later callers wait on, so one mesh is decomposed once however many threads
// ask; failures are not kept (their message names the first caller's mesh).
class DecompositionCache {
 public:
  Result Get(std::string key, const std::function<Result()>& compute) {
    std::promise<Result> promise;
    std::shared_future<Result> cached;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      auto it = entries_.find(key);
      if (it != entries_.end()) {
        cached = it->second;
      } else {
        bytes_ += key.size();
        order_.push_back(key);
        entries_.emplace(key, promise.get_future().share());
        while (bytes_ > kMaxCacheKeyBytes && order_.size() > 1) EvictOldest();
      }
    }
    if (cached.valid()) return cached.get();
    Result result = compute();
    promise.set_value(result);
    if (!result.ok()) {
      std::lock_guard<std::mutex> lock(mutex_);
      entries_.erase(key);  // its bytes go when its turn in order_ comes
    }
    return result;
  }

 private:
  void EvictOldest() {
    entries_.erase(order_.front());
    bytes_ -= order_.front().size();
    order_.pop_front();
  }

  std::mutex mutex_;
  std::unordered_map<std::string, std::shared_future<Result>> entries_;
  std::deque<std::string> order_;  // keys in insertion order, for eviction
  size_t bytes_ = 0;
};

DecompositionCache& Cache() {
  static DecompositionCache* cache = new DecompositionCache();  // never destroyed: no exit order
  return *cache;
}

bool WithinBudget(const TriangleMesh& mesh, const DecompositionOptions& o) {
  return mesh.vertices.size() <= static_cast<size_t>(o.max_vertices) &&
         mesh.triangles.size() <= static_cast<size_t>(o.max_triangles);
}

}  // namespace

Status ValidateDecompositionOptions(const DecompositionOptions& o) {
  auto bad = [](std::string_view field, double value, std::string_view range) {
    return InvalidArgument(
        "DECOMPOSITION_OPTIONS_INVALID",
        fmt::format("DecompositionOptions.{} = {:g}; must be in {}", field, value, range));
  };
  if (!(o.max_vertices >= 4)) return bad("max_vertices", o.max_vertices, "[4, inf)");
  if (!(o.max_triangles >= 1)) return bad("max_triangles", o.max_triangles, "[1, inf)");
  if (!(o.max_concavity_fraction > 0 && o.max_concavity_fraction <= 1)) {
    return bad("max_concavity_fraction", o.max_concavity_fraction, "(0, 1]");
  }
  if (!(o.min_pieces >= 1 && o.min_pieces <= 256))
    return bad("min_pieces", o.min_pieces, "[1, 256]");
  return absl::OkStatus();
}

std::optional<double> ClosedMeshVolume(const TriangleMesh& mesh) {
  if (mesh.triangles.empty()) return std::nullopt;
  std::vector<std::pair<int, int>> edges;
  edges.reserve(mesh.triangles.size() * 3);
  for (const auto& t : mesh.triangles) {
    for (int a = 0; a < 3; ++a) edges.emplace_back(t[a], t[(a + 1) % 3]);
  }
  std::sort(edges.begin(), edges.end());
  if (std::adjacent_find(edges.begin(), edges.end()) != edges.end()) return std::nullopt;
  for (const auto& [i, j] : edges) {
    if (!std::binary_search(edges.begin(), edges.end(), std::make_pair(j, i))) return std::nullopt;
  }
  const Eigen::Vector3d& o = mesh.vertices[mesh.triangles.front()[0]];
  double six_volume = 0;
  for (const auto& t : mesh.triangles) {
    six_volume +=
        (mesh.vertices[t[0]] - o).dot((mesh.vertices[t[1]] - o).cross(mesh.vertices[t[2]] - o));
  }
  return std::abs(six_volume) / 6;
}

double HullVolume(const ConvexHull& hull) {
  Eigen::Vector3d c = Eigen::Vector3d::Zero();
  for (const auto& v : hull.vertices) c += v;
  c /= static_cast<double>(hull.vertices.size());
  double six_volume = 0;
  for (const auto& t : hull.triangles) {
    six_volume += std::abs(
        (hull.vertices[t[0]] - c).dot((hull.vertices[t[1]] - c).cross(hull.vertices[t[2]] - c)));
  }
  return six_volume / 6;
}

bool IsFarFromConvex(const Mesh& mesh) {
  const std::optional<double> volume = ClosedMeshVolume(*mesh.triangles);
  if (!volume) return false;
  const double hull_volume = HullVolume(*mesh.hull);
  return hull_volume > 0 && *volume <= kFarFromConvexVolumeFraction * hull_volume;
}

bool DecomposesByDefault(const Mesh& mesh) {
  // The budget first: it is O(1), and keeps large meshes (terrain) from
  // paying for the closedness test on every world built.
  return WithinBudget(*mesh.triangles, DecompositionOptions{}) && IsFarFromConvex(mesh);
}

StatusOr<std::shared_ptr<const ConvexDecomposition>> DecomposeMesh(
    const Mesh& mesh, const DecompositionOptions& options, std::string_view what) {
  TRAJOPT_RETURN_IF_ERROR(ValidateDecompositionOptions(options));
  TRAJOPT_RETURN_IF_ERROR(ValidateShape(mesh, what));
  const TriangleMesh& triangles = *mesh.triangles;
  if (!WithinBudget(triangles, options)) {
    return InvalidArgument(
        "MESH_TOO_LARGE_TO_DECOMPOSE",
        fmt::format("{}: mesh has {} vertices and {} triangles; convex decomposition takes at "
                    "most {} and {}",
                    what, triangles.vertices.size(), triangles.triangles.size(),
                    options.max_vertices, options.max_triangles));
  }
  for (const auto& v : triangles.vertices) TRAJOPT_RETURN_IF_ERROR(ValidatePoint(v, what));
  return Cache().Get(ContentKey(triangles, options), [&]() -> Result {
    TRAJOPT_ASSIGN_OR_RETURN(ConvexDecomposition decomposition, RunHacd(triangles, options, what));
    return std::make_shared<const ConvexDecomposition>(std::move(decomposition));
  });
}

}  // namespace trajopt::collision
