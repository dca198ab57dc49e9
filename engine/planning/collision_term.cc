#include "engine/planning/collision_term.h"

#include <algorithm>
#include <cmath>
#include <deque>
#include <string>
#include <utility>

namespace trajopt::planning {
namespace {

class CollisionConstraint final : public sco::ConstraintTerm {
 public:
  CollisionConstraint(const kinematics::RobotModel& model, const TrajectoryLayout& layout,
                      collision::RobotCollisionChecker* checker, const CollisionOptions& options,
                      std::vector<double> safety_margins_m, double max_substep,
                      const MovingObstacles* moving, bool rest_contacts)
      : kin_(model, layout),
        checker_(checker),
        options_(options),
        margins_(std::move(safety_margins_m)),
        max_substep_(max_substep),
        moving_(moving),
        rest_contacts_(rest_contacts),
        J_(3, model.num_dofs()),
        J6_(6, model.num_dofs()),
        gradient_(model.num_dofs()),
        q_(model.num_dofs()) {
    const double max_margin = *std::max_element(margins_.begin(), margins_.end());
    query_.check_distance_m = max_margin + options.check_distance_m;
    query_.self = options.self_collision;
    // CollisionOptions::swept_self_collision: self pairs swept, or at the waypoints.
    swept_query_ = query_;
    swept_query_.self = options.self_collision && options.swept_self_collision;
    self_query_ = query_;
    self_query_.world = false;
    self_query_.self = options.self_collision && !options.swept_self_collision;
    discrete_.resize(layout.num_steps());
    if (moving_ != nullptr) {
      for (const MovingRobot& other : moving_->robots) {
        other_states_.emplace_back(*other.geometry->model, *other.geometry->model);
      }
    }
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
      QuerySwept(x);
      if (self_query_.self) {
        for (int t = 1; t < T; ++t) {
          checker_->DiscreteContacts(kin_.state(t), self_query_, &discrete_[t]);
        }
      }
    } else {
      // The start is fixed: its contacts cannot change.
      for (int t = 1; t < T; ++t) checker_->DiscreteContacts(kin_.state(t), query_, &discrete_[t]);
    }
  }

  // The state at fraction f of segment t (the waypoints themselves at 0, 1).
  struct SubState {
    int t = 0;
    double f = 0;
    const kinematics::KinematicsState* state = nullptr;
  };
  // One swept query between two consecutive sub-states.
  struct SweptSample {
    SubState from, to;
    std::vector<collision::SweptContact> contacts;
  };

  // Splits each segment into equal sub-segments no DOF of which moves more
  // than max_substep_ (one sub-segment when max_substep_ is infinite), so
  // that the swept hulls of straight sub-segments track the joint-space arc;
  // with moving obstacles also where another robot changes direction, so
  // that each robot moves along one straight joint-space line per query.
  void QuerySwept(const Eigen::VectorXd& x) {
    const TrajectoryLayout& layout = kin_.layout();
    const int T = layout.num_steps();
    const int K = layout.num_group_dofs();
    int num_samples = 0;
    num_inner_ = 0;
    std::vector<double> fractions;
    for (int t = 0; t + 1 < T; ++t) {
      double max_step = 0;
      for (int k = 0; k < K; ++k) {
        max_step = std::max(max_step, std::abs(x(layout.var(t + 1, k)) - x(layout.var(t, k))));
      }
      const int pieces = std::isfinite(max_substep_)
                             ? std::max(1, static_cast<int>(std::ceil(max_step / max_substep_)))
                             : 1;
      fractions.clear();
      for (int p = 1; p <= pieces; ++p) fractions.push_back(static_cast<double>(p) / pieces);
      if (moving_ != nullptr) {
        for (const MovingRobot& other : moving_->robots) {
          for (double b : other.motion.BreakpointsIn(Time(t, 0.0), Time(t, 1.0))) {
            fractions.push_back((b - moving_->start_time_s) / moving_->step_s - t);
          }
        }
        std::sort(fractions.begin(), fractions.end());
      }
      SubState from{t, 0.0, &kin_.state(t)};
      for (double f : fractions) {
        if (f <= from.f) continue;
        SubState to{t, f, f >= 1.0 ? &kin_.state(t + 1) : &InnerState(x, t, f)};
        if (f >= 1.0) to.f = 1.0;
        SweptSample& sample = NextSample(&num_samples);
        sample.from = from;
        sample.to = to;
        checker_->SweptContacts(*from.state, *to.state, swept_query_, &sample.contacts);
        AddMovingContacts(&sample);
        from = to;
        if (to.f == 1.0) break;
      }
    }
    // The rest at the goal: the last waypoint held while the others move on.
    if (moving_ != nullptr && rest_contacts_) {
      const SubState last{T - 2, 1.0, &kin_.state(T - 1)};
      const double end = Time(T - 2, 1.0);
      std::vector<double> times{end};
      for (const MovingRobot& other : moving_->robots) {
        for (double b : other.motion.BreakpointsIn(end, moving_->rest_until_s)) times.push_back(b);
      }
      times.push_back(std::max(end, moving_->rest_until_s));
      std::sort(times.begin(), times.end());
      for (size_t i = 0; i + 1 < times.size(); ++i) {
        if (times[i + 1] <= times[i]) continue;
        SweptSample& sample = NextSample(&num_samples);
        sample.from = sample.to = last;
        sample.contacts.clear();
        AddMovingContacts(&sample, times[i], times[i + 1]);
      }
    }
    num_samples_ = num_samples;
  }

