#include "engine/planning/kinematic_terms.h"

#include <cmath>
#include <vector>

#include "engine/common/se3.h"

namespace trajopt::planning {
namespace {

// Shared plumbing: a term that owns its trajectory FK workspace and a frame
// Jacobian buffer, and produces values and linearizations together.
class KinematicConstraint : public sco::ConstraintTerm {
 public:
  KinematicConstraint(std::string name, sco::ConstraintType type,
                      const kinematics::RobotModel& model, const TrajectoryLayout& layout, int link)
      : name_(std::move(name)),
        type_(type),
        kin_(model, layout),
        link_(link),
        J_(6, model.num_dofs()) {}

  const std::string& name() const override { return name_; }
  sco::ConstraintType type() const override { return type_; }

  void Value(const Eigen::VectorXd& x, std::vector<sco::ConstraintValue>* values) override {
    kin_.Update(x);
    Evaluate(values, nullptr);
  }
  void Convexify(const Eigen::VectorXd& x, std::vector<sco::ConstraintPiece>* pieces) override {
    kin_.Update(x);
    Evaluate(nullptr, pieces);
  }

 protected:
  // Appends values (when `values`) or linearizations (when `pieces`).
  virtual void Evaluate(std::vector<sco::ConstraintValue>* values,
                        std::vector<sco::ConstraintPiece>* pieces) = 0;

  // The frame Jacobian of the link at waypoint t: rows 0-2 angular, 3-5 linear.
  const Eigen::MatrixXd& Jacobian(int t) {
    kinematics::FrameJacobian(kin_.model(), kin_.state(t), link_, J_);
    return J_;
  }
  const Eigen::Isometry3d& X_WL(int t) const { return kin_.state(t).X_WL(link_); }
  const TrajectoryLayout& layout() const { return kin_.layout(); }

  static void Emit(double value, sco::AffExpr expr, std::vector<sco::ConstraintValue>* values,
                   std::vector<sco::ConstraintPiece>* pieces) {
    if (values != nullptr) values->push_back({1.0, value});
    if (pieces != nullptr) {
      expr.constant = value;
      pieces->push_back({1.0, std::move(expr)});
    }
  }

 private:
  std::string name_;
  sco::ConstraintType type_;
  TrajectoryKinematics kin_;
  int link_;
  Eigen::MatrixXd J_;
};

class PoseConstraint final : public KinematicConstraint {
 public:
  PoseConstraint(const kinematics::RobotModel& model, const TrajectoryLayout& layout, int link,
                 const PoseGoal& goal, int first_step, int last_step, std::string name)
      : KinematicConstraint(std::move(name), sco::ConstraintType::kEquality, model, layout, link),
        goal_(goal),
        first_step_(first_step),
        last_step_(last_step) {}

 private:
  void Evaluate(std::vector<sco::ConstraintValue>* values,
                std::vector<sco::ConstraintPiece>* pieces) override {
    for (int step = first_step_; step <= last_step_; ++step) EvaluateAt(step, values, pieces);
  }

  void EvaluateAt(int step, std::vector<sco::ConstraintValue>* values,
                  std::vector<sco::ConstraintPiece>* pieces) {
    const Eigen::Isometry3d& X_WL = this->X_WL(step);
    const Eigen::Matrix3d R_TW = goal_.X_WT.linear().transpose();
    const Eigen::Vector3d e_p = R_TW * (X_WL.translation() - goal_.X_WT.translation());
    const Eigen::Vector3d e_r = So3Log(R_TW * X_WL.linear());
    Eigen::Matrix<double, 6, Eigen::Dynamic> de;
    if (pieces != nullptr) {
      const Eigen::MatrixXd& J = Jacobian(step);
      de.resize(6, J.cols());
      // d e_p = R_TW v;  d e_r = Jr^-1(e_r) R_LW w (a body-frame perturbation).
      de.topRows<3>() = R_TW * J.bottomRows<3>();
      de.bottomRows<3>() =
          So3LeftJacobianInverse(-e_r) * X_WL.linear().transpose() * J.topRows<3>();
    }
    for (int i = 0; i < 6; ++i) {
      const double w = i < 3 ? goal_.position_weights(i) : goal_.rotation_weights(i - 3);
      if (w == 0.0) continue;
      const double e = i < 3 ? e_p(i) : e_r(i - 3);
      sco::AffExpr expr;
      if (pieces != nullptr) layout().AddGradient(step, w * de.row(i), &expr);
      Emit(w * e, std::move(expr), values, pieces);
    }
  }

