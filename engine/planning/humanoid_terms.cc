#include "engine/planning/humanoid_terms.h"

#include <algorithm>
#include <limits>
#include <string>

#include <fmt/format.h>

#include "engine/kinematics/center_of_mass.h"

namespace trajopt::planning {
namespace {

double Cross(const Eigen::Vector2d& o, const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
  return (a - o).x() * (b - o).y() - (a - o).y() * (b - o).x();
}

class StabilityConstraint final : public sco::ConstraintTerm {
 public:
  StabilityConstraint(const kinematics::RobotModel& model, const TrajectoryLayout& layout,
                      SupportPolygon polygon, double margin_m, int first_step, int last_step)
      : kin_(model, layout),
        polygon_(std::move(polygon)),
        margin_m_(margin_m),
        first_step_(first_step),
        last_step_(last_step),
        J_(3, model.num_dofs()),
        scratch_(3, model.num_dofs()) {}

  const std::string& name() const override { return name_; }
  sco::ConstraintType type() const override { return sco::ConstraintType::kInequality; }

  void Value(const Eigen::VectorXd& x, std::vector<sco::ConstraintValue>* values) override {
    Evaluate(x, values, nullptr);
  }
  void Convexify(const Eigen::VectorXd& x, std::vector<sco::ConstraintPiece>* pieces) override {
    Evaluate(x, nullptr, pieces);
  }

 private:
  // Appends the values (when `values`) or the linearizations (when `pieces`) at x.
  void Evaluate(const Eigen::VectorXd& x, std::vector<sco::ConstraintValue>* values,
                std::vector<sco::ConstraintPiece>* pieces) {
    kin_.Update(x);
    const kinematics::RobotModel& model = kin_.model();
    for (int t = first_step_; t <= last_step_; ++t) {
      const Eigen::Vector2d com = kinematics::CenterOfMass(model, kin_.state(t)).head<2>();
      if (pieces != nullptr) kinematics::CenterOfMassJacobian(model, kin_.state(t), J_, scratch_);
      for (size_t i = 0; i < polygon_.normals.size(); ++i) {
        const Eigen::Vector2d& n = polygon_.normals[i];
        const double g = n.dot(com) - polygon_.offsets[i] + margin_m_;
        if (values != nullptr) values->push_back({1.0, g});
        if (pieces != nullptr) {
          sco::AffExpr expr(g);
          kin_.layout().AddGradient(t, n.transpose() * J_.topRows<2>(), &expr);
          pieces->push_back({1.0, std::move(expr)});
        }
      }
    }
  }

  const std::string name_ = "stability";
  TrajectoryKinematics kin_;
  SupportPolygon polygon_;
  double margin_m_;
  int first_step_, last_step_;
  Eigen::MatrixXd J_, scratch_;
};

}  // namespace

double SupportPolygon::Depth(const Eigen::Vector2d& p) const {
  double depth = std::numeric_limits<double>::infinity();
  for (size_t i = 0; i < normals.size(); ++i)
    depth = std::min(depth, offsets[i] - normals[i].dot(p));
  return depth;
}

std::vector<Eigen::Vector3d> SupportPoints(const kinematics::RobotModel& model,
                                           const kinematics::KinematicsState& state,
                                           const std::vector<int>& links) {
  std::vector<Eigen::Vector3d> points;
  for (int link : links) {
    for (const Eigen::Vector3d& p_LC : model.links()[link].contact_points_L) {
      points.push_back(state.X_WL(link) * p_LC);
    }
  }
  return points;
}

StatusOr<SupportPolygon> MakeSupportPolygon(const std::vector<Eigen::Vector3d>& points) {
  // Andrew's monotone chain on the ground projections.
  std::vector<Eigen::Vector2d> p;
  for (const Eigen::Vector3d& q : points) p.push_back(q.head<2>());
  std::sort(p.begin(), p.end(), [](const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
    return a.x() < b.x() || (a.x() == b.x() && a.y() < b.y());
  });
  std::vector<Eigen::Vector2d> hull(2 * p.size());
  size_t k = 0;
  for (size_t i = 0; i < p.size(); ++i) {
    while (k >= 2 && Cross(hull[k - 2], hull[k - 1], p[i]) <= 0) --k;
    hull[k++] = p[i];
  }
  for (size_t i = p.size() - 1, lower = k + 1; i-- > 0;) {
    while (k >= lower && Cross(hull[k - 2], hull[k - 1], p[i]) <= 0) --k;
    hull[k++] = p[i];
  }
  hull.resize(k > 0 ? k - 1 : 0);
  double area = 0;
  for (size_t i = 0; i < hull.size(); ++i) {
    area += Cross(Eigen::Vector2d::Zero(), hull[i], hull[(i + 1) % hull.size()]) / 2;
  }
  constexpr double kMinAreaM2 = 1e-4;
  if (hull.size() < 3 || area < kMinAreaM2) {
    return InvalidArgument("DEGENERATE_SUPPORT",
                           fmt::format("the support points span {:g} m^2 on the ground; at least "
                                       "{:g}",
                                       std::max(area, 0.0), kMinAreaM2));
  }
  SupportPolygon polygon;
  polygon.vertices = hull;
  for (size_t i = 0; i < hull.size(); ++i) {
    const Eigen::Vector2d edge = hull[(i + 1) % hull.size()] - hull[i];
    const Eigen::Vector2d n = Eigen::Vector2d(edge.y(), -edge.x()).normalized();
    polygon.normals.push_back(n);
    polygon.offsets.push_back(n.dot(hull[i]));
  }
  return polygon;
}

std::unique_ptr<sco::ConstraintTerm> MakeStabilityConstraint(const kinematics::RobotModel& model,
                                                             const TrajectoryLayout& layout,
                                                             SupportPolygon polygon,
                                                             double margin_m, int first_step,
                                                             int last_step) {
  return std::make_unique<StabilityConstraint>(model, layout, std::move(polygon), margin_m,
                                               first_step, last_step);
}

}  // namespace trajopt::planning
