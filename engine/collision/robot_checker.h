#pragma once
// The optimizer's collision checker for one robot in one CollisionWorld
// (Sec. IV): discrete contacts at a configuration (Eq. 15-19), swept contacts
// between consecutive configurations (Eq. 20-27), and a boolean query for
// sampling planners. Link geometries are convex: primitives as themselves,
// meshes as their convex hulls.
//
// RobotCollisionModel is immutable and shared (build it once per robot);
// RobotCollisionChecker is a per-worker workspace: it reuses its buffers, so
// after warm-up the queries allocate only to grow the caller's output.
//
// Distances are raw signed distances; safety margins (d_safe, per link) are
// the planning layer's business.

#include <memory>
#include <vector>

#include <Eigen/Geometry>

#include "engine/collision/collision_world.h"
#include "engine/collision/narrowphase.h"
#include "engine/common/status.h"
#include "engine/kinematics/kinematics_state.h"
#include "engine/kinematics/robot_model.h"

namespace trajopt::collision {

class RobotCollisionModel {
 public:
  // One collision geometry of a link as a Bullet convex shape.
  struct Geometry {
    int link = -1;
    int index = -1;  // into model.links()[link].collision
    ConvexShapePtr shape;
    Eigen::Isometry3d X_LG = Eigen::Isometry3d::Identity();
    double bounding_radius_m = 0;  // about the geometry's origin (for d_arc)
  };

  // Fails (naming the link) on a degenerate link geometry. Link meshes are
  // modelled as `link_meshes` says (kAuto: the hull, or convex pieces when
  // far from convex); each piece is a Geometry of its own, with the link and
  // collision index of the mesh it belongs to.
  static StatusOr<std::shared_ptr<const RobotCollisionModel>> Build(
      std::shared_ptr<const kinematics::RobotModel> model,
      MeshModel link_meshes = MeshModel::kAuto);

  const kinematics::RobotModel& model() const { return *model_; }
  const std::vector<Geometry>& geometries() const { return geometries_; }
  // Geometry pairs (a < b) on different links whose self-collision is checked
  // (not disabled by the SRDF, not adjacent).
  const std::vector<std::pair<int, int>>& self_pairs() const { return self_pairs_; }

 private:
  RobotCollisionModel() = default;
  std::shared_ptr<const kinematics::RobotModel> model_;
  std::vector<Geometry> geometries_;
  std::vector<std::pair<int, int>> self_pairs_;
};

// The links moved by some DOF in `dofs` (e.g. a planning group's): the links
// whose contacts the optimizer can change.
std::vector<int> LinksMovedBy(const kinematics::RobotModel& model, const std::vector<int>& dofs);

// A contact between a robot link geometry (A) and an obstacle piece or another
// link geometry (B), closer than the check distance.
struct Contact {
  int link = -1;            // link of A
  int geometry = -1;        // index into model.links()[link].collision
  int object = -1;          // CollisionWorld object index of B; -1 for a self contact
  int other_link = -1;      // link of B for a self contact; -1 otherwise
  int other_geometry = -1;  // B's geometry index for a self contact
  double distance_m = 0;    // signed: negative is penetration depth
  Eigen::Vector3d p_WA = Eigen::Vector3d::Zero();  // witness on A, world
  Eigen::Vector3d p_WB = Eigen::Vector3d::Zero();  // witness on B, world
  Eigen::Vector3d n_W = Eigen::Vector3d::UnitZ();  // unit, from B to A
  Eigen::Vector3d p_LA = Eigen::Vector3d::Zero();  // witness on A in A's link frame
  // Witness on B in B's frame: the object frame, or the other link's frame.
  Eigen::Vector3d p_BB = Eigen::Vector3d::Zero();
};

// One side of a swept contact, with the support points also in the body's
// local frame (link frame; object frame for an obstacle).
struct SweptContactSide {
  SweptWitness world;  // p_W on the swept hull ~ alpha p0_W + (1 - alpha) p1_W
  Eigen::Vector3d p0_L = Eigen::Vector3d::Zero();  // p0 in the body frame at state 0
  Eigen::Vector3d p1_L = Eigen::Vector3d::Zero();  // p1 in the body frame at state 1
  // The gradient of this body's d_arc (Eq. 27) in its rotations: rotating
  // the body by small world-frame angles w0 at state 0 and w1 at state 1
  // changes d_arc by arc_gradient_W . (w1 - w0). It is r phi / 4 times the
  // world axis of the rotation from state 0 to state 1, since phi changes
  // by that axis . (w1 - w0). Zero for an obstacle.
  Eigen::Vector3d arc_gradient_W = Eigen::Vector3d::Zero();
};

// A contact between the swept hull of a link geometry between two states (A)
// and an obstacle piece or another link geometry's swept hull (B).
struct SweptContact {
  int link = -1;
  int geometry = -1;
  int object = -1;
  int other_link = -1;
  int other_geometry = -1;
  double distance_m = 0;                           // signed distance between the hulls (Eq. 21)
  Eigen::Vector3d n_W = Eigen::Vector3d::UnitZ();  // unit, from B to A
  SweptContactSide a;
  SweptContactSide b;  // an obstacle does not move: p0 = p1 = p_W, alpha = 0.5
  // Eq. 27: d_arc = r phi^2 / 8 per moving body (summed for a self pair),
  // with r the geometry's bounding radius and phi the rotation angle between
  // the two states. Require distance_m > d_safe + arc_correction_m to be
  // safe between the states; the paper ignores it (under 1 cm).
  double arc_correction_m = 0;
};

struct ContactQuery {
  // Report pairs whose signed distance is below this (d_check, > d_safe).
  double check_distance_m = 0.05;
  bool world = true;  // link vs obstacle pairs
  bool self = true;   // link vs link pairs
};

// Narrowphase work done by a checker since the last ResetStats.
struct CheckerStats {
  long long narrowphase_calls = 0;  // convex pair signed-distance computations
  long long queries = 0;            // Discrete/Swept/InCollision calls
};

class RobotCollisionChecker {
 public:
  // `world` must outlive the checker; obstacle edits in it are seen by the
  // next query. Initially every link with geometry is active.
  RobotCollisionChecker(std::shared_ptr<const RobotCollisionModel> robot,
                        const CollisionWorld* world);

