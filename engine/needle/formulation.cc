#include "engine/needle/formulation.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <utility>

#include <BulletCollision/CollisionShapes/btSphereShape.h>
#include <fmt/format.h>

#include "engine/collision/narrowphase.h"
#include "engine/common/se3.h"

namespace trajopt::needle {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

Eigen::Isometry3d PoseAt(const Eigen::VectorXd& x, int index) {
  return PoseToIsometry(x.segment<6>(index));
}

// Adds w' dp_t of `state` to `expr`.
void AddPointTerms(const CurveState& state, int t, const Eigen::Vector3d& w, sco::AffExpr* expr) {
  const Eigen::RowVectorXd row = w.transpose() * state.dp[t];
  for (size_t i = 0; i < state.vars[t].size(); ++i) {
    if (row(i) != 0) expr->AddTerm(state.vars[t][i], row(i));
  }
}

// d_arc = theta Delta / 8 (Eq. 27 with r = Delta / theta) of step t, and its
// gradient added to `expr` times `sign`.
double ArcCorrection(const CurveLayout& layout, const CurveState& state, int t, double sign,
                     sco::AffExpr* expr) {
  const double theta = state.u.turn[t], step = state.u.step;
  if (expr != nullptr) {
    expr->AddTerm(layout.turn + t, sign * step / 8);
    expr->AddTerm(layout.step, sign * theta / 8);
  }
  return theta * step / 8;
}

// The distance between the AABBs of segments ab and cd.
double AabbGap(const Eigen::Vector3d& a, const Eigen::Vector3d& b, const Eigen::Vector3d& c,
               const Eigen::Vector3d& d) {
  return (c.cwiseMin(d) - a.cwiseMax(b))
      .cwiseMax(a.cwiseMin(b) - c.cwiseMax(d))
      .cwiseMax(0.0)
      .norm();
}

Zone ToUnit(const Zone& zone) {
  if (const auto* box = std::get_if<BoxZone>(&zone)) {
    return BoxZone{box->center_m / kUnitM, box->size_m / kUnitM};
  }
  const auto& sphere = std::get<SphereZone>(zone);
  return SphereZone{sphere.center_m / kUnitM, sphere.radius_m / kUnitM};
}

// A constraint term whose scalar functions are affine pieces built at x:
// Value reports their constants, Convexify the pieces.
class PieceConstraint : public sco::ConstraintTerm {
 public:
  PieceConstraint(std::string name, sco::ConstraintType type)
      : name_(std::move(name)), type_(type) {}
  const std::string& name() const final { return name_; }
  sco::ConstraintType type() const final { return type_; }
  void Value(const Eigen::VectorXd& x, std::vector<sco::ConstraintValue>* values) final {
    pieces_.clear();
    Build(x, /*jacobian=*/false, &pieces_);
    for (const auto& p : pieces_) values->push_back({p.coefficient, p.expr.constant});
  }
  void Convexify(const Eigen::VectorXd& x, std::vector<sco::ConstraintPiece>* pieces) final {
    Build(x, /*jacobian=*/true, pieces);
  }

 protected:
  // Appends the pieces at x; without `jacobian` only their constants matter.
  virtual void Build(const Eigen::VectorXd& x, bool jacobian,
                     std::vector<sco::ConstraintPiece>* pieces) = 0;

