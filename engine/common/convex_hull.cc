#include "engine/common/convex_hull.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <string>

#include <fmt/format.h>

// qhull's macros (qh, FORALLfacets) are global: keep them last.
#include <libqhull_r/qhull_ra.h>

namespace trajopt {
namespace {

struct HullFacets {
  std::vector<int> vertices;                  // hull vertices, as indices into the points
  std::vector<std::array<int, 3>> triangles;  // triangulated facets, same indices
};

StatusOr<HullFacets> QhullFacets(const std::vector<Eigen::Vector3d>& points,
                                 std::string_view what) {
  if (points.size() < 4) {
    return InvalidArgument(
        "DEGENERATE_MESH",
        fmt::format("{}: mesh needs at least 4 non-coplanar points, has {}", what, points.size()));
  }
  std::vector<coordT> coords;
  coords.reserve(points.size() * 3);
  for (const auto& p : points) coords.insert(coords.end(), {p.x(), p.y(), p.z()});

  // qhull reports into a stream; its first line names the problem.
  char* err_text = nullptr;
  size_t err_size = 0;
  FILE* err_file = open_memstream(&err_text, &err_size);
  qhT qh_storage;
  qhT* qh = &qh_storage;
  qh_zero(qh, err_file);
  char options[] = "qhull Qt";
  const int exit_code = qh_new_qhull(qh, 3, static_cast<int>(points.size()), coords.data(),
                                     /*ismalloc=*/False, options, nullptr, err_file);
  HullFacets facets;
  if (exit_code == 0) {
    for (vertexT* vertex = qh->vertex_list; vertex && vertex->next; vertex = vertex->next) {
      facets.vertices.push_back(qh_pointid(qh, vertex->point));
    }
    for (facetT* facet = qh->facet_list; facet && facet->next; facet = facet->next) {
      std::array<int, 3> t{};
      int k = 0;
      vertexT *vertex, **vertexp;
      FOREACHvertex_(facet->vertices) {
        if (k < 3) t[k++] = qh_pointid(qh, vertex->point);
      }
      if (k == 3) facets.triangles.push_back(t);
    }
  }
  qh_freeqhull(qh, !qh_ALL);
  int cur_long = 0, tot_long = 0;
  qh_memfreeshort(qh, &cur_long, &tot_long);
  if (err_file != nullptr) std::fclose(err_file);
  std::string message = err_text != nullptr ? std::string(err_text, err_size) : "";
  std::free(err_text);
  if (exit_code != 0 || facets.triangles.empty()) {
    return InvalidArgument("DEGENERATE_MESH",
                           fmt::format("{}: mesh needs at least 4 non-coplanar points (qhull: {})",
                                       what, message.substr(0, message.find('\n'))));
  }
  return facets;
}

// `count` of `points`: the farthest from their centroid first, then each
// time the one farthest from those kept.
std::vector<Eigen::Vector3d> FarthestPointSubset(const std::vector<Eigen::Vector3d>& points,
                                                 int count) {
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
  for (const auto& p : points) centroid += p;
  centroid /= static_cast<double>(points.size());
  std::vector<double> distance(points.size());
  for (size_t i = 0; i < points.size(); ++i) distance[i] = (points[i] - centroid).squaredNorm();
  std::vector<Eigen::Vector3d> kept;
  kept.reserve(count);
  while (static_cast<int>(kept.size()) < count) {
    const size_t next = std::max_element(distance.begin(), distance.end()) - distance.begin();
    kept.push_back(points[next]);
    for (size_t i = 0; i < points.size(); ++i) {
      distance[i] = std::min(distance[i], (points[i] - points[next]).squaredNorm());
    }
  }
  return kept;
}

// The hull of points that lie in one plane (a panel, a flat gripper pad):
// the 2-D hull in that plane (Andrew's monotone chain), triangulated as a
// fan on both faces, so that the flat shape has facets from either side.
// DEGENERATE_MESH when the points do not span an area either.
StatusOr<HullFacets> PlanarFacets(const std::vector<Eigen::Vector3d>& points,
                                  std::string_view what) {
  const PointSpread spread = SpreadOf(points);
  const Eigen::Vector3d& mean = spread.mean;
  const Eigen::Vector3d u = spread.axes.col(2), v = spread.axes.col(1);
  std::vector<int> order(points.size());
  std::vector<Eigen::Vector2d> flat(points.size());
  for (size_t i = 0; i < points.size(); ++i) {
    order[i] = static_cast<int>(i);
    flat[i] = {u.dot(points[i] - mean), v.dot(points[i] - mean)};
  }
  std::sort(order.begin(), order.end(), [&](int a, int b) {
    return flat[a].x() < flat[b].x() || (flat[a].x() == flat[b].x() && flat[a].y() < flat[b].y());
  });
  const double extent = std::sqrt(std::max(spread.eigenvalues(2), 0.0));
  auto cross = [&](int o, int a, int b) {
    const Eigen::Vector2d oa = flat[a] - flat[o], ob = flat[b] - flat[o];
    return oa.x() * ob.y() - oa.y() * ob.x();
  };
  std::vector<int> chain;
  for (int pass = 0; pass < 2; ++pass) {
    const size_t base = chain.size();
    for (int i : order) {
      while (chain.size() >= base + 2 &&
             cross(chain[chain.size() - 2], chain.back(), i) <= 1e-12 * extent * extent) {
        chain.pop_back();
      }
      chain.push_back(i);
    }
    chain.pop_back();  // the last point starts the other half
    std::reverse(order.begin(), order.end());
  }
  if (chain.size() < 3) {
    return InvalidArgument(
        "DEGENERATE_MESH",
        fmt::format("{}: mesh needs at least 3 points not on one line, has {} points", what,
                    points.size()));
  }
  HullFacets facets;
  facets.vertices = chain;
  for (size_t i = 1; i + 1 < chain.size(); ++i) {
    facets.triangles.push_back({chain[0], chain[i], chain[i + 1]});
    facets.triangles.push_back({chain[0], chain[i + 1], chain[i]});
  }
  return facets;
}

}  // namespace

StatusOr<ConvexHull> ComputeConvexHull(const std::vector<Eigen::Vector3d>& points, int max_vertices,
                                       std::string_view what) {
  for (const auto& p : points) TRAJOPT_RETURN_IF_ERROR(ValidatePoint(p, what));
  if (points.empty()) {
    return InvalidArgument("DEGENERATE_MESH", fmt::format("{}: mesh has no points", what));
  }
  TRAJOPT_ASSIGN_OR_RETURN(HullFacets facets, SpansVolume(points) ? QhullFacets(points, what)
                                                                  : PlanarFacets(points, what));
  if (max_vertices > 0 && static_cast<int>(facets.vertices.size()) > max_vertices) {
    std::vector<Eigen::Vector3d> extreme;
    extreme.reserve(facets.vertices.size());
    for (int v : facets.vertices) extreme.push_back(points[v]);
    // Every vertex of the full hull is extreme in any subset, so the
    // subset's hull keeps them all.
    return ComputeConvexHull(FarthestPointSubset(extreme, std::max(max_vertices, 4)), 0, what);
  }
  auto hull = std::make_shared<ConvexHull>();
  std::vector<int> index_of_point(points.size(), -1);
  hull->vertices.reserve(facets.vertices.size());
  for (int v : facets.vertices) {
    index_of_point[v] = static_cast<int>(hull->vertices.size());
    hull->vertices.push_back(points[v]);
  }
  hull->triangles.reserve(facets.triangles.size());
  for (const auto& t : facets.triangles) {
    hull->triangles.push_back({index_of_point[t[0]], index_of_point[t[1]], index_of_point[t[2]]});
  }
  // What ComputeConvexHull returns always passes ValidateShape, whose volume
  // test is stricter than qhull's for very thin point sets.
  TRAJOPT_RETURN_IF_ERROR(ValidateShape(ConvexMesh{hull}, what));
  return std::move(*hull);
}

}  // namespace trajopt
