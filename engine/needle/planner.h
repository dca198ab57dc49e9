#pragma once
// Curvature-constrained planning in SE(3) (Schulman et al. IJRR 2014, Sec.
// VIII, Eq. 33) on the SCO engine: bevel-tip needles (constant curvature)
// and brachytherapy channel layouts (bounded curvature, bounded total
// curvature).
//
// A curve is T steps of the stop-and-turn model (kinematics.h). Its
// variables are the poses X_t as SE(3) blocks (retracted as X exp(delta^),
// engine/common/se3.h), one step length Delta and the controls phi_t,
// theta_t = kappa_t Delta. With kShooting only X_0 is a variable and the
// other poses are the rollout of the controls; with kCollocation every X_t
// is one, tied to the next by the log-map constraint (33b).
//
// Constraints: X_0 and X_T in their zones (33d), -pi <= phi_t <= pi (33e),
// theta_t = kappa_max Delta or 0 <= theta_t <= kappa_max Delta (33f), sum
// theta_t <= c_max (33g, the total turning angle), and every step's swept
// ball (the hull of the tip ball at X_t and X_t+1) at least d_safe + d_arc
// from each obstacle and from the other curves (33c), linearized along the
// contact normal (Eq. 35-36). Costs (Eq. 37-39): alpha_Delta T Delta +
// alpha_phi sum phi_t^2 - alpha_O d_min with d_min <= every signed distance
// within d_check.
//
// Inside the optimizer lengths are in centimetres (the paper's unit): one
// trust region box then moves positions and angles by like amounts, and the
// cost weights mean what the paper's do. The API is in metres.
//
// The answer's `collision_free` is not the optimizer's: curve_check.h
// advances along the exact arcs against the scene's original meshes with FCL.

#include <cstdint>
#include <limits>
#include <memory>
#include <optional>
#include <string>
#include <variant>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "engine/collision/collision_world.h"
#include "engine/collision/scene.h"
#include "engine/collision/validator.h"
#include "engine/common/status.h"
#include "engine/sco/optimizer.h"

namespace trajopt::needle {

// An axis-aligned box in the world frame.
struct BoxZone {
  Eigen::Vector3d center_m = Eigen::Vector3d::Zero();
  Eigen::Vector3d size_m = Eigen::Vector3d::Zero();  // full side lengths
};

struct SphereZone {
  Eigen::Vector3d center_m = Eigen::Vector3d::Zero();
  double radius_m = 0;
};

using Zone = std::variant<BoxZone, SphereZone>;

// The distance (m) from p_W to `zone` (0 inside).
double ZoneDistance(const Zone& zone, const Eigen::Vector3d& p_W);

// One needle or channel: where its first and last poses must be. A needle
// goes from the entry zone to the target; a channel is planned backwards,
// from its target to the implant's base (the paper's choice: the larger
// zone is the easier end constraint under shooting).
struct CurveSpec {
  Zone start;  // X_0's position
  Zone goal;   // X_T's position
  // When set (unit): X_0's z axis, the direction the curve leaves X_0 in,
  // within start_direction_tolerance_rad of it (a channel's tip direction
  // at its target: the catheter arrives along -direction).
  std::optional<Eigen::Vector3d> start_direction;
  double start_direction_tolerance_rad = 0.1;
};

enum class Method {
  kShooting,     // X_0 and controls are variables; poses are their rollout
  kCollocation,  // every pose is a variable; Eq. 33b ties them
};

struct NeedleOptions {
  Method method = Method::kShooting;
  int num_steps = 10;  // T
  // kappa_max (1/m): the paper's 0.125 /cm for needles, 1 /cm for channels.
  double max_curvature_per_m = 12.5;
  // True: kappa_t = kappa_max (bevel-tip needles); false: 0 <= kappa_t <= kappa_max.
  bool constant_curvature = true;
  // c_max of Eq. 33g: sum over steps of kappa_t Delta (rad); the paper's
  // channels 1.57. Infinity: no such constraint.
  double max_total_curvature_rad = std::numeric_limits<double>::infinity();
  double min_step_m = 0.002;  // bounds of Delta
  double max_step_m = 0.03;
  // The curve's cross-section: a ball of this radius swept along it.
  double radius_m = 0.0005;
  double safety_margin_m = 0.001;  // d_safe
  // d_check: pairs closer than this are linearized; also caps d_min.
  double check_distance_m = 0.015;
  // Cost weights alpha_Delta (per cm of length), alpha_phi (per rad^2), alpha_O (per cm).
  double length_weight = 1;
  double twist_weight = 1;
  double clearance_weight = 1;
  // Initializations tried until one succeeds (the paper's up to 5 reruns);
  // after the first each is perturbed with a generator seeded by `seed`.
  int max_attempts = 5;
  std::uint64_t seed = 1;
  // The SCO settings for each attempt (needle defaults: see DefaultScoOptions).
  sco::ScoOptions sco;