  SweptSample& NextSample(int* num_samples) {
    if (*num_samples == static_cast<int>(swept_.size())) swept_.emplace_back();
    return swept_[(*num_samples)++];
  }

  // The configuration at fraction f of segment t, in inner_ (grown, never
  // shrunk: a deque keeps addresses stable).
  const kinematics::KinematicsState& InnerState(const Eigen::VectorXd& x, int t, double f) {
    const TrajectoryLayout& layout = kin_.layout();
    if (num_inner_ == static_cast<int>(inner_.size())) inner_.emplace_back(kin_.model());
    kinematics::KinematicsState& s = inner_[num_inner_++];
    q_ = kin_.state(t).q();
    for (int k = 0; k < layout.num_group_dofs(); ++k) {
      const double a = x(layout.var(t, k)), b = x(layout.var(t + 1, k));
      q_(layout.group_dofs()[k]) = a + f * (b - a);
    }
    kinematics::ForwardKinematics(kin_.model(), q_, &s);
    return s;
  }

  // The time of fraction f of segment t on the moving obstacles' schedule.
  double Time(int t, double f) const { return moving_->start_time_s + (t + f) * moving_->step_s; }

  // Appends the contacts with the other robots over the sample's interval
  // (by default its own times on the schedule).
  void AddMovingContacts(SweptSample* sample, double begin = -1, double end = -1) {
    if (moving_ == nullptr) return;
    if (begin < 0) {
      begin = Time(sample->from.t, sample->from.f);
      end = Time(sample->to.t, sample->to.f);
    }
    int first_object = 0;
    for (size_t r = 0; r < moving_->robots.size(); ++r) {
      const MovingRobot& other = moving_->robots[r];
      const kinematics::RobotModel& model = *other.geometry->model;
      kinematics::ForwardKinematics(model, other.motion.At(begin), &other_states_[r].first);
      kinematics::ForwardKinematics(model, other.motion.At(end), &other_states_[r].second);
      checker_->SweptContactsWithRobot(*sample->from.state, *sample->to.state,
                                       *other.geometry->collision, other.X_WB,
                                       other_states_[r].first, other_states_[r].second,
                                       swept_query_, first_object, &sample->contacts);
      first_object += static_cast<int>(other.geometry->collision->geometries().size());
    }
  }

  // Adds gradient_ . dq for the configuration of sub-state `s`, which is
  // (1 - f) q_t + f q_t+1, so the gradient splits between the two waypoints.
  void AddStateGradient(const SubState& s, sco::AffExpr* expr) {
    // The start is fixed (a bound), so its columns carry no information.
    if (s.f < 1.0 && s.t > 0) kin_.layout().AddGradient(s.t, (1.0 - s.f) * gradient_, expr);
    if (s.f > 0.0) kin_.layout().AddGradient(s.t + 1, s.f * gradient_, expr);
  }

  // Adds -w n' J dq for the point p_W on `link` at sub-state `s`.
  void AddPointGradient(const SubState& s, int link, const Eigen::Vector3d& p_W,
                        const Eigen::Vector3d& n_W, double w, sco::AffExpr* expr) {
    if (w == 0.0) return;
    kinematics::PointJacobian(kin_.model(), *s.state, link, p_W, J_);
    gradient_.noalias() = -w * n_W.transpose() * J_;
    AddStateGradient(s, expr);
  }