 private:
  std::string name_;
  sco::ConstraintType type_;
  std::vector<sco::ConstraintPiece> pieces_;
};

// The effective separation sd - d_arc(s) of a contact as an affine piece in
// the step, negated: -(sd - d_arcs) + J delta terms. Callers add their
// constant (d_safe or d_min).
sco::AffExpr NegatedSeparation(const std::vector<CurveLayout>& layouts,
                               const std::vector<CurveState>& states, const Contact& c,
                               bool jacobian) {
  sco::AffExpr expr;
  sco::AffExpr* grad = jacobian ? &expr : nullptr;
  const CurveState& s = states[c.curve];
  double value = -c.distance + ArcCorrection(layouts[c.curve], s, c.step, 1, grad);
  if (jacobian) {
    AddPointTerms(s, c.step, -c.alpha * c.n, &expr);
    AddPointTerms(s, c.step + 1, -(1 - c.alpha) * c.n, &expr);
  }
  if (c.other_curve >= 0) {
    const CurveState& o = states[c.other_curve];
    value += ArcCorrection(layouts[c.other_curve], o, c.other_step, 1, grad);
    if (jacobian) {
      AddPointTerms(o, c.other_step, c.other_alpha * c.n, &expr);
      AddPointTerms(o, c.other_step + 1, (1 - c.other_alpha) * c.n, &expr);
    }
  }
  expr.constant = value;
  return expr;
}

// Eq. 33c, d_safe - (sd - d_arc) <= 0, or with a d_min variable Eq. 39,
// d_min - (sd - d_arc) <= 0, per contact.
class SeparationConstraint final : public PieceConstraint {
 public:
  SeparationConstraint(std::string name, std::shared_ptr<ContactModel> model, double margin,
                       int d_min)
      : PieceConstraint(std::move(name), sco::ConstraintType::kInequality),
        model_(std::move(model)),
        margin_(margin),
        d_min_(d_min) {}

 private:
  void Build(const Eigen::VectorXd& x, bool jacobian,
             std::vector<sco::ConstraintPiece>* pieces) override {
    const std::vector<Contact>& contacts = model_->Contacts(x);
    const std::vector<CurveState>& states = model_->States(x);
    for (const Contact& c : contacts) {
      sco::AffExpr expr = NegatedSeparation(model_->layouts(), states, c, jacobian);
      expr.constant += d_min_ >= 0 ? x(d_min_) : margin_;
      if (jacobian && d_min_ >= 0) expr.AddTerm(d_min_, 1.0);
      pieces->push_back({1.0, std::move(expr)});
    }
  }

  std::shared_ptr<ContactModel> model_;
  double margin_;
  int d_min_;  // -1: the margin instead
};

class ZoneConstraint final : public PieceConstraint {
 public:
  ZoneConstraint(std::shared_ptr<ContactModel> model, int curve, int t, Zone zone, std::string name)
      : PieceConstraint(std::move(name), sco::ConstraintType::kInequality),
        model_(std::move(model)),
        curve_(curve),
        t_(t),
        zone_(ToUnit(zone)) {}

 private:
  void Build(const Eigen::VectorXd& x, bool jacobian,
             std::vector<sco::ConstraintPiece>* pieces) override {
    const CurveState& s = model_->States(x)[curve_];
    const Eigen::Vector3d p = s.X[t_].translation();
    if (const auto* box = std::get_if<BoxZone>(&zone_)) {
      const Eigen::Vector3d lo = box->center_m - box->size_m / 2;
      const Eigen::Vector3d hi = box->center_m + box->size_m / 2;
      for (int k = 0; k < 3; ++k) {
        for (const double sign : {-1.0, 1.0}) {  // lo - p <= 0, p - hi <= 0
          sco::AffExpr expr(sign < 0 ? lo(k) - p(k) : p(k) - hi(k));
          if (jacobian) AddPointTerms(s, t_, sign * Eigen::Vector3d::Unit(k), &expr);
          pieces->push_back({1.0, std::move(expr)});
        }
      }
      return;
    }
    const auto& sphere = std::get<SphereZone>(zone_);
    const Eigen::Vector3d offset = p - sphere.center_m;
    const double r = offset.norm();
    sco::AffExpr expr(r - sphere.radius_m);  // |p - c| - rho <= 0
    if (jacobian && r > 0) AddPointTerms(s, t_, offset / r, &expr);
    pieces->push_back({1.0, std::move(expr)});
  }

