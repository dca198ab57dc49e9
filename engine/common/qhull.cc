#include "engine/common/qhull.h"

#include <cstdio>
#include <cstdlib>
#include <string>

#include <fmt/format.h>

// qhull's macros (qh, FORALLfacets) are global: keep them last.
#include <libqhull_r/qhull_ra.h>

namespace trajopt {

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

}  // namespace trajopt
