#include "engine/qp/interior_point_solver.h"

#include <algorithm>
#include <cmath>

#include <fmt/format.h>

#include "engine/qp/kkt_system.h"
#include "engine/qp/presolve.h"
#include "engine/qp/sparse_products.h"

namespace trajopt::qp {
namespace {

using Eigen::VectorXd;
// Duals (or primal) beyond this magnitude are tested as infeasibility rays.
constexpr double kRayMagnitude = 1e4;

// The largest step in (0, 1] keeping v + a dv >= 0, for v > 0 with its
// reciprocals `inv_v`: the smallest -dv_i / v_i, inverted, bounds it.
double MaxStep(const VectorXd& inv_v, const VectorXd& dv) {
  if (dv.size() == 0) return 1.0;
  const double rate = -(dv.cwiseProduct(inv_v).minCoeff());
  return rate > 1.0 ? 1.0 / rate : 1.0;
}

}  // namespace

Status Validate(const InteriorPointSettings& s) {
  auto bad = [](const char* field, double value, const char* rule) {
    return InvalidArgument(
        "INVALID_QP_SETTINGS",
        fmt::format("InteriorPointSettings.{} = {}; must be {}", field, value, rule));
  };
  if (!(s.step_to_boundary > 0 && s.step_to_boundary < 1)) {
    return bad("step_to_boundary", s.step_to_boundary, "in (0, 1)");
  }
  if (!(s.primal_regularization >= 0)) {
    return bad("primal_regularization", s.primal_regularization, ">= 0");
  }
  if (!(s.dual_regularization > 0)) return bad("dual_regularization", s.dual_regularization, "> 0");
  if (!(s.eps_infeasible > 0)) return bad("eps_infeasible", s.eps_infeasible, "> 0");
  if (!(s.restart_mu_fraction >= 0 && s.restart_mu_fraction < 1)) {
    return bad("restart_mu_fraction", s.restart_mu_fraction, "in [0, 1)");
  }
  if (!(s.max_band_fill >= 0)) return bad("max_band_fill", s.max_band_fill, ">= 0");
  return absl::OkStatus();
}

struct InteriorPointSolver::Impl {
  explicit Impl(const InteriorPointSettings& s) : ip_settings(s) {}

  const InteriorPointSettings ip_settings;
  QpSettings settings;  // of the last Setup
  Presolve presolve;
  KktSystem kkt;

  // A point of the Newton iteration, over the split problem.
  struct Point {
    VectorXd x, y, s, z;
  };
  Point restart;  // see InteriorPointSettings::restart_mu_fraction
  bool have_restart = false;