  std::shared_ptr<ContactModel> model_;
  int curve_, t_;
  Zone zone_;
};

class DirectionConstraint final : public PieceConstraint {
 public:
  DirectionConstraint(const CurveLayout& layout, const Eigen::Vector3d& direction,
                      double tolerance_rad)
      : PieceConstraint("needle_direction", sco::ConstraintType::kInequality),
        pose_(layout.pose),
        direction_(direction.normalized()),
        cos_tolerance_(std::cos(tolerance_rad)) {}

 private:
  // cos(tol) - z_0 . d <= 0, with d z_0 = -R_0 [e_z] d r (right perturbation).
  void Build(const Eigen::VectorXd& x, bool jacobian,
             std::vector<sco::ConstraintPiece>* pieces) override {
    const Eigen::Matrix3d R = PoseAt(x, pose_).linear();
    sco::AffExpr expr(cos_tolerance_ - R.col(2).dot(direction_));
    if (jacobian) {
      const Eigen::RowVector3d row = direction_.transpose() * R * Skew(Eigen::Vector3d::UnitZ());
      for (int k = 0; k < 3; ++k) expr.AddTerm(pose_ + 3 + k, row(k));
    }
    pieces->push_back({1.0, std::move(expr)});
  }

  int pose_;
  Eigen::Vector3d direction_;
  double cos_tolerance_;
};

class KinematicsConstraint final : public PieceConstraint {
 public:
  explicit KinematicsConstraint(const CurveLayout& layout)
      : PieceConstraint("needle_kinematics", sco::ConstraintType::kEquality), layout_(layout) {}

 private:
  // h_t = log((X_t exp(w_t^) exp(v_t^))^-1 X_t+1)^v (Eq. 33b). Its Jacobian
  // with respect to the 15 local variables (two pose deltas, phi_t, theta_t,
  // Delta) by central differences: se3.h has no SE(3) Jacobian of log, and
  // 30 evaluations of a 6-vector per step cost microseconds.
  void Build(const Eigen::VectorXd& x, bool jacobian,
             std::vector<sco::ConstraintPiece>* pieces) override {
    for (int t = 0; t < layout_.num_steps; ++t) {
      const int a = layout_.pose + 6 * t, b = a + 6;
      const int locals[3] = {layout_.twist + t, layout_.turn + t, layout_.step};
      auto residual = [&](const Vector6d& da, const Vector6d& db, const Eigen::Vector3d& du) {
        const Eigen::Isometry3d Xa = PoseToIsometry(RetractPose(x.segment<6>(a), da));
        const Eigen::Isometry3d Xb = PoseToIsometry(RetractPose(x.segment<6>(b), db));
        const Eigen::Isometry3d E =
            StepTransform(x(locals[0]) + du(0), x(locals[1]) + du(1), x(locals[2]) + du(2));
        return Se3Log((Xa * E).inverse() * Xb);
      };
      const Vector6d h = residual(Vector6d::Zero(), Vector6d::Zero(), Eigen::Vector3d::Zero());
      Eigen::Matrix<double, 6, 15> J = Eigen::Matrix<double, 6, 15>::Zero();
      if (jacobian) {
        constexpr double kStep = 1e-6;
        for (int j = 0; j < 15; ++j) {
          Eigen::Matrix<double, 15, 1> e = Eigen::Matrix<double, 15, 1>::Zero();
          e(j) = kStep;
          const Vector6d plus = residual(e.head<6>(), e.segment<6>(6), e.tail<3>());
          const Vector6d minus = residual(-e.head<6>(), -e.segment<6>(6), -e.tail<3>());
          J.col(j) = (plus - minus) / (2 * kStep);
        }
      }
      for (int k = 0; k < 6; ++k) {
        sco::AffExpr expr(h(k));
        if (jacobian) {
          for (int j = 0; j < 6; ++j) expr.AddTerm(a + j, J(k, j));
          for (int j = 0; j < 6; ++j) expr.AddTerm(b + j, J(k, 6 + j));
          for (int j = 0; j < 3; ++j) expr.AddTerm(locals[j], J(k, 12 + j));
        }
        pieces->push_back({1.0, std::move(expr)});
      }
    }
  }

