#include "engine/collision/validator_cover.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <utility>

#include <Eigen/Eigenvalues>

namespace trajopt::collision {
namespace {

// Added to every radius and taken off every point distance: covers the
// rounding of the points and of the frames they are posed in.
constexpr double kPadM = 1e-9;

// A convex polytope as its vertices and segments joining them (its edges;
// more segments inside it do no harm).
struct Polytope {
  std::vector<Eigen::Vector3d> points;
  std::vector<std::pair<int, int>> edges;
};

Polytope OfHull(const ConvexHull& hull) {
  Polytope p{hull.vertices, {}};
  for (const auto& t : hull.triangles) {
    for (int e = 0; e < 3; ++e) {
      const int a = t[e], b = t[(e + 1) % 3];
      p.edges.emplace_back(std::min(a, b), std::max(a, b));
    }
  }
  std::sort(p.edges.begin(), p.edges.end());
  p.edges.erase(std::unique(p.edges.begin(), p.edges.end()), p.edges.end());
  return p;
}

Polytope OfBox(const Box& box) {
  const Eigen::Vector3d h = box.size_m / 2;
  Polytope p;
  for (int i = 0; i < 8; ++i) {
    p.points.emplace_back(i & 1 ? h.x() : -h.x(), i & 2 ? h.y() : -h.y(), i & 4 ? h.z() : -h.z());
  }
  for (int i = 0; i < 8; ++i) {
    for (int bit : {1, 2, 4}) {
      if (!(i & bit)) p.edges.emplace_back(i, i | bit);
    }
  }
  return p;
}

// A sphere around `points`: centred on their box, then, when `refine`, moved
// by Badoiu and Clarkson's iteration to within a few percent of the smallest.
CoverSphere Enclose(const std::vector<Eigen::Vector3d>& points, bool refine) {
  Eigen::Vector3d lo = points.front(), hi = lo;
  for (const Eigen::Vector3d& p : points) {
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  }
  auto farthest = [&](const Eigen::Vector3d& c) {
    size_t best = 0;
    double best_d2 = -1;
    for (size_t i = 0; i < points.size(); ++i) {
      const double d2 = (points[i] - c).squaredNorm();
      if (d2 > best_d2) {
        best_d2 = d2;
        best = i;
      }
    }
    return std::pair{best, std::sqrt(best_d2)};
  };
  Eigen::Vector3d c = (lo + hi) / 2;
  CoverSphere best{c, farthest(c).second};
  for (int i = 0; refine && i < 64; ++i) {
    const auto [far, r] = farthest(c);
    if (r < best.radius_m) best = {c, r};
    c += (points[far] - c) / static_cast<double>(i + 2);
  }
  // The radius the points actually need about the centre kept.
  best.radius_m = farthest(best.center).second + kPadM;
  return best;
}

// The polytope cut into `k` slabs along `axis`, each slab's piece in a sphere.
std::vector<CoverSphere> SlabCover(const Polytope& p, const Eigen::Vector3d& axis, int k,
                                   bool refine) {
  std::vector<double> t(p.points.size());
  for (size_t i = 0; i < t.size(); ++i) t[i] = axis.dot(p.points[i]);
  const auto [tmin_it, tmax_it] = std::minmax_element(t.begin(), t.end());
  const double tmin = *tmin_it, tmax = *tmax_it;
  if (!(tmax > tmin)) k = 1;
  std::vector<CoverSphere> cover;
  std::vector<Eigen::Vector3d> piece;
  for (int j = 0; j < k; ++j) {
    const double lo = j == 0 ? tmin : tmin + (tmax - tmin) * j / k;
    const double hi = j + 1 == k ? tmax : tmin + (tmax - tmin) * (j + 1) / k;
    piece.clear();
    for (size_t i = 0; i < t.size(); ++i) {
      if (t[i] >= lo && t[i] <= hi) piece.push_back(p.points[i]);
    }
    // Where the edges cross the slab's two planes.
    for (auto [a, b] : p.edges) {
      for (double s : {lo, hi}) {
        if ((t[a] < s && t[b] > s) || (t[a] > s && t[b] < s)) {
          piece.push_back(p.points[a] + (s - t[a]) / (t[b] - t[a]) * (p.points[b] - p.points[a]));
        }
      }
    }
    if (!piece.empty()) cover.push_back(Enclose(piece, refine));
  }
  return cover;
}

double LargestRadius(const std::vector<CoverSphere>& cover) {
  double r = 0;
  for (const CoverSphere& s : cover) r = std::max(r, s.radius_m);
  return r;
}

// The slab cover of the fewest spheres whose largest is within 5% of the
// smallest largest one any axis tried and any count up to kMaxCoverSpheres
// gives (compared with the spheres centred on their pieces' boxes, then
// refined). The axes tried: the shape frame's and the points' principal ones.
std::vector<CoverSphere> CoverPolytope(const Polytope& p) {
  std::vector<Eigen::Vector3d> axes = {Eigen::Vector3d::UnitX(), Eigen::Vector3d::UnitY(),
                                       Eigen::Vector3d::UnitZ()};
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const Eigen::Vector3d& v : p.points) mean += v;
  mean /= static_cast<double>(p.points.size());
  Eigen::Matrix3d scatter = Eigen::Matrix3d::Zero();
  for (const Eigen::Vector3d& v : p.points) scatter += (v - mean) * (v - mean).transpose();
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> pca(scatter);
  if (pca.info() == Eigen::Success) {
    for (int i = 0; i < 3; ++i) axes.push_back(pca.eigenvectors().col(i).normalized());
  }
  std::array<double, kMaxCoverSpheres> largest;  // [k - 1]: with k slabs, the best axis
  std::array<Eigen::Vector3d, kMaxCoverSpheres> along;
  for (int k = 1; k <= kMaxCoverSpheres; ++k) {
    largest[k - 1] = std::numeric_limits<double>::infinity();
    for (const Eigen::Vector3d& axis : axes) {
      if (!axis.allFinite()) continue;
      const double r = LargestRadius(SlabCover(p, axis, k, /*refine=*/false));
      if (r < largest[k - 1]) {
        largest[k - 1] = r;
        along[k - 1] = axis;
      }
    }
  }
  const double smallest = *std::min_element(largest.begin(), largest.end());
  int k = 1;
  while (largest[k - 1] > 1.05 * smallest) ++k;
  return SlabCover(p, along[k - 1], k, /*refine=*/true);
}

// A solid cylinder about z in slabs along its axis (a cylinder's thickest
// piece is its length; a disc is one sphere).
std::vector<CoverSphere> CoverCylinder(double radius_m, double length_m) {
  const int k = std::clamp(static_cast<int>(std::ceil(length_m / radius_m)), 1, kMaxCoverSpheres);
  const double w = length_m / k;
  std::vector<CoverSphere> cover;
  for (int j = 0; j < k; ++j) {
    cover.push_back({Eigen::Vector3d(0, 0, -length_m / 2 + (j + 0.5) * w),
                     std::hypot(radius_m, w / 2) + kPadM});
  }
  return cover;
}

// The box, in the world, of `vertices` posed at X_WO.
std::pair<Eigen::Vector3d, Eigen::Vector3d> WorldBox(const std::vector<Eigen::Vector3d>& vertices,
                                                     const Eigen::Isometry3d& X_WO) {
  Eigen::Vector3d lo = X_WO * vertices.front(), hi = lo;
  for (const Eigen::Vector3d& v : vertices) {
    const Eigen::Vector3d p = X_WO * v;
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  }
  return {lo, hi};
}

}  // namespace

