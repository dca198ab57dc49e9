#pragma once
// The sampling baseline of the needle benchmark, as the paper compares with
// an RRT (Sec. VIII-A, [57]): OMPL's control-based RRT (libompl-dev 1.5)
// on the needle's unicycle model, grown backwards from the target as the
// paper's RRT was. A control is a twist rate omega (rad/m) and a curvature
// kappa (drawn towards 0 when bounded: see NeedleControlSampler) held for
// 1-10 sub-steps of 1 mm; each sub-step is the stop-and-turn
// step of kinematics.h with twist omega h and turn kappa h, so the found
// path is a curve the independent check (curve_check.h) judges exactly as
// it judges the optimizer's. The state carries the turning angle so far,
// which c_max bounds (channel layouts).

#include <cstdint>
#include <optional>
#include <vector>

#include <Eigen/Core>

#include "engine/common/status.h"
#include "engine/needle/curve_check.h"
#include "engine/needle/planner.h"

namespace trajopt::bench {

struct NeedleRrtOptions {
  double time_limit_s = 5.0;
  double substep_m = 0.001;
  int max_substeps = 10;                 // per control
  double max_twist_rate_per_m = 314.16;  // pi per cm
  int start_orientations = 8;            // start states at the root
  std::uint32_t seed = 1;                // OMPL's process-global RNG, reset per plan
};

struct NeedleRrtResult {
  bool solved = false;        // RRT found an exact solution
  bool success = false;       // solved, collision-free by the check, and the goal zone reached
  needle::CurveResult curve;  // poses are the root's frame and the end only; see below
  std::vector<needle::CurveSegment> segments;  // for the curves planned after it
  double solve_time_s = 0;
};

// Grows from `root_m` (leaving along root_direction when given, else towards
// the goal zone) until a sub-step ends in `goal`; the curve's model, radius
// and safety margin are `model`'s (constant or bounded curvature, c_max).
// CurveResult holds the metrics: path length, twist cost (sum over controls
// of (omega x length)^2, the rotation each applies), clearance and
// collision_free from CheckCurve against the scene and `avoid`.
StatusOr<NeedleRrtResult> PlanNeedleRrt(const needle::NeedleScene& scene,
                                        const Eigen::Vector3d& root_m,
                                        const std::optional<Eigen::Vector3d>& root_direction,
                                        const needle::Zone& goal,
                                        const needle::NeedleOptions& model,
                                        const std::vector<needle::CurveSegment>& avoid,
                                        const NeedleRrtOptions& options);

}  // namespace trajopt::bench