  CurveLayout layout_;
};

}  // namespace

void EvaluateCurve(const CurveLayout& layout, const Eigen::VectorXd& x, CurveState* state) {
  const int T = layout.num_steps;
  Controls& u = state->u;
  u.step = x(layout.step);
  u.twist.assign(x.data() + layout.twist, x.data() + layout.twist + T);
  u.turn.assign(x.data() + layout.turn, x.data() + layout.turn + T);
  state->vars.assign(T + 1, {});
  state->dp.assign(T + 1, Eigen::Matrix3Xd());
  if (layout.method == Method::kCollocation) {
    state->X.clear();
    for (int t = 0; t <= T; ++t) {
      state->X.push_back(PoseAt(x, layout.pose + 6 * t));
      for (int k = 0; k < 6; ++k) state->vars[t].push_back(layout.pose + 6 * t + k);
      state->dp[t] = Eigen::Matrix3Xd::Zero(3, 6);
      state->dp[t].leftCols<3>() = state->X[t].linear();  // Eq. 36
    }
    return;
  }
  state->X = Rollout(PoseAt(x, layout.pose), u);
  const std::vector<Eigen::Isometry3d>& X = state->X;
  // Columns: pose[0] (6), Delta, phi_0..phi_T-1, theta_0..theta_T-1.
  std::vector<int> vars;
  for (int k = 0; k < 6; ++k) vars.push_back(layout.pose + k);
  vars.push_back(layout.step);
  for (int t = 0; t < T; ++t) vars.push_back(layout.twist + t);
  for (int t = 0; t < T; ++t) vars.push_back(layout.turn + t);
  std::vector<Eigen::Matrix3d> R_twisted;  // R_j exp(w_j): the frame the arc j is in
  std::vector<ArcOffset> arcs;
  for (int j = 0; j < T; ++j) {
    R_twisted.push_back(X[j].linear() * StepTransform(u.twist[j], 0, 0).linear());
    arcs.push_back(ArcOffsetOf(u.turn[j], u.step));
  }
  const Eigen::Matrix3d& R0 = X[0].linear();
  for (int k = 0; k <= T; ++k) {
    const Eigen::Vector3d p = X[k].translation();
    Eigen::Matrix3Xd J = Eigen::Matrix3Xd::Zero(3, 7 + 2 * T);
    // p_k = X_0 exp(delta^) q_k: d p_k = R_0 (dp + dr x q_k).
    J.leftCols<3>() = R0;
    J.middleCols<3>(3) = -R0 * Skew(R0.transpose() * (p - X[0].translation()));
    for (int j = 0; j < k; ++j) {
      J.col(6) += R_twisted[j] * arcs[j].da_dstep;
      // phi_j rotates everything after X_j about its z axis.
      J.col(7 + j) = X[j].linear().col(2).cross(p - X[j].translation());
      // theta_j moves the arc's end and rotates what follows about X_j+1's x axis.
      J.col(7 + T + j) = R_twisted[j] * arcs[j].da_dturn +
                         X[j + 1].linear().col(0).cross(p - X[j + 1].translation());
    }
    state->vars[k] = vars;
    state->dp[k] = std::move(J);
  }
}

sco::Retraction PoseRetraction() {
  return [](const Eigen::Ref<const Eigen::VectorXd>& x, const Eigen::Ref<const Eigen::VectorXd>& d,
            Eigen::Ref<Eigen::VectorXd> out) { out = RetractPose(x, d); };
}

struct ContactModel::Shapes {
  btSphereShape ball;
  std::vector<std::unique_ptr<btSphereShape>> fixed;  // per fixed segment, its radius
  explicit Shapes(double radius_m) : ball(radius_m) {}
};