  NeedleOptions();
};

// Needle defaults of the SCO settings (trust region in cm and rad).
sco::ScoOptions DefaultScoOptions();

// Checks options and specs. INVALID_ARGUMENT naming the field:
// INVALID_NEEDLE_OPTION ("options.num_steps" ...), INVALID_ZONE
// ("curves[1].goal"), INVALID_DIRECTION ("curves[0].start_direction"),
// NO_CURVES ("curves"), and Validate(ScoOptions)'s reason for "options.sco".
Status ValidateNeedleRequest(const std::vector<CurveSpec>& curves, const NeedleOptions& options);

// A planned curve: the rollout of its controls (whatever the method), so
// that what is reported is what the needle would do.
struct CurveResult {
  std::vector<Eigen::Isometry3d> poses;  // X_0 .. X_T (m)
  double step_m = 0;
  std::vector<double> twist_rad;        // phi_t
  std::vector<double> curvature_per_m;  // kappa_t
  double path_length_m = 0;             // T Delta
  double twist_cost = 0;                // sum phi_t^2 (Eq. 37)
  double total_curvature_rad = 0;       // sum kappa_t Delta
  // A certified lower bound on the distance between the curve's ball and
  // every obstacle and every other curve (curve_check.h).
  double clearance_m = 0;
  std::string nearest;          // the obstacle (or "curve[i]") the clearance is to
  bool collision_free = false;  // the independent check
  // X_0 in its zone (and along start_direction), X_T in its zone, to the SCO
  // constraint tolerance (2e-6 m with the defaults).
  bool start_reached = false;
  bool goal_reached = false;
  bool within_limits = false;  // curvature, total curvature, twist, step bounds
  bool success = false;        // all four above
};

struct NeedlePlan {
  std::vector<CurveResult> curves;
  bool success = false;  // every curve succeeded
  int attempts = 0;      // initializations optimized (summed over sequential plans)
  sco::Termination termination = sco::Termination::kIterationLimit;  // of the last attempt
  std::string message;
  int sco_iterations = 0;  // over all attempts
};

// A scene prepared once for many plans: the optimizer's Bullet world and the
// independent checker's FCL scene, read-only and shared.
struct NeedleScene {
  collision::Scene scene;
  std::shared_ptr<const collision::CollisionWorld> world;
  std::shared_ptr<const collision::ValidatorScene> validator;
};
// Errors of collision::ValidateScene.
StatusOr<NeedleScene> PrepareScene(collision::Scene scene);

// Plans `curves` jointly in one problem, mutually apart and apart from
// `avoid` (curves planned before, obstacles now). One curve: a single
// needle; several with bounded curvature: a channel layout.
//
// Each attempt starts every curve from one candidate: for a needle the
// constant-curvature arc through the target from 4 entry points under 8
// rolls about the chord, for a channel with a start direction the turn at
// kappa_max towards a point of its goal zone and then a straight run; of a
// curve's candidates the first that comes within 2 d_safe of nothing (by the
// FCL scene and `avoid`), else the least close, is taken. The first attempt
// uses the zones' centres first; later ones draw the points at random. An
// attempt succeeds when every curve's CurveResult::success holds; the plan
// is the first success or the last attempt.
StatusOr<NeedlePlan> PlanJointly(const NeedleScene& scene, const std::vector<CurveSpec>& curves,
                                 const NeedleOptions& options,
                                 const std::vector<CurveResult>& avoid = {});

// Plans `curves` one after another, each avoiding those before it (the
// paper's multiple needles). Stops at the first failure.
StatusOr<NeedlePlan> PlanSequentially(const NeedleScene& scene,
                                      const std::vector<CurveSpec>& curves,
                                      const NeedleOptions& options);

}  // namespace trajopt::needle
