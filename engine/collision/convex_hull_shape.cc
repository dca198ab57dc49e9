#include "engine/collision/convex_hull_shape.h"

#include <algorithm>
#include <array>
#include <utility>

#include <LinearMath/btAabbUtil2.h>

namespace trajopt::collision {
namespace {

// The edges (i, j), i < j, of the hull's triangulated facets (the diagonals
// of a flat face are edges too, which the climb does not mind).
std::vector<std::pair<int, int>> HullEdges(const ConvexHull& hull) {
  std::vector<std::pair<int, int>> edges;
  for (const auto& t : hull.triangles) {
    for (int a = 0; a < 3; ++a) {
      const int i = t[a], j = t[(a + 1) % 3];
      edges.emplace_back(std::min(i, j), std::max(i, j));
    }
  }
  std::sort(edges.begin(), edges.end());
  edges.erase(std::unique(edges.begin(), edges.end()), edges.end());
  return edges;
}

// Which of `cells` equal slices of [-1, 1] holds u (NaN: the first).
int Slice(double u, int cells) {
  const double t = (u + 1) * 0.5 * cells;
  return t >= 1 ? (t < cells ? static_cast<int>(t) : cells - 1) : 0;
}

}  // namespace

ConvexHullShape::ConvexHullShape(const ConvexHull& hull) : SupportShape(0) {
  vertices_.reserve(hull.vertices.size());
  for (const auto& p : hull.vertices) vertices_.emplace_back(p.x(), p.y(), p.z());
  aabb_min_ = aabb_max_ = vertices_.front();
  for (const auto& p : vertices_) {
    aabb_min_.setMin(p);
    aabb_max_.setMax(p);
  }
  if (num_vertices() < kMinClimbVertices) return;
  const std::vector<std::pair<int, int>> edges = HullEdges(hull);

  const int n = num_vertices();
  offsets_.assign(n + 1, 0);
  for (const auto& [i, j] : edges) {
    ++offsets_[i + 1];
    ++offsets_[j + 1];
  }
  for (int i = 0; i < n; ++i) offsets_[i + 1] += offsets_[i];
  neighbors_.resize(offsets_[n]);
  std::vector<int> fill(offsets_.begin(), offsets_.end() - 1);
  for (const auto& [i, j] : edges) {
    neighbors_[fill[i]++] = j;
    neighbors_[fill[j]++] = i;
  }

  // Cell (face, i, j) of the cube map: face 2a + s is the cube face with
  // outward normal (-1)^s e_a; i and j slice the next two axes (a+1, a+2).
  start_.resize(6 * kCubeCells * kCubeCells);
  for (int face = 0; face < 6; ++face) {
    const int a = face / 2;
    for (int i = 0; i < kCubeCells; ++i) {
      for (int j = 0; j < kCubeCells; ++j) {
        btVector3 d;
        d[a] = face % 2 == 0 ? 1 : -1;
        d[(a + 1) % 3] = -1 + (2 * i + 1) / static_cast<double>(kCubeCells);
        d[(a + 2) % 3] = -1 + (2 * j + 1) / static_cast<double>(kCubeCells);
        btScalar dot;
        start_[(face * kCubeCells + i) * kCubeCells + j] =
            static_cast<int>(d.maxDot(vertices_.data(), n, dot));
      }
    }
  }
}

int ConvexHullShape::CubeCell(const btVector3& v) const {
  const btScalar ax = btFabs(v.x()), ay = btFabs(v.y()), az = btFabs(v.z());
  const int a = ax >= ay && ax >= az ? 0 : (ay >= az ? 1 : 2);
  const btScalar m = btFabs(v[a]);
  const int face = 2 * a + (v[a] < 0 ? 1 : 0);
  return (face * kCubeCells + Slice(v[(a + 1) % 3] / m, kCubeCells)) * kCubeCells +
         Slice(v[(a + 2) % 3] / m, kCubeCells);
}

int ConvexHullShape::SupportIndex(const btVector3& v) const {
  if (start_.empty()) {
    btScalar dot;
    const long best = v.maxDot(vertices_.data(), num_vertices(), dot);
    // -1 when every dot product is NaN (a NaN direction): any vertex will do.
    return best < 0 ? 0 : static_cast<int>(best);
  }
  // Steepest ascent: each step moves to the best strictly better neighbour.
  int current = start_[CubeCell(v)];
  btScalar best = v.dot(vertices_[current]);
  for (;;) {
    int next = current;
    for (int k = offsets_[current]; k < offsets_[current + 1]; ++k) {
      const int candidate = neighbors_[k];
      const btScalar d = v.dot(vertices_[candidate]);
      if (d > best) {
        best = d;
        next = candidate;
      }
    }
    if (next == current) return current;
    current = next;
  }
}

btVector3 ConvexHullShape::localGetSupportingVertexWithoutMargin(const btVector3& v) const {
  return vertices_[SupportIndex(v)];
}

void ConvexHullShape::getAabb(const btTransform& t, btVector3& aabb_min,
                              btVector3& aabb_max) const {
  btTransformAabb(aabb_min_, aabb_max_, 0, t, aabb_min, aabb_max);
}

}  // namespace trajopt::collision
