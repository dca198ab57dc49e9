#include "engine/common/geometry.h"

#include <algorithm>
#include <cmath>

#include <fmt/format.h>
#include <Eigen/Eigenvalues>

namespace trajopt {
namespace {

bool Positive(double v) { return std::isfinite(v) && v > 0 && v <= kMaxCoordinateM; }

// Every index of `triangles` names one of `num_vertices` vertices;
// `element` says what a triangle is ("triangle", "convex hull facet").
Status CheckTriangleIndices(const std::vector<std::array<int, 3>>& triangles, int num_vertices,
                            std::string_view element, std::string_view what) {
  for (const auto& t : triangles) {
    for (int i : t) {
      if (i < 0 || i >= num_vertices) {
        return InvalidArgument("INVALID_MESH", fmt::format("{}: {} index {} out of range [0, {})",
                                                           what, element, i, num_vertices));
      }
    }
  }
  return absl::OkStatus();
}

Status CheckHull(const ConvexHull* hull, std::string_view what) {
  if (hull == nullptr || hull->vertices.empty()) {
    return InvalidArgument("EMPTY_MESH", fmt::format("{}: mesh has no vertices", what));
  }
  for (const auto& v : hull->vertices) TRAJOPT_RETURN_IF_ERROR(ValidatePoint(v, what));
  if (!SpansArea(hull->vertices)) {
    return InvalidArgument("DEGENERATE_MESH",
                           fmt::format("{}: mesh needs at least 3 points not on one line", what));
  }
  if (hull->triangles.empty()) {
    return InvalidArgument("INVALID_MESH", fmt::format("{}: convex hull has no facets", what));
  }
  return CheckTriangleIndices(hull->triangles, static_cast<int>(hull->vertices.size()),
                              "convex hull facet", what);
}

}  // namespace

PointSpread SpreadOf(const std::vector<Eigen::Vector3d>& points) {
  PointSpread spread;
  for (const auto& p : points) spread.mean += p;
  if (!points.empty()) spread.mean /= static_cast<double>(points.size());
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  for (const auto& p : points) cov += (p - spread.mean) * (p - spread.mean).transpose();
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(cov);
  spread.eigenvalues = eig.eigenvalues();
  spread.axes = eig.eigenvectors();
  return spread;
}

bool SpansVolume(const std::vector<Eigen::Vector3d>& points) {
  if (points.size() < 4) return false;
  const Eigen::Vector3d ev = SpreadOf(points).eigenvalues;
  return ev(2) > 0 && ev(0) > 1e-12 * ev(2);
}

bool SpansArea(const std::vector<Eigen::Vector3d>& points) {
  if (points.size() < 3) return false;
  const Eigen::Vector3d ev = SpreadOf(points).eigenvalues;
  return ev(2) > 0 && ev(1) > 1e-12 * ev(2);
}

bool HasZeroArea(const TriangleMesh& mesh, const std::array<int, 3>& t) {
  const auto& v = mesh.vertices;
  return (v[t[1]] - v[t[0]]).cross(v[t[2]] - v[t[0]]).norm() <= 1e-14;
}

Status ValidateShape(const Shape& shape, std::string_view what) {
  auto bad_size = [&](std::string_view field) {
    return InvalidArgument("INVALID_SHAPE_SIZE",
                           fmt::format("{}: {} must be positive, finite and at most {:g} m", what,
                                       field, kMaxCoordinateM));
  };
  if (const auto* box = std::get_if<Box>(&shape)) {
    for (int i = 0; i < 3; ++i) {
      if (!Positive(box->size_m(i))) return bad_size("box size");
    }
  } else if (const auto* sphere = std::get_if<Sphere>(&shape)) {
    if (!Positive(sphere->radius_m)) return bad_size("sphere radius");
  } else if (const auto* cyl = std::get_if<Cylinder>(&shape)) {
    if (!Positive(cyl->radius_m)) return bad_size("cylinder radius");
    if (!Positive(cyl->length_m)) return bad_size("cylinder length");
  } else if (const auto* cap = std::get_if<Capsule>(&shape)) {
    if (!Positive(cap->radius_m)) return bad_size("capsule radius");
    if (!(cap->length_m == 0 || Positive(cap->length_m))) return bad_size("capsule length");
  } else if (const auto* mesh = std::get_if<Mesh>(&shape)) {
    if (mesh->triangles == nullptr || mesh->triangles->triangles.empty()) {
      return InvalidArgument("EMPTY_MESH", fmt::format("{}: mesh has no triangles", what));
    }
    TRAJOPT_RETURN_IF_ERROR(CheckTriangleIndices(mesh->triangles->triangles,
                                                 static_cast<int>(mesh->triangles->vertices.size()),
                                                 "triangle", what));
    const auto& triangles = mesh->triangles->triangles;
    if (std::all_of(triangles.begin(), triangles.end(),
                    [&](const auto& t) { return HasZeroArea(*mesh->triangles, t); })) {
      return InvalidArgument("DEGENERATE_MESH",
                             fmt::format("{}: every triangle has zero area", what));
    }
    return CheckHull(mesh->hull.get(), what);
  } else if (const auto* convex = std::get_if<ConvexMesh>(&shape)) {
    return CheckHull(convex->hull.get(), what);
  }
  return absl::OkStatus();
}

Status ValidatePoint(const Eigen::Vector3d& p, std::string_view what) {
  if (!p.allFinite()) {
    return InvalidArgument("NON_FINITE_VALUE",
                           fmt::format("{}: mesh has a non-finite vertex", what));
  }
  if (p.lpNorm<Eigen::Infinity>() > kMaxCoordinateM) {
    return InvalidArgument("COORDINATE_OUT_OF_RANGE",
                           fmt::format("{}: mesh vertex ({:g}, {:g}, {:g}) is farther than {:g} m "
                                       "from the origin",
                                       what, p.x(), p.y(), p.z(), kMaxCoordinateM));
  }
  return absl::OkStatus();
}

Status ValidatePose(const Eigen::Isometry3d& X, std::string_view what) {
  if (!X.matrix().allFinite()) {
    return InvalidArgument("NON_FINITE_VALUE",
                           fmt::format("{}: pose has a non-finite entry", what));
  }
  const Eigen::Vector3d p = X.translation();
  if (p.lpNorm<Eigen::Infinity>() > kMaxCoordinateM) {
    return InvalidArgument("COORDINATE_OUT_OF_RANGE",
                           fmt::format("{}: position ({:g}, {:g}, {:g}) is farther than {:g} m "
                                       "from the origin",
                                       what, p.x(), p.y(), p.z(), kMaxCoordinateM));
  }
  const Eigen::Matrix3d R = X.linear();
  if (!(R.transpose() * R).isApprox(Eigen::Matrix3d::Identity(), 1e-6) || R.determinant() < 0) {
    return InvalidArgument("INVALID_POSE", fmt::format("{}: rotation is not orthonormal", what));
  }
  return absl::OkStatus();
}

}  // namespace trajopt