  PoseGoal goal_;
  int first_step_, last_step_;
};

class OrientationTerm final : public KinematicConstraint {
 public:
  OrientationTerm(const kinematics::RobotModel& model, const TrajectoryLayout& layout, int link,
                  const OrientationConstraint& c)
      : KinematicConstraint("orientation", sco::ConstraintType::kInequality, model, layout, link),
        axis_L_(c.axis_L.normalized()),
        direction_W_(c.direction_W.normalized()),
        cos_tolerance_(std::cos(c.tolerance_rad)) {}

 private:
  void Evaluate(std::vector<sco::ConstraintValue>* values,
                std::vector<sco::ConstraintPiece>* pieces) override {
    for (int t = 1; t < layout().num_steps(); ++t) {
      const Eigen::Vector3d a_W = X_WL(t).linear() * axis_L_;
      sco::AffExpr expr;
      if (pieces != nullptr) {
        // d(a . d) = (a x d) . w, so d g = -(a x d)' J_w dq.
        const Eigen::RowVectorXd grad =
            -(a_W.cross(direction_W_)).transpose() * Jacobian(t).topRows<3>();
        layout().AddGradient(t, grad, &expr);
      }
      Emit(cos_tolerance_ - a_W.dot(direction_W_), std::move(expr), values, pieces);
    }
  }

  Eigen::Vector3d axis_L_, direction_W_;
  double cos_tolerance_;
};

class CartesianVelocityTerm final : public KinematicConstraint {
 public:
  CartesianVelocityTerm(const kinematics::RobotModel& model, const TrajectoryLayout& layout,
                        int link, const CartesianVelocityLimit& limit)
      : KinematicConstraint("cartesian_velocity", sco::ConstraintType::kInequality, model, layout,
                            link),
        max_step_m_(limit.max_step_m) {}

 private:
  void Evaluate(std::vector<sco::ConstraintValue>* values,
                std::vector<sco::ConstraintPiece>* pieces) override {
    const int T = layout().num_steps();
    Eigen::MatrixXd Jv0, Jv1;
    for (int t = 0; t + 1 < T; ++t) {
      const Eigen::Vector3d dp = X_WL(t + 1).translation() - X_WL(t).translation();
      if (pieces != nullptr) {
        Jv0 = Jacobian(t).bottomRows<3>();
        Jv1 = Jacobian(t + 1).bottomRows<3>();
      }
      for (int i = 0; i < 3; ++i) {
        for (double sign : {1.0, -1.0}) {
          sco::AffExpr expr;
          if (pieces != nullptr) {
            layout().AddGradient(t + 1, sign * Jv1.row(i), &expr);
            layout().AddGradient(t, -sign * Jv0.row(i), &expr);
          }
          Emit(sign * dp(i) - max_step_m_, std::move(expr), values, pieces);
        }
      }
    }
  }

  double max_step_m_;
};

}  // namespace

std::unique_ptr<sco::ConstraintTerm> MakePoseConstraint(const kinematics::RobotModel& model,
                                                        const TrajectoryLayout& layout, int link,
                                                        const PoseGoal& goal, int step) {
  return MakePoseConstraint(model, layout, link, goal, step, step, "pose_goal");
}

std::unique_ptr<sco::ConstraintTerm> MakePoseConstraint(const kinematics::RobotModel& model,
                                                        const TrajectoryLayout& layout, int link,
                                                        const PoseGoal& goal, int first_step,
                                                        int last_step, std::string name) {
  return std::make_unique<PoseConstraint>(model, layout, link, goal, first_step, last_step,
                                          std::move(name));
}

std::unique_ptr<sco::ConstraintTerm> MakeOrientationConstraint(
    const kinematics::RobotModel& model, const TrajectoryLayout& layout, int link,
    const OrientationConstraint& constraint) {
  return std::make_unique<OrientationTerm>(model, layout, link, constraint);
}

std::unique_ptr<sco::ConstraintTerm> MakeCartesianVelocityLimit(
    const kinematics::RobotModel& model, const TrajectoryLayout& layout, int link,
    const CartesianVelocityLimit& limit) {
  return std::make_unique<CartesianVelocityTerm>(model, layout, link, limit);
}

}  // namespace trajopt::planning
