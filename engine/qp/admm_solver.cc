#include "engine/qp/admm_solver.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include <fmt/format.h>
#include <Eigen/SparseCholesky>

namespace trajopt::qp {
namespace {

using Clock = std::chrono::steady_clock;
using Eigen::VectorXd;

constexpr double kInf = std::numeric_limits<double>::infinity();
// Ruiz norms are clipped to this range so that empty or huge rows/columns do
// not produce extreme scalings (OSQP's MIN_SCALING/MAX_SCALING).
constexpr double kMinScaling = 1e-4;
constexpr double kMaxScaling = 1e4;
constexpr double kRhoMin = 1e-6;
constexpr double kRhoMax = 1e6;
// Equality rows get a stiffer rho (OSQP's RHO_EQ_OVER_RHO_INEQ).
constexpr double kRhoEqualityFactor = 1e3;
// A certificate is only tested when the iterate delta is not round-off.
constexpr double kCertificateMinNorm = 1e-12;

enum class RowKind { kInequality, kEquality, kFree };

double ClipScaling(double norm) {
  if (norm < kMinScaling) return 1.0;
  return std::min(norm, kMaxScaling);
}

double InfNorm(const VectorXd& v) { return v.size() == 0 ? 0.0 : v.lpNorm<Eigen::Infinity>(); }

// Column-wise inf-norms of a column-major sparse matrix.
VectorXd ColumnInfNorms(const SparseMatrix& M) {
  VectorXd norms = VectorXd::Zero(M.cols());
  for (int j = 0; j < M.outerSize(); ++j) {
    for (SparseMatrix::InnerIterator it(M, j); it; ++it) {
      norms[j] = std::max(norms[j], std::abs(it.value()));
    }
  }
  return norms;
}

VectorXd RowInfNorms(const SparseMatrix& M) {
  VectorXd norms = VectorXd::Zero(M.rows());
  for (int j = 0; j < M.outerSize(); ++j) {
    for (SparseMatrix::InnerIterator it(M, j); it; ++it) {
      norms[it.row()] = std::max(norms[it.row()], std::abs(it.value()));
    }
  }
  return norms;
}

bool SamePattern(const SparseMatrix& a, const SparseMatrix& b) {
  if (a.rows() != b.rows() || a.cols() != b.cols() || a.nonZeros() != b.nonZeros()) return false;
  return std::equal(a.outerIndexPtr(), a.outerIndexPtr() + a.outerSize() + 1, b.outerIndexPtr()) &&
         std::equal(a.innerIndexPtr(), a.innerIndexPtr() + a.nonZeros(), b.innerIndexPtr());
}

}  // namespace

const char* ToString(QpStatus status) {
  switch (status) {
    case QpStatus::kSolved:
      return "solved";
    case QpStatus::kPrimalInfeasible:
      return "primal infeasible";
    case QpStatus::kDualInfeasible:
      return "dual infeasible";
    case QpStatus::kIterationLimit:
      return "iteration limit";
  }
  return "unknown";
}

Status Validate(const AdmmSettings& s) {
  auto bad = [](const char* field, double value, const char* rule) {
    return InvalidArgument("INVALID_QP_SETTINGS",
                           fmt::format("AdmmSettings.{} = {}; must be {}", field, value, rule));
  };
  if (!(s.rho > 0)) return bad("rho", s.rho, "> 0");
  if (!(s.sigma > 0)) return bad("sigma", s.sigma, "> 0");
  if (!(s.alpha > 0 && s.alpha < 2)) return bad("alpha", s.alpha, "in (0, 2)");
  if (!(s.eps_abs >= 0)) return bad("eps_abs", s.eps_abs, ">= 0");
  if (!(s.eps_rel >= 0)) return bad("eps_rel", s.eps_rel, ">= 0");
  if (!(s.eps_abs > 0 || s.eps_rel > 0)) return bad("eps_abs", s.eps_abs, "> 0 when eps_rel = 0");
  if (!(s.eps_primal_infeasible > 0)) {
    return bad("eps_primal_infeasible", s.eps_primal_infeasible, "> 0");
  }
  if (!(s.eps_dual_infeasible > 0)) return bad("eps_dual_infeasible", s.eps_dual_infeasible, "> 0");
  if (s.max_iterations < 0) return bad("max_iterations", s.max_iterations, ">= 0");
  if (s.check_interval < 1) return bad("check_interval", s.check_interval, ">= 1");
  if (!(s.adaptive_rho_tolerance >= 1)) {
    return bad("adaptive_rho_tolerance", s.adaptive_rho_tolerance, ">= 1");
  }
  if (s.adaptive_rho_interval < 1) {
    return bad("adaptive_rho_interval", s.adaptive_rho_interval, ">= 1");
  }
  if (s.scaling_iterations < 0) return bad("scaling_iterations", s.scaling_iterations, ">= 0");
  if (!(s.polish_tolerance_factor >= 1)) {
    return bad("polish_tolerance_factor", s.polish_tolerance_factor, ">= 1");
  }
  if (!(s.polish_delta > 0)) return bad("polish_delta", s.polish_delta, "> 0");
  if (s.polish_active_set_rounds < 0) {
    return bad("polish_active_set_rounds", s.polish_active_set_rounds, ">= 0");
  }
  if (s.polish_refine_iterations < 0) {
    return bad("polish_refine_iterations", s.polish_refine_iterations, ">= 0");
  }
  return absl::OkStatus();
}

struct AdmmSolver::Impl {
  AdmmSettings settings;
  bool ready = false;
  int n = 0;
  int m = 0;