  // CVXOPT's starting point; false when its factorization fails.
  bool ColdStart(Point* p);
  // Newton steps from `p` to the tolerances (or a certificate, or the
  // iteration limit, a failed factorization or an iterate that is not
  // finite: kIterationLimit), adding them to `iterations`; with
  // `store_restart`, records the restart point.
  QpStatus Newton(Point* p, bool store_restart, int* iterations);
  void Run(QpSolution* solution);
};

bool InteriorPointSolver::Impl::ColdStart(Point* p) {
  const SplitQp& qp = presolve.split();
  const int nf = qp.num_free;
  // As CVXOPT's coneqp: the solution of the W = I system minimizes
  // 0.5 x'Px + q'x + 0.5 |Gx - h|^2 subject to Ex = b, and z = Gx - h then
  // balances the cost gradient (Px + q + E'y + G'z = 0), so the duals start
  // at the scale of the costs (the l1 penalties of SCO reach 1e5) instead of
  // climbing there over many Newton steps. s = -z; each is shifted into the
  // positive orthant when it is not strictly inside.
  const int me = static_cast<int>(qp.E.rows());
  if (!kkt.Factorize(qp, VectorXd::Ones(qp.G.rows()))) return false;
  VectorXd base(nf + me);
  base.head(nf) = -qp.q;
  base.tail(me) = qp.b;
  VectorXd v, Gx;
  kkt.Solve(qp, base, -qp.h, &v, &Gx);
  p->x = v.head(nf);
  p->y = v.tail(me);
  p->z = Gx - qp.h;
  p->s = -p->z;
  auto shift_inside = [](VectorXd* v) {
    if (v->size() == 0) return;
    const double t = -v->minCoeff();
    if (t >= -1e-8 * std::max(1.0, InfNorm(*v))) v->array() += 1.0 + t;
  };
  shift_inside(&p->s);
  shift_inside(&p->z);
  return true;
}

QpStatus InteriorPointSolver::Impl::Newton(Point* p, bool store_restart, int* iterations) {
  const SplitQp& qp = presolve.split();
  const int nf = qp.num_free;
  const int me = static_cast<int>(qp.E.rows());
  const int mi = static_cast<int>(qp.G.rows());
  VectorXd &x = p->x, &y = p->y, &s = p->s, &z = p->z;
  const double q_norm = InfNorm(qp.q);
  const double h_norm = std::max(InfNorm(qp.h), InfNorm(qp.b));
  double restart_mu = 0;  // store_restart: the first iterate below it is the restart point
  // The step's vectors, allocated once per call.
  VectorXd Px(nf), Gx(mi), Gtz(nf), Ety(nf), r_d(nf), r_e(me), r_i(mi), w(mi), inv_s(mi), inv_z(mi);
  VectorXd base(nf + me), c_over_s(mi), wr(mi), scratch(mi), v(nf + me), dz(mi), ds(mi), Gdx(mi);
  // G x is carried along with x (G x + a G dx, G dx from the direction);
  // the rounding this adds is ~1e-16 of |G x| per step.
  MultiplyOuter(qp.Gr, x, nullptr, Gx.data());
  for (int k = 0;; ++k) {
    MultiplyOuter(qp.P, x, nullptr, Px.data());
    MultiplyOuter(qp.E, y, nullptr, Ety.data());
    MultiplyOuter(qp.Er, x, nullptr, r_e.data());
    r_e -= qp.b;
    r_i = Gx + s - qp.h;
    const double sz_sum = s.dot(z);
    const double mu = mi > 0 ? sz_sum / mi : 0.0;
    if (store_restart) {
      if (k == 0) {
        restart_mu = ip_settings.restart_mu_fraction * mu;
      } else if (!have_restart && mu < restart_mu) {
        restart = *p;
        have_restart = true;
      }
    }
    const double max_complementarity = mi > 0 ? s.cwiseProduct(z).maxCoeff() : 0.0;
    const double objective = 0.5 * x.dot(Px) + qp.q.dot(x) + qp.objective_offset;
    // A step that overflowed (data near 1e300) leaves no iterate to go on from.
    if (!std::isfinite(objective) || !std::isfinite(sz_sum)) return QpStatus::kIterationLimit;
    // The residuals' norms are taken only once the gap is met, which on the
    // benchmark QPs is the last test to pass: eight passes over the vectors
    // saved in most steps, and the dual residual's product G'z (the
    // direction does not need it).
    auto dual_ok = [&] {
      MultiplyOuter(qp.G, z, nullptr, Gtz.data());
      r_d = Px + qp.q + Ety + Gtz;
      const double scale = std::max({q_norm, InfNorm(Px), InfNorm(Gtz), InfNorm(Ety)});
      return InfNorm(r_d) <= settings.eps_abs + settings.eps_rel * scale;
    };
    auto primal_ok = [&] {
      const double scale = std::max({h_norm, InfNorm(Gx), InfNorm(s)});
      return std::max(InfNorm(r_e), InfNorm(r_i)) <= settings.eps_abs + settings.eps_rel * scale;
    };
    const bool gap_ok = max_complementarity <=
                        settings.eps_abs + settings.eps_rel * std::max(1.0, std::abs(objective));
    if (gap_ok && dual_ok() && primal_ok()) return QpStatus::kSolved;
    // Infeasibility rays: growing duals with G'z + E'y ~ 0 and h'z + b'y < 0
    // (primal), or a growing x with Px ~ 0, q'x < 0, Ex ~ 0, Gx <= 0 (dual).
    const double dual_size = std::max(InfNorm(z), InfNorm(y));
    if (dual_size > kRayMagnitude) {
      const double tol = ip_settings.eps_infeasible * dual_size;
      MultiplyOuter(qp.G, z, nullptr, Gtz.data());
      if (InfNorm(Gtz + Ety) <= tol && qp.h.dot(z) + qp.b.dot(y) < -tol) {
        return QpStatus::kPrimalInfeasible;
      }
    }
    const double x_size = InfNorm(x);
    if (x_size > kRayMagnitude) {
      const double tol = ip_settings.eps_infeasible * x_size;
      if (InfNorm(Px) <= tol && qp.q.dot(x) < -tol && InfNorm(r_e + qp.b) <= tol &&
          (mi == 0 || Gx.maxCoeff() <= tol)) {
        return QpStatus::kDualInfeasible;
      }
    }
    if (k == settings.max_iterations) return QpStatus::kIterationLimit;

    inv_s = s.cwiseInverse();
    inv_z = z.cwiseInverse();
    w = z.cwiseProduct(inv_s);
    if (!kkt.Factorize(qp, w)) return QpStatus::kIterationLimit;
    // The direction for the complementarity target s z + c: dx, dy in v,
    // ds = -(r_i + G dx) and dz = W (r_i + G dx) - z - c / s. The
    // right-hand side -r_d - G'(W r_i - z - c / s) is
    // base - G'(W r_i - c / s), where base = G'z - r_d = -(P x + q + E'y)
    // (and -r_e for the equality rows) is the same for the predictor (c = 0)
    // and the corrector.
    base.head(nf) = -(Px + qp.q + Ety);
    base.tail(me) = -r_e;
    wr = w.cwiseProduct(r_i);
    auto direction = [&](bool corrector) {
      if (corrector) scratch = wr - c_over_s;
      kkt.Solve(qp, base, corrector ? scratch : wr, &v, &Gdx);
      ds = -(r_i + Gdx);
      dz = -w.cwiseProduct(ds) - z;
      if (corrector) dz -= c_over_s;
    };
    // Predictor (affine scaling), then Mehrotra's centring corrector with
    // c = ds dz - sigma mu.
    direction(false);
    double a_aff = std::min(MaxStep(inv_s, ds), MaxStep(inv_z, dz));
    double sigma = 0.0;
    if (mi > 0) {
      const double mu_aff = (s + a_aff * ds).dot(z + a_aff * dz) / mi;
      sigma = std::pow(mu_aff / mu, 3);
      c_over_s = (ds.cwiseProduct(dz).array() - sigma * mu) * inv_s.array();
      direction(true);
    }
    const double a = std::min(
        1.0, ip_settings.step_to_boundary * std::min(MaxStep(inv_s, ds), MaxStep(inv_z, dz)));
    x += a * v.head(nf);
    Gx += a * Gdx;
    y += a * v.tail(me);
    z += a * dz;
    s += a * ds;
    ++*iterations;
  }
}

void InteriorPointSolver::Impl::Run(QpSolution* solution) {
  QpSolution& sol = *solution;
  sol = QpSolution{};
  const bool same_rows = presolve.Split();
  if (!same_rows) kkt.Analyze(presolve.split(), ip_settings);
  Point p;
  if (same_rows && have_restart) {
    p = restart;
    sol.status = Newton(&p, /*store_restart=*/false, &sol.iterations);
  }
  if (sol.status != QpStatus::kSolved) {
    have_restart = false;
    if (ColdStart(&p)) {
      sol.status = Newton(&p, ip_settings.restart_mu_fraction > 0, &sol.iterations);
    } else {  // no Newton step was possible: report x = 0 at the iteration limit
      const SplitQp& qp = presolve.split();
      const Eigen::Index mi = qp.G.rows();
      p = Point{VectorXd::Zero(qp.num_free), VectorXd::Zero(qp.E.rows()), VectorXd::Zero(mi),
                VectorXd::Zero(mi)};
    }
  }
  presolve.Postsolve(p.x, p.y, p.z, &sol);
}

InteriorPointSolver::InteriorPointSolver(const InteriorPointSettings& settings)
    : impl_(std::make_unique<Impl>(settings)) {}
InteriorPointSolver::~InteriorPointSolver() = default;
InteriorPointSolver::InteriorPointSolver(InteriorPointSolver&&) noexcept = default;
InteriorPointSolver& InteriorPointSolver::operator=(InteriorPointSolver&&) noexcept = default;

Status InteriorPointSolver::DoSetup(const QpProblem& problem, const QpSettings& settings) {
  TRAJOPT_RETURN_IF_ERROR(Validate(impl_->ip_settings));
  impl_->settings = settings;
  impl_->presolve.Reset(problem);
  return absl::OkStatus();
}

void InteriorPointSolver::DoUpdateBounds(const VectorXd& l, const VectorXd& u) {
  impl_->presolve.SetBounds(l, u);
}

void InteriorPointSolver::DoSolve(QpSolution* solution) { impl_->Run(solution); }

}  // namespace trajopt::qp