  // Only pairs involving an active link are reported: active link vs
  // obstacle, and self pairs with at least one active link. Static links
  // cannot change their contacts, so the planner need not see them.
  void SetActiveLinks(const std::vector<int>& links);

  // Every reported pair with signed distance < query.check_distance_m at
  // `state`, A being the active link (the lower link index for a self pair
  // of two active links). Clears `contacts` first.
  void DiscreteContacts(const kinematics::KinematicsState& state, const ContactQuery& query,
                        std::vector<Contact>* contacts);

  // As DiscreteContacts, between the swept hulls of each link geometry from
  // state0 (time t) to state1 (time t + 1).
  void SweptContacts(const kinematics::KinematicsState& state0,
                     const kinematics::KinematicsState& state1, const ContactQuery& query,
                     std::vector<SweptContact>* contacts);

  // Appends to `contacts` the swept contacts between this robot's active
  // geometries (state0 to state1) and every geometry of another robot, whose
  // root is at X_WB in this robot's world frame and which moves from other0
  // to other1 over the same interval: the two motions happen at the same
  // time, as in a cell where robots move together. A contact's `object` is
  // first_object + the other geometry's index (other_link stays -1: only
  // this robot's side is a variable).
  void SweptContactsWithRobot(const kinematics::KinematicsState& state0,
                              const kinematics::KinematicsState& state1,
                              const RobotCollisionModel& other, const Eigen::Isometry3d& X_WB,
                              const kinematics::KinematicsState& other0,
                              const kinematics::KinematicsState& other1, const ContactQuery& query,
                              int first_object, std::vector<SweptContact>* contacts);

  // True when some reported pair (world or self) has signed distance < 0;
  // stops at the first.
  bool InCollision(const kinematics::KinematicsState& state, const ContactQuery& query = {});

  const CheckerStats& stats() const { return stats_; }
  void ResetStats() { stats_ = {}; }

 private:
  // Visits each candidate pair (AABBs within `margin`); stops when `visit`
  // returns false. Geometry poses come from `pose0`/`pose1` (equal for a
  // discrete query).
  template <typename Visit>
  void ForEachCandidate(const ContactQuery& query, double margin, Visit&& visit);
  void UpdateBoxes(const kinematics::KinematicsState& s0, const kinematics::KinematicsState& s1);

  std::shared_ptr<const RobotCollisionModel> robot_;
  const CollisionWorld* world_;
  std::vector<bool> active_link_;
  CheckerStats stats_;
  // Per geometry: world poses at the two states and the AABB of both.
  std::vector<Eigen::Isometry3d> X_WG0_, X_WG1_;
  std::vector<Eigen::Vector3d> lo_, hi_;
  std::vector<int> pieces_;  // broadphase output buffer
};

}  // namespace trajopt::collision
