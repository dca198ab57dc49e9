#pragma once
// The SCO problem of planner.h (Eq. 33) and its terms. Internal to
// engine/needle; exposed for the tests, which check each term's Jacobian
// against finite differences.
//
// All lengths here are in the optimizer's unit, kUnitM metres (cm).

#include <memory>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "engine/collision/collision_world.h"
#include "engine/needle/curve_check.h"
#include "engine/needle/kinematics.h"
#include "engine/needle/planner.h"
#include "engine/sco/problem.h"

namespace trajopt::needle {

inline constexpr double kUnitM = 0.01;  // metres per optimizer length unit

// Where one curve's variables sit in the problem.
struct CurveLayout {
  Method method = Method::kShooting;
  int num_steps = 0;
  int pose = 0;   // pose[0]; with kCollocation pose[t] starts at pose + 6 t
  int step = 0;   // Delta
  int twist = 0;  // phi_t at twist + t
  int turn = 0;   // theta_t at turn + t
};

// A curve at x: its poses, controls, and per pose t the variables its
// position p_t depends on with d p_t / d those (3 x count; with respect to
// the retraction's delta for pose blocks).
struct CurveState {
  std::vector<Eigen::Isometry3d> X;  // X_0 .. X_T
  Controls u;
  std::vector<std::vector<int>> vars;
  std::vector<Eigen::Matrix3Xd> dp;
};

// The poses of `layout` at x: read (collocation) or rolled out (shooting,
// with the exact derivatives of the rollout).
void EvaluateCurve(const CurveLayout& layout, const Eigen::VectorXd& x, CurveState* state);

// The SE(3) retraction of a pose block (X exp(delta^), se3.h RetractPose).
sco::Retraction PoseRetraction();

// One pair within d_check at some x: a step of a curve of the problem
// against an obstacle, a fixed segment or a step of another curve.
struct Contact {
  int curve = 0, step = 0;
  int other_curve = -1, other_step = 0;          // -1: an obstacle or a fixed segment
  double distance = 0;                           // signed distance of the chord hulls
  Eigen::Vector3d n = Eigen::Vector3d::UnitZ();  // unit, from the other body to the step
  double alpha = 1, other_alpha = 1;  // weights of X_step (X_other_step) in the witnesses
};

// The curves' states and contacts at the last x asked for, shared by the
// collision and clearance terms (both ask at the same x in turn).
class ContactModel {
 public:
  // `world` must outlive the model. `fixed` are segments (m) of curves
  // planned before.
  ContactModel(const collision::CollisionWorld& world, std::vector<CurveLayout> curves,
               std::vector<CurveSegment> fixed, const NeedleOptions& options);
  ~ContactModel();

  const std::vector<CurveState>& States(const Eigen::VectorXd& x);
  const std::vector<Contact>& Contacts(const Eigen::VectorXd& x);
  const std::vector<CurveLayout>& layouts() const { return layouts_; }

 private:
  struct Shapes;
  const collision::CollisionWorld* world_;
  std::vector<CurveLayout> layouts_;
  std::vector<CurveSegment> fixed_;
  double radius_ = 0, check_distance_ = 0;  // unit
  std::unique_ptr<Shapes> shapes_;
  Eigen::VectorXd states_x_, contacts_x_;
  std::vector<CurveState> states_;
  std::vector<Contact> contacts_;
  std::vector<int> pieces_;
};

// Eq. 33c: d_safe + d_arc - sd <= 0 per contact ("needle_collision").
std::unique_ptr<sco::ConstraintTerm> MakeCollisionConstraint(std::shared_ptr<ContactModel> model,
                                                             double safety_margin);
// Eq. 39: d_min + d_arc - sd <= 0 per contact ("needle_clearance").
std::unique_ptr<sco::ConstraintTerm> MakeClearanceConstraint(std::shared_ptr<ContactModel> model,
                                                             int d_min);
// Eq. 33d: pose `t` of `curve` in `zone` (unit), "needle_start" / "needle_goal".
std::unique_ptr<sco::ConstraintTerm> MakeZoneConstraint(std::shared_ptr<ContactModel> model,
                                                        int curve, int t, Zone zone,
                                                        std::string name);
// X_0's z axis within `tolerance_rad` of `direction` ("needle_direction").
std::unique_ptr<sco::ConstraintTerm> MakeDirectionConstraint(const CurveLayout& layout,
                                                             const Eigen::Vector3d& direction,
                                                             double tolerance_rad);
// Eq. 33b for every step of a collocation curve ("needle_kinematics").
std::unique_ptr<sco::ConstraintTerm> MakeKinematicsConstraint(const CurveLayout& layout);

// The problem of planner.h for `curves` (zones in metres) with curves
// planned before as `fixed`; `layouts` gets each curve's layout.
sco::Problem BuildProblem(const collision::CollisionWorld& world,
                          const std::vector<CurveSpec>& curves, const NeedleOptions& options,
                          std::vector<CurveSegment> fixed, std::vector<CurveLayout>* layouts);

// x for curves starting at X0[c] (m) with controls u[c] (m).
Eigen::VectorXd InitialValues(const sco::Problem& problem, const std::vector<CurveLayout>& layouts,
                              const std::vector<Eigen::Isometry3d>& X0_m,
                              const std::vector<Controls>& u_m);

// Sets d_min, if the problem has it, to the smallest sd - d_arc at x (at
// most its cap): the clearance constraint then holds at the start.
void InitializeClearance(sco::Problem& problem, Eigen::VectorXd* x);

}  // namespace trajopt::needle
