#pragma once
// A robot's configuration as a function of time, as a cell sees it (a
// committed motion, a resting robot): full configurations at strictly
// increasing times, linear in joint space between them, resting at the first
// before it and at the last after it. The optimizer's moving obstacles and
// the validator's check in time both read it.

#include <vector>

#include <Eigen/Core>

#include "engine/common/status.h"

namespace trajopt {

class JointTimeline {
 public:
  // A robot resting at `q` at every time.
  static JointTimeline Resting(Eigen::VectorXd q);
  // Errors (INVALID_ARGUMENT): EMPTY_TRAJECTORY, TRAJECTORY_SIZE_MISMATCH (the
  // sizes of `positions` differ from each other or from times_s),
  // NON_FINITE_VALUE, TIMES_NOT_INCREASING.
  static StatusOr<JointTimeline> Create(std::vector<double> times_s,
                                        std::vector<Eigen::VectorXd> positions);

  // The configuration at time t (clamped to the first and last point).
  Eigen::VectorXd At(double t) const;
  // The times of points strictly inside (begin, end), in increasing order: the
  // instants where the motion changes direction.
  std::vector<double> BreakpointsIn(double begin, double end) const;

  // This motion until `t`, then `tail` from t on: a later motion that starts
  // at t from where this one is then. `tail` must start no earlier than t and
  // at this timeline's configuration at t (the caller checks that).
  JointTimeline Then(double t, const JointTimeline& tail) const;

  const std::vector<double>& times_s() const { return times_s_; }
  const std::vector<Eigen::VectorXd>& positions() const { return positions_; }
  int num_dofs() const { return static_cast<int>(positions_.front().size()); }
  double begin_s() const { return times_s_.front(); }
  double end_s() const { return times_s_.back(); }

 private:
  JointTimeline(std::vector<double> times_s, std::vector<Eigen::VectorXd> positions)
      : times_s_(std::move(times_s)), positions_(std::move(positions)) {}
  std::vector<double> times_s_;
  std::vector<Eigen::VectorXd> positions_;
};

}  // namespace trajopt