  // Scaled data: Ps = c D P D (full symmetric), qs = c D q, As = E A D,
  // ls = E l, us = E u. Iterates xs, zs, ys live in the scaled space:
  // x = D xs, z = E^-1 zs, y = E ys / c.
  SparseMatrix Ps, As, At;
  VectorXd qs, ls, us;
  VectorXd D, E, Dinv, Einv;
  double c = 1.0;

  std::vector<RowKind> kinds;
  double rho = 0.1;
  VectorXd rho_vec, rho_inv;

  // Reduced system K = Ps + sigma I + As' diag(rho) As, upper triangle read.
  SparseMatrix K;
  Eigen::SimplicialLDLT<SparseMatrix, Eigen::Upper> ldlt;
  bool analyzed = false;

  VectorXd xs, zs, ys;
  // Work vectors, allocated once per Setup.
  VectorXd rhs, x_tilde, z_tilde, z_hat, x_prev, y_prev, Ax, Px, Aty;

  // Last active set polishing was tried on (1 lower, 2 upper, 0 inactive).
  std::vector<char> polish_tried;
  Eigen::SimplicialLDLT<SparseMatrix, Eigen::Upper> polish_ldlt;

  QpSolution solution;

  void Scale(const QpProblem& problem);
  void SetRho(double new_rho);
  void Factorize();
  void ClassifyRows();
  void SetScaledBounds(const VectorXd& l, const VectorXd& u);

