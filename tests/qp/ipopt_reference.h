#pragma once
// Ipopt (coinor-libipopt-dev) as an independent reference QP solver for the
// tests only: an interior point method sharing no code with the ADMM solver.

#include <Eigen/Core>

#include "engine/qp/qp_problem.h"

namespace trajopt::qp::testing {

struct IpoptResult {
  enum class Outcome { kOptimal, kInfeasible, kOther };
  Outcome outcome = Outcome::kOther;
  int status = 0;  // Ipopt's ApplicationReturnStatus
  Eigen::VectorXd x;
  double objective = 0.0;
};

IpoptResult SolveWithIpopt(const QpProblem& problem);

}  // namespace trajopt::qp::testing