  // Adds the gradient of one body's d_arc (Eq. 27), g_W . (w_to - w_from)
  // with w the rotation of `link` at each end of the sample
  // (collision::SweptContactSide::arc_gradient_W).
  void AddArcGradient(const SweptSample& sample, int link, const Eigen::Vector3d& g_W,
                      sco::AffExpr* expr) {
    if (g_W.isZero()) return;  // no rotation, or an obstacle
    for (const auto& [s, sign] : {std::pair{&sample.from, -1.0}, std::pair{&sample.to, 1.0}}) {
      kinematics::FrameJacobian(kin_.model(), *s->state, link, J6_);
      gradient_.noalias() = sign * g_W.transpose() * J6_.topRows<3>();
      AddStateGradient(*s, expr);
    }
  }

  // Calls visit(violation, add_gradient) per contact, where violation is
  // d_safe (+ d_arc) - sd and add_gradient(expr) appends its gradient in the
  // step (that of d_arc included).
  template <typename Visit>
  void ForEachContact(Visit&& visit) {
    const int T = kin_.layout().num_steps();
    if (options_.continuous) {
      for (int i = 0; i < num_samples_; ++i) {
        const SweptSample& sample = swept_[i];
        for (const collision::SweptContact& c : sample.contacts) {
          const double violation = Margin(c.link, c.other_link) + c.arc_correction_m - c.distance_m;
          visit(violation, [&](sco::AffExpr* expr) {
            // sd ~ sd + alpha n' J(p0) dq_from + (1 - alpha) n' J(p1) dq_to (Eq. 26);
            // for a self pair B moves too, along -n.
            const double alpha = c.a.world.alpha;
            AddPointGradient(sample.from, c.link, c.a.world.p0_W, c.n_W, alpha, expr);
            AddPointGradient(sample.to, c.link, c.a.world.p1_W, c.n_W, 1 - alpha, expr);
            AddArcGradient(sample, c.link, c.a.arc_gradient_W, expr);
            if (c.other_link >= 0) {
              const double beta = c.b.world.alpha;
              AddPointGradient(sample.from, c.other_link, c.b.world.p0_W, -c.n_W, beta, expr);
              AddPointGradient(sample.to, c.other_link, c.b.world.p1_W, -c.n_W, 1 - beta, expr);
              AddArcGradient(sample, c.other_link, c.b.arc_gradient_W, expr);
            }
          });
        }
      }
    }
    if (!options_.continuous || self_query_.self) {
      for (int t = 1; t < T; ++t) {
        for (const collision::Contact& c : discrete_[t]) {
          const double violation = Margin(c.link, c.other_link) - c.distance_m;
          const SubState at{t - 1, 1.0, &kin_.state(t)};
          visit(violation, [&](sco::AffExpr* expr) {
            AddPointGradient(at, c.link, c.p_WA, c.n_W, 1.0, expr);
            if (c.other_link >= 0) AddPointGradient(at, c.other_link, c.p_WB, -c.n_W, 1.0, expr);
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
  double max_substep_;
  const MovingObstacles* moving_;  // null: a static scene
  bool rest_contacts_;
  // Per other robot: its states at the two ends of the interval queried.
  std::vector<std::pair<kinematics::KinematicsState, kinematics::KinematicsState>> other_states_;
  collision::ContactQuery query_;        // discrete mode: world and self pairs
  collision::ContactQuery swept_query_;  // continuous mode: world pairs, swept
  collision::ContactQuery self_query_;   // continuous mode: self pairs, at waypoints
  Eigen::VectorXd queried_x_;
  std::vector<std::vector<collision::Contact>> discrete_;
  std::vector<SweptSample> swept_;  // the first num_samples_ are current
  int num_samples_ = 0;
  std::deque<kinematics::KinematicsState> inner_;
  int num_inner_ = 0;  // the first num_inner_ of inner_ are current
  Eigen::MatrixXd J_;
  Eigen::MatrixXd J6_;  // FrameJacobian's: angular rows, then linear
  Eigen::RowVectorXd gradient_;
  Eigen::VectorXd q_;
};

}  // namespace

std::unique_ptr<sco::ConstraintTerm> MakeCollisionConstraint(
    const kinematics::RobotModel& model, const TrajectoryLayout& layout,
    collision::RobotCollisionChecker* checker, const CollisionOptions& options,
    std::vector<double> safety_margins_m, double max_substep, const MovingObstacles* moving,
    bool rest_contacts) {
  return std::make_unique<CollisionConstraint>(model, layout, checker, options,
                                               std::move(safety_margins_m), max_substep, moving,
                                               rest_contacts);
}

}  // namespace trajopt::planning