  struct Residuals {
    double primal = 0, dual = 0, eps_primal = 0, eps_dual = 0;
    // Scaled-space relative residuals, for rho adaptation.
    double primal_scaled_rel = 0, dual_scaled_rel = 0;
  };
  Residuals ComputeResiduals(const VectorXd& x, const VectorXd& z, const VectorXd& y);
  bool PrimalInfeasible(const VectorXd& dy);
  bool DualInfeasible(const VectorXd& dx);
  bool SolveActiveSet(const std::vector<char>& active, VectorXd* x, VectorXd* y);
  bool Polish(const Residuals& admm);
  void Unscale(QpStatus status, const Residuals& r);
  void RunAdmm();
};

void AdmmSolver::Impl::Scale(const QpProblem& problem) {
  // Full symmetric P from its upper triangle.
  SparseMatrix upper = problem.P.triangularView<Eigen::Upper>();
  SparseMatrix strict = problem.P.triangularView<Eigen::StrictlyUpper>();
  Ps = upper + SparseMatrix(strict.transpose());
  Ps.makeCompressed();
  As = problem.A;
  As.makeCompressed();
  qs = problem.q;
  D = VectorXd::Ones(n);
  E = VectorXd::Ones(m);
  c = 1.0;
  for (int iter = 0; iter < settings.scaling_iterations; ++iter) {
    VectorXd dx = ColumnInfNorms(Ps).cwiseMax(ColumnInfNorms(As));
    VectorXd dz = RowInfNorms(As);
    for (int j = 0; j < n; ++j) dx[j] = 1.0 / std::sqrt(ClipScaling(dx[j]));
    for (int i = 0; i < m; ++i) dz[i] = 1.0 / std::sqrt(ClipScaling(dz[i]));
    Ps = dx.asDiagonal() * Ps * dx.asDiagonal();
    As = dz.asDiagonal() * As * dx.asDiagonal();
    qs = dx.cwiseProduct(qs);
    D = D.cwiseProduct(dx);
    E = E.cwiseProduct(dz);
    // Cost scaling keeps the objective gradient O(1).
    const VectorXd pnorms = ColumnInfNorms(Ps);
    const double mean_p = n > 0 ? pnorms.mean() : 0.0;
    const double gamma = 1.0 / ClipScaling(std::max(mean_p, InfNorm(qs)));
    Ps *= gamma;
    qs *= gamma;
    c *= gamma;
  }
  Dinv = D.cwiseInverse();
  Einv = E.cwiseInverse();
  At = As.transpose();
  At.makeCompressed();
}

void AdmmSolver::Impl::ClassifyRows() {
  kinds.assign(m, RowKind::kInequality);
  for (int i = 0; i < m; ++i) {
    if (ls[i] == -kInf && us[i] == kInf) {
      kinds[i] = RowKind::kFree;
    } else if (us[i] - ls[i] <= 1e-12 * std::max(1.0, std::abs(us[i]))) {
      kinds[i] = RowKind::kEquality;
    }
  }
}

void AdmmSolver::Impl::SetScaledBounds(const VectorXd& l, const VectorXd& u) {
  ls = E.cwiseProduct(l);
  us = E.cwiseProduct(u);
}

void AdmmSolver::Impl::SetRho(double new_rho) {
  rho = std::clamp(new_rho, kRhoMin, kRhoMax);
  rho_vec.resize(m);
  for (int i = 0; i < m; ++i) {
    switch (kinds[i]) {
      case RowKind::kInequality:
        rho_vec[i] = rho;
        break;
      case RowKind::kEquality:
        rho_vec[i] = kRhoEqualityFactor * rho;
        break;
      case RowKind::kFree:
        rho_vec[i] = kRhoMin;
        break;
    }
  }
  rho_inv = rho_vec.cwiseInverse();
}

void AdmmSolver::Impl::Factorize() {
  SparseMatrix sigma_i(n, n);
  sigma_i.setIdentity();
  sigma_i *= settings.sigma;
  SparseMatrix AtRA = At * rho_vec.asDiagonal() * As;
  SparseMatrix next = SparseMatrix(Ps + sigma_i + AtRA).triangularView<Eigen::Upper>();
  next.makeCompressed();
  if (!analyzed || !SamePattern(next, K)) {
    ldlt.analyzePattern(next);
    analyzed = true;
  }
  K = std::move(next);
  ldlt.factorize(K);
}

AdmmSolver::Impl::Residuals AdmmSolver::Impl::ComputeResiduals(const VectorXd& x, const VectorXd& z,
                                                               const VectorXd& y) {
  Residuals r;
  Ax.noalias() = As * x;
  Px.noalias() = Ps * x;
  Aty.noalias() = At * y;
  const VectorXd prim_scaled = Ax - z;
  const VectorXd dual_scaled = Px + qs + Aty;
  r.primal = m > 0 ? InfNorm(Einv.cwiseProduct(prim_scaled)) : 0.0;
  r.dual = InfNorm(Dinv.cwiseProduct(dual_scaled)) / c;
  const double ax_norm = m > 0 ? InfNorm(Einv.cwiseProduct(Ax)) : 0.0;
  const double z_norm = m > 0 ? InfNorm(Einv.cwiseProduct(z)) : 0.0;
  const double px_norm = InfNorm(Dinv.cwiseProduct(Px)) / c;
  const double aty_norm = InfNorm(Dinv.cwiseProduct(Aty)) / c;
  const double q_norm = InfNorm(Dinv.cwiseProduct(qs)) / c;
  r.eps_primal = settings.eps_abs + settings.eps_rel * std::max(ax_norm, z_norm);
  r.eps_dual = settings.eps_abs + settings.eps_rel * std::max({px_norm, aty_norm, q_norm});
  const double prim_den = std::max(InfNorm(Ax), InfNorm(z));
  const double dual_den = std::max({InfNorm(Px), InfNorm(Aty), InfNorm(qs)});
  r.primal_scaled_rel = InfNorm(prim_scaled) / (prim_den + 1e-30);
  r.dual_scaled_rel = InfNorm(dual_scaled) / (dual_den + 1e-30);
  return r;
}

bool AdmmSolver::Impl::PrimalInfeasible(const VectorXd& dy_in) {
  if (m == 0) return false;
  // Project dy onto the polar of the recession cone of [l, u]: a component
  // may only be positive where u is finite and negative where l is finite.
  VectorXd dy = dy_in;
  for (int i = 0; i < m; ++i) {
    if (us[i] == kInf) dy[i] = std::min(dy[i], 0.0);
    if (ls[i] == -kInf) dy[i] = std::max(dy[i], 0.0);
  }
  const double norm = InfNorm(E.cwiseProduct(dy));
  if (norm < kCertificateMinNorm) return false;
  const double tol = settings.eps_primal_infeasible * norm;
  double support = 0.0;
  for (int i = 0; i < m; ++i) {
    if (dy[i] > 0) support += us[i] * dy[i];
    if (dy[i] < 0) support += ls[i] * dy[i];
  }
  if (!(support < -tol)) return false;
  const VectorXd Atdy = At * dy;
  return InfNorm(Dinv.cwiseProduct(Atdy)) <= tol;
}

bool AdmmSolver::Impl::DualInfeasible(const VectorXd& dx) {
  const double norm = InfNorm(D.cwiseProduct(dx));
  if (norm < kCertificateMinNorm) return false;
  const double tol = settings.eps_dual_infeasible * norm;
  if (!(qs.dot(dx) < -c * tol)) return false;
  const VectorXd Pdx = Ps * dx;
  if (InfNorm(Dinv.cwiseProduct(Pdx)) > c * tol) return false;
  const VectorXd Adx = As * dx;
  for (int i = 0; i < m; ++i) {
    const double v = Einv[i] * Adx[i];
    if (us[i] < kInf && v > tol) return false;
    if (ls[i] > -kInf && v < -tol) return false;
  }
  return true;
}

bool AdmmSolver::Impl::SolveActiveSet(const std::vector<char>& active, VectorXd* x, VectorXd* y) {
  std::vector<int> rows;
  for (int i = 0; i < m; ++i) {
    if (active[i] != 0) rows.push_back(i);
  }
  const int na = static_cast<int>(rows.size());
  // KKT [Ps + delta I, Aa'; Aa, -delta I] (upper triangle) and the exact one.
  std::vector<Eigen::Triplet<double>> triplets;
  triplets.reserve(Ps.nonZeros() + 2 * (n + na) + As.nonZeros());
  for (int j = 0; j < n; ++j) {
    for (SparseMatrix::InnerIterator it(Ps, j); it; ++it) {
      if (it.row() <= j) triplets.emplace_back(it.row(), j, it.value());
    }
  }
  for (int k = 0; k < na; ++k) {
    for (SparseMatrix::InnerIterator it(At, rows[k]); it; ++it) {
      triplets.emplace_back(it.row(), n + k, it.value());
    }
  }
  const size_t exact_size = triplets.size();
  SparseMatrix K0(n + na, n + na);
  K0.setFromTriplets(triplets.begin(), triplets.end());
  for (int j = 0; j < n; ++j) triplets.emplace_back(j, j, settings.polish_delta);
  for (int k = 0; k < na; ++k) triplets.emplace_back(n + k, n + k, -settings.polish_delta);
  SparseMatrix Kd(n + na, n + na);
  Kd.setFromTriplets(triplets.begin(), triplets.end());
  (void)exact_size;
  polish_ldlt.compute(Kd);
  if (polish_ldlt.info() != Eigen::Success) return false;
  VectorXd b(n + na);
  b.head(n) = -qs;
  for (int k = 0; k < na; ++k) b[n + k] = active[rows[k]] == 1 ? ls[rows[k]] : us[rows[k]];
  VectorXd sol = polish_ldlt.solve(b);
  for (int it = 0; it < settings.polish_refine_iterations; ++it) {
    const VectorXd resid = b - K0.selfadjointView<Eigen::Upper>() * sol;
    sol += polish_ldlt.solve(resid);
  }
  if (!sol.allFinite()) return false;
  *x = sol.head(n);
  y->setZero(m);
  for (int k = 0; k < na; ++k) (*y)[rows[k]] = sol[n + k];
  return true;
}

bool AdmmSolver::Impl::Polish(const Residuals& admm) {
  // Active set guess from the ADMM iterate (OSQP): lower if z - l < -y,
  // upper if u - z < y; equality rows are always active.
  std::vector<char> active(m, 0);
  for (int i = 0; i < m; ++i) {
    if (kinds[i] == RowKind::kEquality || zs[i] - ls[i] < -ys[i]) {
      active[i] = 1;
    } else if (us[i] - zs[i] < ys[i]) {
      active[i] = 2;
    }
  }
  if (active == polish_tried) return false;
  polish_tried = active;
  // Primal-dual active set corrections (Hintermueller, Ito, Kunisch 2002):
  // the same rule applied to the polished (Ax, y) until it is a fixed point,
  // which is exactly a KKT point. Repairs a guess from an inaccurate ADMM
  // iterate in a few direct solves.
  VectorXd x, y;
  for (int round = 0;; ++round) {
    if (!SolveActiveSet(active, &x, &y)) return false;
    if (round == settings.polish_active_set_rounds) break;
    const VectorXd Axp = As * x;
    std::vector<char> next(m, 0);
    for (int i = 0; i < m; ++i) {
      if (kinds[i] == RowKind::kEquality || (ls[i] > -kInf && y[i] + (Axp[i] - ls[i]) < 0)) {
        next[i] = 1;
      } else if (us[i] < kInf && y[i] + (Axp[i] - us[i]) > 0) {
        next[i] = 2;
      }
    }
    if (next == active) break;
    active = std::move(next);
  }
  // Dual signs: y <= 0 on lower-active rows, y >= 0 on upper-active rows
  // (equality rows take either sign). A wrong sign means a wrong active set.
  const double sign_tol = admm.eps_dual;
  for (int i = 0; i < m; ++i) {
    if (active[i] == 0 || kinds[i] == RowKind::kEquality) continue;
    const double y_unscaled = E[i] * y[i] / c;
    if (active[i] == 1 && y_unscaled > sign_tol) return false;
    if (active[i] == 2 && y_unscaled < -sign_tol) return false;
  }
  const VectorXd Axp = As * x;
  const VectorXd z = Axp.cwiseMax(ls).cwiseMin(us);
  const Residuals r = ComputeResiduals(x, z, y);
  if (r.primal > r.eps_primal || r.dual > r.eps_dual) return false;
  xs = x;
  zs = z;
  ys = y;
  solution.polished = true;
  Unscale(QpStatus::kSolved, r);
  return true;
}

void AdmmSolver::Impl::Unscale(QpStatus status, const Residuals& r) {
  solution.status = status;
  solution.primal_residual = r.primal;
  solution.dual_residual = r.dual;
  solution.rho = rho;
  switch (status) {
    case QpStatus::kPrimalInfeasible:
      solution.x = D.cwiseProduct(xs);
      solution.y = E.cwiseProduct(ys - y_prev) / c;
      solution.objective = std::numeric_limits<double>::quiet_NaN();
      return;
    case QpStatus::kDualInfeasible:
      solution.x = D.cwiseProduct(xs - x_prev);
      solution.y = E.cwiseProduct(ys) / c;
      solution.objective = -kInf;
      return;
    case QpStatus::kSolved:
    case QpStatus::kIterationLimit:
      solution.x = D.cwiseProduct(xs);
      solution.y = E.cwiseProduct(ys) / c;
      solution.objective = status == QpStatus::kSolved ? (0.5 * xs.dot(Ps * xs) + qs.dot(xs)) / c
                                                       : std::numeric_limits<double>::quiet_NaN();
      return;
  }
}

void AdmmSolver::Impl::RunAdmm() {
  const double alpha = settings.alpha;
  const double sigma = settings.sigma;
  polish_tried.clear();
  solution.polished = false;
  solution.refactorizations = 0;
  int since_rho_update = 0;
  // Polishing is also tried at iterations 25, 50, 100, ... whatever the
  // residuals: the active-set corrections often finish a slow ADMM run.
  int next_polish = 25;
  Residuals r;
  for (int k = 1; k <= settings.max_iterations; ++k) {
    x_prev = xs;
    y_prev = ys;
    // x-update: solve K x~ = sigma x - q + A'(rho z - y).
    rhs = sigma * xs - qs;
    rhs.noalias() += At * (rho_vec.cwiseProduct(zs) - ys);
    x_tilde = ldlt.solve(rhs);
    z_tilde.noalias() = As * x_tilde;
    xs = alpha * x_tilde + (1.0 - alpha) * x_prev;
    z_hat = alpha * z_tilde + (1.0 - alpha) * zs;
    zs = (z_hat + rho_inv.cwiseProduct(ys)).cwiseMax(ls).cwiseMin(us);
    ys += rho_vec.cwiseProduct(z_hat - zs);
    solution.iterations = k;
    ++since_rho_update;

    if (k % settings.check_interval != 0 && k != settings.max_iterations) continue;
    r = ComputeResiduals(xs, zs, ys);
    const bool converged = r.primal <= r.eps_primal && r.dual <= r.eps_dual;
    const bool near = r.primal <= settings.polish_tolerance_factor * r.eps_primal &&
                      r.dual <= settings.polish_tolerance_factor * r.eps_dual;
    if (settings.polish && (near || k >= next_polish)) {
      if (k >= next_polish) next_polish *= 2;
      if (Polish(r)) return;
    }
    if (converged) {
      Unscale(QpStatus::kSolved, r);
      return;
    }
    if (PrimalInfeasible(ys - y_prev)) {
      Unscale(QpStatus::kPrimalInfeasible, r);
      return;
    }
    if (DualInfeasible(xs - x_prev)) {
      Unscale(QpStatus::kDualInfeasible, r);
      return;
    }
    if (settings.adaptive_rho && since_rho_update >= settings.adaptive_rho_interval) {
      const double ratio = r.primal_scaled_rel / (r.dual_scaled_rel + 1e-30);
      const double new_rho = std::clamp(rho * std::sqrt(ratio), kRhoMin, kRhoMax);
      if (new_rho > rho * settings.adaptive_rho_tolerance ||
          new_rho < rho / settings.adaptive_rho_tolerance) {
        SetRho(new_rho);
        Factorize();
        ++solution.refactorizations;
      }
      since_rho_update = 0;
    }
  }
  if (settings.max_iterations == 0) r = ComputeResiduals(xs, zs, ys);
  Unscale(QpStatus::kIterationLimit, r);
}

AdmmSolver::AdmmSolver() : impl_(std::make_unique<Impl>()) {}
AdmmSolver::~AdmmSolver() = default;
AdmmSolver::AdmmSolver(AdmmSolver&&) noexcept = default;
AdmmSolver& AdmmSolver::operator=(AdmmSolver&&) noexcept = default;

Status AdmmSolver::Setup(const QpProblem& problem, const AdmmSettings& settings) {
  TRAJOPT_RETURN_IF_ERROR(Validate(settings));
  TRAJOPT_RETURN_IF_ERROR(Validate(problem));
  const auto start = Clock::now();
  Impl& s = *impl_;
  s.ready = false;
  s.settings = settings;
  s.n = problem.num_variables();
  s.m = problem.num_constraints();
  s.Scale(problem);
  s.SetScaledBounds(problem.l, problem.u);
  s.ClassifyRows();
  s.SetRho(settings.rho);
  s.Factorize();
  if (s.ldlt.info() != Eigen::Success) {
    return FailedPrecondition("QP_FACTORIZATION_FAILED",
                              "AdmmSolver::Setup: the KKT system could not be factorized "
                              "(is P positive semidefinite?)");
  }
  s.xs = VectorXd::Zero(s.n);
  s.zs = VectorXd::Zero(s.m);
  s.ys = VectorXd::Zero(s.m);
  s.solution = QpSolution{};
  s.solution.setup_time = Clock::now() - start;
  s.ready = true;
  return absl::OkStatus();
}

Status AdmmSolver::UpdateBounds(const Eigen::VectorXd& l, const Eigen::VectorXd& u) {
  Impl& s = *impl_;
  if (!s.ready) return FailedPrecondition("QP_NOT_SET_UP", "AdmmSolver::UpdateBounds before Setup");
  if (l.size() != s.m || u.size() != s.m) {
    return InvalidArgument("INVALID_QP", fmt::format("AdmmSolver::UpdateBounds: l, u have sizes "
                                                     "{}, {}; must be {}",
                                                     l.size(), u.size(), s.m));
  }
  for (int i = 0; i < s.m; ++i) {
    if (std::isnan(l[i]) || std::isnan(u[i]) || l[i] > u[i] || l[i] == kInf || u[i] == -kInf) {
      return InvalidArgument(
          "INVALID_QP",
          fmt::format("AdmmSolver::UpdateBounds: l[{}] = {}, u[{}] = {}", i, l[i], i, u[i]));
    }
  }
  s.SetScaledBounds(l, u);
  return absl::OkStatus();
}

Status AdmmSolver::UpdateLinearCost(const Eigen::VectorXd& q) {
  Impl& s = *impl_;
  if (!s.ready) {
    return FailedPrecondition("QP_NOT_SET_UP", "AdmmSolver::UpdateLinearCost before Setup");
  }
  if (q.size() != s.n || !q.allFinite()) {
    return InvalidArgument("INVALID_QP",
                           fmt::format("AdmmSolver::UpdateLinearCost: q has size {} (must be {}) "
                                       "or a non-finite entry",
                                       q.size(), s.n));
  }
  s.qs = s.c * s.D.cwiseProduct(q);
  return absl::OkStatus();
}

Status AdmmSolver::WarmStart(const Eigen::VectorXd& x, const Eigen::VectorXd& y) {
  Impl& s = *impl_;
  if (!s.ready) return FailedPrecondition("QP_NOT_SET_UP", "AdmmSolver::WarmStart before Setup");
  if (x.size() != s.n || (y.size() != 0 && y.size() != s.m)) {
    return InvalidArgument("INVALID_QP",
                           fmt::format("AdmmSolver::WarmStart: x, y have sizes {}, {}; must be "
                                       "{}, {} (or 0)",
                                       x.size(), y.size(), s.n, s.m));
  }
  s.xs = s.Dinv.cwiseProduct(x);
  s.zs = s.As * s.xs;
  s.ys = y.size() == 0 ? VectorXd::Zero(s.m) : VectorXd(s.c * s.Einv.cwiseProduct(y));
  return absl::OkStatus();
}

const QpSolution& AdmmSolver::Solve() {
  Impl& s = *impl_;
  if (!s.ready) {
    s.solution = QpSolution{};
    return s.solution;
  }
  const auto start = Clock::now();
  s.RunAdmm();
  s.solution.solve_time = Clock::now() - start;
  return s.solution;
}

const QpSolution& AdmmSolver::solution() const { return impl_->solution; }

StatusOr<QpSolution> SolveQp(const QpProblem& problem, const AdmmSettings& settings) {
  AdmmSolver solver;
  TRAJOPT_RETURN_IF_ERROR(solver.Setup(problem, settings));
  return solver.Solve();
}

}  // namespace trajopt::qp