ContactModel::ContactModel(const collision::CollisionWorld& world, std::vector<CurveLayout> curves,
                           std::vector<CurveSegment> fixed, const NeedleOptions& options)
    : world_(&world),
      layouts_(std::move(curves)),
      fixed_(std::move(fixed)),
      radius_(options.radius_m / kUnitM),
      check_distance_(options.check_distance_m / kUnitM),
      shapes_(std::make_unique<Shapes>(options.radius_m)) {
  for (const CurveSegment& s : fixed_) {
    shapes_->fixed.push_back(std::make_unique<btSphereShape>(s.radius_m));
  }
}

ContactModel::~ContactModel() = default;

const std::vector<CurveState>& ContactModel::States(const Eigen::VectorXd& x) {
  if (states_x_.size() == x.size() && states_x_ == x) return states_;
  states_.resize(layouts_.size());
  for (size_t c = 0; c < layouts_.size(); ++c) EvaluateCurve(layouts_[c], x, &states_[c]);
  states_x_ = x;
  return states_;
}

const std::vector<Contact>& ContactModel::Contacts(const Eigen::VectorXd& x) {
  if (contacts_x_.size() == x.size() && contacts_x_ == x) return contacts_;
  const std::vector<CurveState>& states = States(x);
  contacts_.clear();
  const double d_check_m = check_distance_ * kUnitM;
  auto translation = [](const Eigen::Vector3d& p_m) {
    return Eigen::Isometry3d(Eigen::Translation3d(p_m));
  };
  auto add = [&](int c, int t, int oc, int ot, const collision::SweptDistanceResult& r) {
    contacts_.push_back({c, t, oc, ot, r.distance / kUnitM, r.n_W, r.a.alpha, r.b.alpha});
  };
  for (size_t c = 0; c < layouts_.size(); ++c) {
    const CurveState& s = states[c];
    for (int t = 0; t < layouts_[c].num_steps; ++t) {
      const Eigen::Vector3d a = s.X[t].translation() * kUnitM;
      const Eigen::Vector3d b = s.X[t + 1].translation() * kUnitM;
      const Eigen::Isometry3d Xa = translation(a), Xb = translation(b);
      // Per obstacle its closest piece (sd to a mesh is the min over its triangles).
      world_->PiecesNear(a.cwiseMin(b), a.cwiseMax(b), d_check_m + radius_ * kUnitM, &pieces_);
      std::map<int, collision::SweptDistanceResult> closest;
      for (const int i : pieces_) {
        const collision::CollisionWorld::Piece& piece = world_->piece(i);
        if (!piece.shape) continue;
        const Eigen::Isometry3d& X_WO = world_->X_WO(piece.object);
        const collision::SweptDistanceResult r = collision::SweptSignedDistance(
            shapes_->ball, Xa, Xb, *piece.shape, X_WO, X_WO, d_check_m);
        if (r.distance >= d_check_m) continue;
        auto [it, added] = closest.emplace(piece.object, r);
        if (!added && r.distance < it->second.distance) it->second = r;
      }
      for (const auto& [object, r] : closest) add(static_cast<int>(c), t, -1, 0, r);
      for (size_t f = 0; f < fixed_.size(); ++f) {
        // Chord AABBs farther apart than d_check + both radii cannot be closer.
        const Eigen::Vector3d& fa = fixed_[f].a_m;
        const Eigen::Vector3d& fb = fixed_[f].b_m;
        if (AabbGap(a, b, fa, fb) > d_check_m + radius_ * kUnitM + fixed_[f].radius_m) continue;
        const collision::SweptDistanceResult r = collision::SweptSignedDistance(
            shapes_->ball, Xa, Xb, *shapes_->fixed[f], translation(fixed_[f].a_m),
            translation(fixed_[f].b_m), d_check_m);
        if (r.distance < d_check_m) add(static_cast<int>(c), t, -1, 0, r);
      }
      for (size_t oc = c + 1; oc < layouts_.size(); ++oc) {
        const CurveState& o = states[oc];
        for (int ot = 0; ot < layouts_[oc].num_steps; ++ot) {
          const Eigen::Vector3d oa = o.X[ot].translation() * kUnitM;
          const Eigen::Vector3d ob = o.X[ot + 1].translation() * kUnitM;
          if (AabbGap(a, b, oa, ob) > d_check_m + 2 * radius_ * kUnitM) continue;
          const collision::SweptDistanceResult r = collision::SweptSignedDistance(
              shapes_->ball, Xa, Xb, shapes_->ball, translation(oa), translation(ob), d_check_m);
          if (r.distance < d_check_m) add(static_cast<int>(c), t, static_cast<int>(oc), ot, r);
        }
      }
    }
  }
  contacts_x_ = x;
  return contacts_;
}

