#include "engine/needle/scenes.h"

#include <algorithm>
#include <cmath>
#include <functional>
#include <memory>
#include <optional>
#include <utility>

#include "engine/common/convex_hull.h"
#include "engine/needle/curve_check.h"

namespace trajopt::needle {
namespace {

// A closed tube around the polyline `axis` with `sides` vertices per ring:
// ring k has radius radius(k), in the plane normal to the axis there (frames
// carried along the axis by the smallest rotation), and each end is capped
// by a fan to its apex (by default the end of the axis: a flat cap).
TriangleMesh Tube(const std::vector<Eigen::Vector3d>& axis,
                  const std::function<double(int)>& radius, int sides,
                  std::optional<Eigen::Vector3d> first_apex = std::nullopt,
                  std::optional<Eigen::Vector3d> last_apex = std::nullopt) {
  TriangleMesh mesh;
  const int n = static_cast<int>(axis.size());
  Eigen::Vector3d normal = Eigen::Vector3d::Zero();
  for (int k = 0; k < n; ++k) {
    const Eigen::Vector3d tangent =
        (axis[std::min(k + 1, n - 1)] - axis[std::max(k - 1, 0)]).normalized();
    if (k == 0) {
      normal = tangent.cross(std::abs(tangent.x()) < 0.9 ? Eigen::Vector3d::UnitX()
                                                         : Eigen::Vector3d::UnitY());
    }
    normal = (normal - normal.dot(tangent) * tangent).normalized();
    const Eigen::Vector3d binormal = tangent.cross(normal);
    for (int s = 0; s < sides; ++s) {
      const double a = 2 * M_PI * s / sides;
      mesh.vertices.push_back(axis[k] +
                              radius(k) * (std::cos(a) * normal + std::sin(a) * binormal));
    }
  }
  for (int k = 0; k + 1 < n; ++k) {
    for (int s = 0; s < sides; ++s) {
      const int a = k * sides + s, b = k * sides + (s + 1) % sides;
      mesh.triangles.push_back({a, b, b + sides});
      mesh.triangles.push_back({a, b + sides, a + sides});
    }
  }
  for (const int end : {0, n - 1}) {
    const int apex = static_cast<int>(mesh.vertices.size());
    const std::optional<Eigen::Vector3d>& given = end == 0 ? first_apex : last_apex;
    mesh.vertices.push_back(given ? *given : axis[end]);
    for (int s = 0; s < sides; ++s) {
      const int a = end * sides + s, b = end * sides + (s + 1) % sides;
      mesh.triangles.push_back(end == 0 ? std::array<int, 3>{apex, b, a}
                                        : std::array<int, 3>{apex, a, b});
    }
  }
  return mesh;
}

// An ellipsoid: a tube along its z axis whose rings follow its outline,
// capped at its poles.
TriangleMesh Ellipsoid(const Eigen::Vector3d& centre, const Eigen::Vector3d& radii) {
  constexpr int kRings = 14;
  std::vector<Eigen::Vector3d> axis;
  std::vector<double> scale;
  for (int k = 0; k < kRings; ++k) {
    const double polar = M_PI * (k + 1) / (kRings + 1);
    axis.emplace_back(0, 0, -std::cos(polar));
    scale.push_back(std::sin(polar));
  }
  TriangleMesh mesh = Tube(
      axis, [&](int k) { return scale[k]; }, 20, Eigen::Vector3d(0, 0, -1),
      Eigen::Vector3d(0, 0, 1));
  for (Eigen::Vector3d& v : mesh.vertices) v = centre + radii.cwiseProduct(v);
  return mesh;
}

// The points of a polyline through `corners`, every `spacing` metres or closer.
std::vector<Eigen::Vector3d> Densify(const std::vector<Eigen::Vector3d>& corners, double spacing) {
  std::vector<Eigen::Vector3d> out{corners.front()};
  for (size_t i = 0; i + 1 < corners.size(); ++i) {
    const int n =
        std::max(1, static_cast<int>(std::ceil((corners[i + 1] - corners[i]).norm() / spacing)));
    for (int k = 1; k <= n; ++k) out.push_back(corners[i] + (corners[i + 1] - corners[i]) * k / n);
  }
  return out;
}

collision::SceneObject MeshObject(std::string id, TriangleMesh triangles) {
  StatusOr<ConvexHull> hull = ComputeConvexHull(triangles.vertices, 0, id);
  Mesh mesh;
  mesh.hull = std::make_shared<const ConvexHull>(std::move(hull).value());  // authored: valid
  mesh.triangles = std::make_shared<const TriangleMesh>(std::move(triangles));
  mesh.source = id;
  return {std::move(id), std::move(mesh), Eigen::Isometry3d::Identity()};
}

}  // namespace

PelvisScene MakePelvisScene() {
  PelvisScene p;
  p.entry = BoxZone{Eigen::Vector3d::Zero(), Eigen::Vector3d(0.05, 0.025, 0.001)};
  p.prostate_center_m = Eigen::Vector3d(0, 0, 0.10);
  p.prostate_radii_m = Eigen::Vector3d(0.02, 0.015, 0.015);
  p.urethra_radius_m = 0.003;
  p.urethra_m = Densify(
      {{0, 0.002, 0.135}, {0, 0.002, 0.085}, {0, 0.012, 0.07}, {0, 0.03, 0.06}, {0, 0.05, 0.055}},
      0.004);
  std::vector<Eigen::Vector3d> arch;
  for (int k = 0; k <= 24; ++k) {
    const double a = M_PI * k / 24;
    arch.emplace_back(0.035 * std::cos(a), 0.022, 0.06 + 0.035 * std::sin(a));
  }
  const std::vector<Eigen::Vector3d> rectum = Densify({{0, -0.03, 0.02}, {0, -0.03, 0.16}}, 0.01);
  auto constant = [](double r) { return [r](int) { return r; }; };
  p.scene.objects.push_back(MeshObject("pubic_arch", Tube(arch, constant(0.006), 12)));
  p.scene.objects.push_back(
      MeshObject("urethra", Tube(p.urethra_m, constant(p.urethra_radius_m), 12)));
  p.scene.objects.push_back(
      MeshObject("bladder", Ellipsoid({0, 0.005, 0.145}, {0.03, 0.025, 0.025})));
  p.scene.objects.push_back(MeshObject("rectum", Tube(rectum, constant(0.012), 16)));
  return p;
}

bool IsPelvisTarget(const PelvisScene& pelvis, const Eigen::Vector3d& p, double margin_m) {
  if ((p - pelvis.prostate_center_m).cwiseQuotient(pelvis.prostate_radii_m).norm() > 1) {
    return false;
  }
  for (size_t i = 0; i + 1 < pelvis.urethra_m.size(); ++i) {
    const CurveSegment piece{pelvis.urethra_m[i], pelvis.urethra_m[i + 1], pelvis.urethra_radius_m,
                             "urethra"};
    if (CapsuleDistance(p, piece) < margin_m) return false;
  }
  return true;
}

NeedleOptions PelvisNeedleOptions() {
  NeedleOptions o;
  o.num_steps = 10;
  o.max_curvature_per_m = 12.5;
  o.constant_curvature = true;
  o.radius_m = 0.0005;
  o.safety_margin_m = 0.001;
  return o;
}

CurveSpec PelvisNeedle(const PelvisScene& pelvis, const Eigen::Vector3d& target_m) {
  CurveSpec spec;
  spec.start = pelvis.entry;
  spec.goal = SphereZone{target_m, pelvis.target_radius_m};
  return spec;
}

ImplantScene MakeImplantScene() {
  ImplantScene implant;
  const double R = implant.radius_m, H = implant.cylinder_height_m;
  implant.base = BoxZone{Eigen::Vector3d::Zero(), Eigen::Vector3d(0.03, 0.03, 0.001)};
  // The surface of revolution of the profile: the side from the base up,
  // then the hemisphere, capped at its pole; the base is left open.
  std::vector<Eigen::Vector3d> axis;
  std::vector<double> radii;
  for (int k = 0; k <= 14; ++k) {
    axis.emplace_back(0, 0, H * k / 14);
    radii.push_back(R);
  }
  for (int k = 1; k < 10; ++k) {
    const double a = 0.5 * M_PI * k / 10;
    axis.emplace_back(0, 0, H + R * std::sin(a));
    radii.push_back(R * std::cos(a));
  }
  constexpr int kSides = 32;
  TriangleMesh surface = Tube(
      axis, [&](int k) { return radii[k]; }, kSides, std::nullopt, Eigen::Vector3d(0, 0, H + R));
  // The base fan is the first kSides triangles after the side's.
  const auto side_end =
      surface.triangles.begin() + 2 * kSides * (static_cast<int>(axis.size()) - 1);
  surface.triangles.erase(side_end, side_end + kSides);
  implant.scene.objects.push_back(MeshObject("implant_surface", std::move(surface)));
  return implant;
}

NeedleOptions ChannelOptions() {
  NeedleOptions o;
  o.num_steps = 10;
  o.max_curvature_per_m = 100;
  o.constant_curvature = false;
  o.max_total_curvature_rad = 1.57;
  o.radius_m = 0.0008;
  o.safety_margin_m = 0.0005;
  o.check_distance_m = 0.005;
  o.max_step_m = 0.02;
  o.clearance_weight = 0;
  return o;
}

CurveSpec ImplantChannel(const ImplantScene& implant, const Eigen::Vector3d& target_m,
                         const Eigen::Vector3d& direction) {
  CurveSpec spec;
  spec.start = SphereZone{target_m, 0.001};
  spec.goal = implant.base;
  spec.start_direction = direction.normalized();
  spec.start_direction_tolerance_rad = 0.1;
  return spec;
}

}  // namespace trajopt::needle