std::vector<CoverSphere> CoverShape(const Shape& shape) {
  if (const auto* box = std::get_if<Box>(&shape)) return CoverPolytope(OfBox(*box));
  if (const auto* sphere = std::get_if<Sphere>(&shape)) {
    return {{Eigen::Vector3d::Zero(), sphere->radius_m + kPadM}};
  }
  if (const auto* cyl = std::get_if<Cylinder>(&shape)) {
    return CoverCylinder(cyl->radius_m, cyl->length_m);
  }
  // A capsule lies in the cylinder of its radius and its length with caps.
  if (const auto* cap = std::get_if<Capsule>(&shape)) {
    return CoverCylinder(cap->radius_m, cap->length_m + 2 * cap->radius_m);
  }
  if (const auto* mesh = std::get_if<Mesh>(&shape)) return CoverPolytope(OfHull(*mesh->hull));
  return CoverPolytope(OfHull(*std::get<ConvexMesh>(shape).hull));
}

PointBound::PointBound(const Shape& shape, const Eigen::Isometry3d& X_WO)
    : kind_(Kind::kBox), X_OW_(X_WO.inverse()) {
  if (const auto* box = std::get_if<Box>(&shape)) {
    half_ = box->size_m / 2;
  } else if (const auto* sphere = std::get_if<Sphere>(&shape)) {
    kind_ = Kind::kSphere;
    radius_m_ = sphere->radius_m;
  } else if (const auto* cyl = std::get_if<Cylinder>(&shape)) {
    kind_ = Kind::kCylinder;
    radius_m_ = cyl->radius_m;
    half_length_m_ = cyl->length_m / 2;
  } else if (const auto* cap = std::get_if<Capsule>(&shape)) {
    kind_ = Kind::kCapsule;
    radius_m_ = cap->radius_m;
    half_length_m_ = cap->length_m / 2;
  } else {
    // A mesh's triangles and a convex mesh's hull lie in the box of the
    // hull's vertices.
    const auto* mesh = std::get_if<Mesh>(&shape);
    const ConvexHull& hull = mesh != nullptr ? *mesh->hull : *std::get<ConvexMesh>(shape).hull;
    const auto [lo, hi] = WorldBox(hull.vertices, X_WO);
    X_OW_ = Eigen::Isometry3d(Eigen::Translation3d(-(lo + hi) / 2));
    half_ = (hi - lo) / 2;
  }
}

double PointBound::Distance(const Eigen::Vector3d& p_W) const {
  const Eigen::Vector3d p = X_OW_ * p_W;
  switch (kind_) {
    case Kind::kBox:
      return (p.cwiseAbs() - half_).cwiseMax(0.0).norm() - kPadM;
    case Kind::kSphere:
      return p.norm() - radius_m_ - kPadM;
    case Kind::kCylinder:
      return std::hypot(std::max(0.0, std::hypot(p.x(), p.y()) - radius_m_),
                        std::max(0.0, std::abs(p.z()) - half_length_m_)) -
             kPadM;
    case Kind::kCapsule:
      return (p - Eigen::Vector3d(0, 0, std::clamp(p.z(), -half_length_m_, half_length_m_)))
                 .norm() -
             radius_m_ - kPadM;
  }
  return 0;
}

}  // namespace trajopt::collision