std::unique_ptr<sco::ConstraintTerm> MakeCollisionConstraint(std::shared_ptr<ContactModel> model,
                                                             double safety_margin) {
  return std::make_unique<SeparationConstraint>("needle_collision", std::move(model), safety_margin,
                                                -1);
}

std::unique_ptr<sco::ConstraintTerm> MakeClearanceConstraint(std::shared_ptr<ContactModel> model,
                                                             int d_min) {
  return std::make_unique<SeparationConstraint>("needle_clearance", std::move(model), 0.0, d_min);
}

std::unique_ptr<sco::ConstraintTerm> MakeZoneConstraint(std::shared_ptr<ContactModel> model,
                                                        int curve, int t, Zone zone,
                                                        std::string name) {
  return std::make_unique<ZoneConstraint>(std::move(model), curve, t, std::move(zone),
                                          std::move(name));
}

std::unique_ptr<sco::ConstraintTerm> MakeDirectionConstraint(const CurveLayout& layout,
                                                             const Eigen::Vector3d& direction,
                                                             double tolerance_rad) {
  return std::make_unique<DirectionConstraint>(layout, direction, tolerance_rad);
}

std::unique_ptr<sco::ConstraintTerm> MakeKinematicsConstraint(const CurveLayout& layout) {
  return std::make_unique<KinematicsConstraint>(layout);
}

