#include "engine/planning/collision_term.h"

#include <algorithm>
#include <string>

namespace trajopt::planning {
namespace {

class CollisionConstraint final : public sco::ConstraintTerm {
 public:
  CollisionConstraint(const kinematics::RobotModel& model, const TrajectoryLayout& layout,
                      collision::RobotCollisionChecker* checker, const CollisionOptions& options,
                      std::vector<double> safety_margins_m)
      : kin_(model, layout),
        checker_(checker),
        options_(options),
        margins_(std::move(safety_margins_m)),
        J_(3, model.num_dofs()),
        gradient_(model.num_dofs()) {
    const double max_margin = *std::max_element(margins_.begin(), margins_.end());
    query_.check_distance_m = max_margin + options.check_distance_m;
    query_.self = options.self_collision;
    const int T = layout.num_steps();
    discrete_.resize(T);
    swept_.resize(T > 0 ? T - 1 : 0);
  }

  const std::string& name() const override { return name_; }
  sco::ConstraintType type() const override { return sco::ConstraintType::kInequality; }

  void Value(const Eigen::VectorXd& x, std::vector<sco::ConstraintValue>* values) override {
    Query(x);
    ForEachContact([&](double violation, auto&&) {
      values->push_back({options_.coeff, violation});
    });
  }

  void Convexify(const Eigen::VectorXd& x, std::vector<sco::ConstraintPiece>* pieces) override {
    Query(x);  // a no-op after Value(x) at the same x (the optimizer's call order)
    ForEachContact([&](double violation, auto&& add_gradient) {
      sco::AffExpr expr(violation);
      add_gradient(&expr);
      pieces->push_back({options_.coeff, std::move(expr)});
    });
  }

 private:
  double Margin(int link, int other_link) const {
    return other_link < 0 ? margins_[link] : std::max(margins_[link], margins_[other_link]);
  }

  // Recomputes the contacts unless they are for x already.
  void Query(const Eigen::VectorXd& x) {
    if (queried_x_.size() == x.size() && queried_x_ == x) return;
    queried_x_ = x;
    kin_.Update(x);
    const int T = kin_.layout().num_steps();
    if (options_.continuous) {
      for (int t = 0; t + 1 < T; ++t) {
        checker_->SweptContacts(kin_.state(t), kin_.state(t + 1), query_, &swept_[t]);
      }
    } else {
      // The start is fixed: its contacts cannot change.
      for (int t = 1; t < T; ++t) checker_->DiscreteContacts(kin_.state(t), query_, &discrete_[t]);
    }
  }

  // Adds -n' J dq at waypoint t for the point p_W on `link` (scaled by w).
  void AddPointGradient(int t, int link, const Eigen::Vector3d& p_W, const Eigen::Vector3d& n_W,
                        double w, sco::AffExpr* expr) {
    kinematics::PointJacobian(kin_.model(), kin_.state(t), link, p_W, J_);
    gradient_.noalias() = -w * n_W.transpose() * J_;
    kin_.layout().AddGradient(t, gradient_, expr);
  }

  // Calls visit(violation, add_gradient) per contact, where violation is
  // d_safe (+ d_arc) - sd and add_gradient(expr) appends its gradient in the step.
  template <typename Visit>
  void ForEachContact(Visit&& visit) {
    const int T = kin_.layout().num_steps();
    if (options_.continuous) {
      for (int t = 0; t + 1 < T; ++t) {
        for (const collision::SweptContact& c : swept_[t]) {
          const double violation = Margin(c.link, c.other_link) + c.arc_correction_m - c.distance_m;
          visit(violation, [&, t](sco::AffExpr* expr) {
            // sd(q_t, q_t+1) ~ sd + alpha n' J(p0) dq_t + (1 - alpha) n' J(p1) dq_t+1 (Eq. 26);
            // for a self pair B moves too, along -n.
            const double alpha = c.a.world.alpha;
            if (t > 0) AddPointGradient(t, c.link, c.a.world.p0_W, c.n_W, alpha, expr);
            AddPointGradient(t + 1, c.link, c.a.world.p1_W, c.n_W, 1 - alpha, expr);
            if (c.other_link >= 0) {
              const double beta = c.b.world.alpha;
              if (t > 0) AddPointGradient(t, c.other_link, c.b.world.p0_W, -c.n_W, beta, expr);
              AddPointGradient(t + 1, c.other_link, c.b.world.p1_W, -c.n_W, 1 - beta, expr);
            }
          });
        }
      }
    } else {
      for (int t = 1; t < T; ++t) {
        for (const collision::Contact& c : discrete_[t]) {
          const double violation = Margin(c.link, c.other_link) - c.distance_m;
          visit(violation, [&, t](sco::AffExpr* expr) {
            AddPointGradient(t, c.link, c.p_WA, c.n_W, 1.0, expr);
            if (c.other_link >= 0) AddPointGradient(t, c.other_link, c.p_WB, -c.n_W, 1.0, expr);
          });
        }
      }
    }
  }

  const std::string name_ = "collision";
  TrajectoryKinematics kin_;
  collision::RobotCollisionChecker* checker_;
  CollisionOptions options_;
  std::vector<double> margins_;
  collision::ContactQuery query_;
  Eigen::VectorXd queried_x_;
  std::vector<std::vector<collision::Contact>> discrete_;
  std::vector<std::vector<collision::SweptContact>> swept_;
  Eigen::MatrixXd J_;
  Eigen::RowVectorXd gradient_;
};

}  // namespace

std::unique_ptr<sco::ConstraintTerm> MakeCollisionConstraint(
    const kinematics::RobotModel& model, const TrajectoryLayout& layout,
    collision::RobotCollisionChecker* checker, const CollisionOptions& options,
    std::vector<double> safety_margins_m) {
  return std::make_unique<CollisionConstraint>(model, layout, checker, options,
                                               std::move(safety_margins_m));
}

}  // namespace trajopt::planning
