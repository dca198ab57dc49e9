#include "engine/collision/motion_bound.h"

#include <algorithm>
#include <cmath>

namespace trajopt::collision {
namespace {

// Points whose `inflation_m`-neighbourhood covers the shape, in the shape's
// frame: a convex function (a distance from a point or a line) is largest
// over the shape at one of them, plus at most inflation_m.
struct Cover {
  std::vector<Eigen::Vector3d> points;
  double inflation_m = 0;
};

Cover CoverOf(const Shape& shape) {
  Cover cover;
  if (const auto* box = std::get_if<Box>(&shape)) {
    const Eigen::Vector3d h = box->size_m / 2;
    for (int i = 0; i < 8; ++i) {
      cover.points.emplace_back(i & 1 ? h.x() : -h.x(), i & 2 ? h.y() : -h.y(),
                                i & 4 ? h.z() : -h.z());
    }
  } else if (const auto* sphere = std::get_if<Sphere>(&shape)) {
    cover.points.emplace_back(Eigen::Vector3d::Zero());
    cover.inflation_m = sphere->radius_m;
  } else if (const auto* cyl = std::get_if<Cylinder>(&shape)) {
    // Every point is within the radius of the axis segment.
    cover.points = {Eigen::Vector3d(0, 0, cyl->length_m / 2), Eigen::Vector3d(0, 0, -cyl->length_m / 2)};
    cover.inflation_m = cyl->radius_m;
  } else if (const auto* cap = std::get_if<Capsule>(&shape)) {
    cover.points = {Eigen::Vector3d(0, 0, cap->length_m / 2), Eigen::Vector3d(0, 0, -cap->length_m / 2)};
    cover.inflation_m = cap->radius_m;
  } else if (const auto* mesh = std::get_if<Mesh>(&shape)) {
    // The hull's vertices are the extreme ones of the triangles' vertices.
    cover.points = mesh->hull->vertices;
  } else {
    cover.points = std::get<ConvexMesh>(shape).hull->vertices;
  }
  return cover;
}

// The part of v perpendicular to the unit vector `axis`.
double Perpendicular(const Eigen::Vector3d& v, const Eigen::Vector3d& axis) {
  return (v - v.dot(axis) * axis).norm();
}

}  // namespace

MotionBound::MotionBound(const kinematics::RobotModel& model,
                         const std::vector<PartPlacement>& parts) {
  // Any configuration will do: every length below is one within a rigid body.
  kinematics::KinematicsState state(model);
  kinematics::ForwardKinematics(model, model.default_configuration(), &state);
  const auto& joints = model.joints();
  for (const PartPlacement& part : parts) {
    std::vector<Entry>& chain = chains_.emplace_back();
    for (const kinematics::JointSupport& s : model.supporting_joints(part.link)) {
      const kinematics::Joint& j = joints[s.joint];
      chain.push_back({.joint = s.joint,
                       .dof = s.dof,
                       .scale = s.scale,
                       .offset = j.dof >= 0 ? 0.0 : j.mimic_offset,
                       .prismatic = j.type == kinematics::JointType::kPrismatic});
    }
    const Cover cover = CoverOf(*part.shape);
    // The bounding sphere: centred on the cover's bounding box.
    Eigen::Vector3d lo = cover.points.front(), hi = lo;
    for (const Eigen::Vector3d& p : cover.points) {
      lo = lo.cwiseMin(p);
      hi = hi.cwiseMax(p);
    }
    const Eigen::Vector3d center_G = (lo + hi) / 2;
    double sphere_radius = 0;
    for (const Eigen::Vector3d& p : cover.points) {
      sphere_radius = std::max(sphere_radius, (p - center_G).norm());
    }
    spheres_.push_back({part.link, part.X_LG * center_G, sphere_radius + cover.inflation_m});
    if (chain.empty()) continue;
    const Eigen::Isometry3d X_WG = state.X_WL(part.link) * part.X_LG;
    // C_k: the origin of joint k's child link, on k's axis when k is revolute.
    auto origin = [&](size_t k) {
      return state.X_WL(joints[chain[k].joint].child_link).translation();
    };
    const size_t m = chain.size();
    const Eigen::Vector3d C_last = origin(m - 1);
    double extent = 0;  // of the part about C_last
    for (const Eigen::Vector3d& p : cover.points) {
      extent = std::max(extent, (X_WG * p - C_last).norm());
    }
    extent += cover.inflation_m;
    // links[k]: |p_J(k+1) - C_k|, fixed within joint k's child body.
    std::vector<double> links(m, 0.0);
    for (size_t k = 0; k + 1 < m; ++k) links[k] = (state.p_WJ(chain[k + 1].joint) - origin(k)).norm();
    // tail: extent + links[k] for i < k < m - 1, the reach below joint i's
    // next joint.
    double tail = extent;
    for (size_t i = m; i-- > 0;) {
      Entry& e = chain[i];
      const Eigen::Vector3d& axis = state.axis_W(e.joint);
      if (i + 1 == m) {
        if (e.prismatic) continue;
        for (const Eigen::Vector3d& p : cover.points) {
          e.radius_m = std::max(e.radius_m, Perpendicular(X_WG * p - C_last, axis));
        }
        e.radius_m += cover.inflation_m;
        continue;
      }
      if (!e.prismatic) {
        e.radius_m = Perpendicular(state.p_WJ(chain[i + 1].joint) - origin(i), axis) + tail;
      }
      tail += links[i];
    }
  }
}

double MotionBound::Sum(int g, size_t first, const kinematics::KinematicsState& at_a,
                        const Eigen::VectorXd& qb) const {
  const std::vector<Entry>& chain = chains_[g];
  const Eigen::VectorXd& qa = at_a.q();
  const Eigen::Vector3d center_W = at_a.X_WL(spheres_[g].link) * spheres_[g].center_L;
  double total = 0;    // the motion the joints below the current one cause
  double strokes = 0;  // of the prismatic joints below the current one
  for (size_t i = chain.size(); i-- > first;) {
    const Entry& e = chain[i];
    const double dq = std::abs(e.scale * (qb(e.dof) - qa(e.dof)));
    if (e.prismatic) {
      total += dq;
      strokes += std::max(std::abs(e.scale * qa(e.dof) + e.offset),
                          std::abs(e.scale * qb(e.dof) + e.offset));
    } else if (dq > 0) {
      const double at_start =
          Perpendicular(center_W - at_a.p_WJ(e.joint), at_a.axis_W(e.joint)) + spheres_[g].radius_m;
      total += dq * std::min(e.radius_m + strokes, at_start + total);
    }
  }
  return total;
}

double MotionBound::Part(int g, const kinematics::KinematicsState& at_a,
                         const Eigen::VectorXd& qb) const {
  return Sum(g, 0, at_a, qb);
}

double MotionBound::Pair(int a, int b, const kinematics::KinematicsState& at_a,
                         const Eigen::VectorXd& qb) const {
  const std::vector<Entry>& ca = chains_[a];
  const std::vector<Entry>& cb = chains_[b];
  size_t common = 0;
  while (common < ca.size() && common < cb.size() && ca[common].joint == cb[common].joint) {
    ++common;
  }
  return Sum(a, common, at_a, qb) + Sum(b, common, at_a, qb);
}

}  // namespace trajopt::collision