sco::Problem BuildProblem(const collision::CollisionWorld& world,
                          const std::vector<CurveSpec>& curves, const NeedleOptions& options,
                          std::vector<CurveSegment> fixed, std::vector<CurveLayout>* layouts) {
  const int T = options.num_steps;
  const double kappa = options.max_curvature_per_m * kUnitM;  // per unit
  sco::Problem problem;
  layouts->clear();
  for (size_t c = 0; c < curves.size(); ++c) {
    CurveLayout l;
    l.method = options.method;
    l.num_steps = T;
    const int poses = options.method == Method::kCollocation ? T + 1 : 1;
    for (int t = 0; t < poses; ++t) {
      const int index =
          problem.AddVariables(fmt::format("curve[{}].pose[{}]", c, t), 6, PoseRetraction());
      if (t == 0) l.pose = index;
    }
    l.step = problem.AddVariables(fmt::format("curve[{}].step", c), 1,
                                  Eigen::VectorXd::Constant(1, options.min_step_m / kUnitM),
                                  Eigen::VectorXd::Constant(1, options.max_step_m / kUnitM));
    l.twist = problem.AddVariables(fmt::format("curve[{}].twist", c), T,
                                   Eigen::VectorXd::Constant(T, -M_PI),
                                   Eigen::VectorXd::Constant(T, M_PI));
    l.turn = problem.AddVariables(fmt::format("curve[{}].turn", c), T, Eigen::VectorXd::Zero(T),
                                  Eigen::VectorXd::Constant(T, kInf));
    sco::AffExpr total(-options.max_total_curvature_rad);
    for (int t = 0; t < T; ++t) {
      sco::AffExpr turn;  // theta_t - kappa_max Delta (33f)
      turn.AddTerm(l.turn + t, 1.0);
      turn.AddTerm(l.step, -kappa);
      problem.AddLinearConstraint(std::move(turn), options.constant_curvature
                                                       ? sco::ConstraintType::kEquality
                                                       : sco::ConstraintType::kInequality);
      total.AddTerm(l.turn + t, 1.0);
      sco::AffExpr twist;
      twist.AddTerm(l.twist + t, 1.0);
      problem.AddSquaredCost(options.twist_weight, twist);  // alpha_phi phi_t^2 (37)
    }
    if (std::isfinite(options.max_total_curvature_rad)) {
      problem.AddLinearConstraint(std::move(total), sco::ConstraintType::kInequality);  // (33g)
    }
    sco::AffExpr length;  // alpha_Delta T Delta (37)
    length.AddTerm(l.step, options.length_weight * T);
    problem.AddLinearCost(length);
    layouts->push_back(l);
  }
  auto model = std::make_shared<ContactModel>(world, *layouts, std::move(fixed), options);
  for (size_t c = 0; c < curves.size(); ++c) {
    const CurveLayout& l = (*layouts)[c];
    const int ci = static_cast<int>(c);
    problem.AddConstraint(MakeZoneConstraint(model, ci, 0, curves[c].start, "needle_start"));
    problem.AddConstraint(MakeZoneConstraint(model, ci, T, curves[c].goal, "needle_goal"));
    if (curves[c].start_direction) {
      problem.AddConstraint(MakeDirectionConstraint(l, *curves[c].start_direction,
                                                    curves[c].start_direction_tolerance_rad));
    }
    if (l.method == Method::kCollocation) problem.AddConstraint(MakeKinematicsConstraint(l));
  }
  problem.AddConstraint(MakeCollisionConstraint(model, options.safety_margin_m / kUnitM));
  if (options.clearance_weight > 0) {
    const int d_min =
        problem.AddVariables("d_min", 1, Eigen::VectorXd::Constant(1, -kInf),
                             Eigen::VectorXd::Constant(1, options.check_distance_m / kUnitM));
    sco::AffExpr cost;  // -alpha_O d_min (39)
    cost.AddTerm(d_min, -options.clearance_weight);
    problem.AddLinearCost(cost);
    problem.AddConstraint(MakeClearanceConstraint(model, d_min));
  }
  return problem;
}

Eigen::VectorXd InitialValues(const sco::Problem& problem, const std::vector<CurveLayout>& layouts,
                              const std::vector<Eigen::Isometry3d>& X0_m,
                              const std::vector<Controls>& u_m) {
  Eigen::VectorXd x = Eigen::VectorXd::Zero(problem.num_variables());
  for (size_t c = 0; c < layouts.size(); ++c) {
    const CurveLayout& l = layouts[c];
    Eigen::Isometry3d X0 = X0_m[c];
    X0.translation() /= kUnitM;
    Controls u = u_m[c];
    u.step /= kUnitM;
    const std::vector<Eigen::Isometry3d> X = Rollout(X0, u);
    const int poses = l.method == Method::kCollocation ? l.num_steps + 1 : 1;
    for (int t = 0; t < poses; ++t) x.segment<6>(l.pose + 6 * t) = IsometryToPose(X[t]);
    x(l.step) = u.step;
    for (int t = 0; t < l.num_steps; ++t) {
      x(l.twist + t) = u.twist[t];
      x(l.turn + t) = u.turn[t];
    }
  }
  return x;
}

void InitializeClearance(sco::Problem& problem, Eigen::VectorXd* x) {
  for (const sco::VariableBlock& block : problem.blocks()) {
    if (block.name != "d_min") continue;
    (*x)(block.offset) = 0;
    double largest = -kInf;  // of sd - d_arc - 0, negated
    for (const auto& term : problem.constraints()) {
      if (term->name() != "needle_clearance") continue;
      std::vector<sco::ConstraintValue> values;
      term->Value(*x, &values);
      for (const auto& v : values) largest = std::max(largest, v.value);
    }
    (*x)(block.offset) = std::min(problem.upper()(block.offset), -largest);
  }
}

}  // namespace trajopt::needle
