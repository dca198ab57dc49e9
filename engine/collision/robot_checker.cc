#include "engine/collision/robot_checker.h"

#include <algorithm>
#include <cmath>
#include <utility>

#include <fmt/format.h>

namespace trajopt::collision {
namespace {

bool BoxesWithin(const Eigen::Vector3d& lo_a, const Eigen::Vector3d& hi_a,
                 const Eigen::Vector3d& lo_b, const Eigen::Vector3d& hi_b, double margin) {
  return ((lo_a.array() - margin) <= hi_b.array()).all() &&
         ((lo_b.array() - margin) <= hi_a.array()).all();
}

// Eq. 27 for one body: r phi^2 / 8, phi the angle between the two
// orientations, and its gradient (SweptContactSide::arc_gradient_W). With
// R0' R1 = exp(phi u), rotating pose 1 by w1 multiplies it by exp(R1' w1) on
// the right, which changes phi by u . R1' w1 = (R0 u) . w1 (u is R0' R1's
// own axis, so R1 u = R0 u); pose 0 by w0, by -(R0 u) . w0.
struct Arc {
  double correction_m = 0;
  Eigen::Vector3d gradient_W = Eigen::Vector3d::Zero();
};
Arc ArcCorrection(const Eigen::Isometry3d& X0, const Eigen::Isometry3d& X1, double r) {
  const Eigen::AngleAxisd rotation(X0.linear().transpose() * X1.linear());
  const double phi = rotation.angle();
  return {r * phi * phi / 8, (r * phi / 4) * (X0.linear() * rotation.axis())};
}

}  // namespace

StatusOr<std::shared_ptr<const RobotCollisionModel>> RobotCollisionModel::Build(
    std::shared_ptr<const kinematics::RobotModel> model, MeshModel link_meshes) {
  std::shared_ptr<RobotCollisionModel> robot(new RobotCollisionModel());
  const auto& links = model->links();
  for (int l = 0; l < static_cast<int>(links.size()); ++l) {
    for (int i = 0; i < static_cast<int>(links[l].collision.size()); ++i) {
      const kinematics::CollisionGeometry& source = links[l].collision[i];
      const std::string what = fmt::format("link '{}' collision #{}", links[l].name, i);
      TRAJOPT_RETURN_IF_ERROR(ValidatePose(source.X_LG, what));
      TRAJOPT_ASSIGN_OR_RETURN(std::vector<ConvexShapePtr> pieces,
                               MakeConvexPieces(source.shape, MeshUse::kHull, what, link_meshes));
      for (ConvexShapePtr& piece : pieces) {
        robot->geometries_.push_back(Geometry{.link = l,
                                              .index = i,
                                              .shape = std::move(piece),
                                              .X_LG = source.X_LG,
                                              .bounding_radius_m = BoundingRadius(source.shape)});
      }
    }
  }
  const int n = static_cast<int>(robot->geometries_.size());
  for (int a = 0; a < n; ++a) {
    for (int b = a + 1; b < n; ++b) {
      const int la = robot->geometries_[a].link;
      const int lb = robot->geometries_[b].link;
      if (la != lb && !model->SelfCollisionDisabled(la, lb)) robot->self_pairs_.emplace_back(a, b);
    }
  }
  robot->model_ = std::move(model);
  return std::shared_ptr<const RobotCollisionModel>(std::move(robot));
}

std::vector<int> LinksMovedBy(const kinematics::RobotModel& model, const std::vector<int>& dofs) {
  std::vector<int> links;
  for (int l = 0; l < static_cast<int>(model.links().size()); ++l) {
    const std::vector<int>& support = model.supporting_dofs(l);
    const bool moved = std::any_of(dofs.begin(), dofs.end(), [&](int dof) {
      return std::find(support.begin(), support.end(), dof) != support.end();
    });
    if (moved) links.push_back(l);
  }
  return links;
}

RobotCollisionChecker::RobotCollisionChecker(std::shared_ptr<const RobotCollisionModel> robot,
                                             const CollisionWorld* world)
    : robot_(std::move(robot)), world_(world) {
  active_link_.assign(robot_->model().links().size(), true);
  const size_t n = robot_->geometries().size();
  X_WG0_.resize(n);
  X_WG1_.resize(n);
  lo_.resize(n);
  hi_.resize(n);
}

void RobotCollisionChecker::SetActiveLinks(const std::vector<int>& links) {
  active_link_.assign(robot_->model().links().size(), false);
  for (int l : links) active_link_[l] = true;
}

namespace {

// The AABB of a shape's swept hull between two poses (the union of both boxes).
void SweptBox(const btConvexShape& shape, const Eigen::Isometry3d& X0, const Eigen::Isometry3d& X1,
              Eigen::Vector3d* lo, Eigen::Vector3d* hi) {
  btVector3 lo0, hi0, lo1, hi1;
  shape.getAabb(ToBt(X0), lo0, hi0);
  shape.getAabb(ToBt(X1), lo1, hi1);
  lo0.setMin(lo1);
  hi0.setMax(hi1);
  *lo = ToEigen(lo0);
  *hi = ToEigen(hi0);
}

}  // namespace

void RobotCollisionChecker::UpdateBoxes(const kinematics::KinematicsState& s0,
                                        const kinematics::KinematicsState& s1) {
  const auto& geometries = robot_->geometries();
  for (size_t g = 0; g < geometries.size(); ++g) {
    const auto& geometry = geometries[g];
    X_WG0_[g] = s0.X_WL(geometry.link) * geometry.X_LG;
    X_WG1_[g] = s1.X_WL(geometry.link) * geometry.X_LG;
    SweptBox(*geometry.shape, X_WG0_[g], X_WG1_[g], &lo_[g], &hi_[g]);
  }
}

template <typename Visit>
void RobotCollisionChecker::ForEachCandidate(const ContactQuery& query, double margin,
                                             Visit&& visit) {
  ++stats_.queries;
  const auto& geometries = robot_->geometries();
  if (query.world) {
    for (int g = 0; g < static_cast<int>(geometries.size()); ++g) {
      if (!active_link_[geometries[g].link]) continue;
      world_->PiecesNear(lo_[g], hi_[g], margin, &pieces_);
      for (int piece : pieces_) {
        ++stats_.narrowphase_calls;
        if (!visit(g, piece, -1)) return;
      }
    }
  }
  if (query.self) {
    for (auto [a, b] : robot_->self_pairs()) {
      const bool active_a = active_link_[geometries[a].link];
      const bool active_b = active_link_[geometries[b].link];
      if (!active_a && !active_b) continue;
      if (!BoxesWithin(lo_[a], hi_[a], lo_[b], hi_[b], margin)) continue;
      ++stats_.narrowphase_calls;
      if (!(active_a ? visit(a, -1, b) : visit(b, -1, a))) return;
    }
  }
}

void RobotCollisionChecker::DiscreteContacts(const kinematics::KinematicsState& state,
                                             const ContactQuery& query,
                                             std::vector<Contact>* contacts) {
  contacts->clear();
  UpdateBoxes(state, state);
  const auto& geometries = robot_->geometries();
  ForEachCandidate(query, query.check_distance_m, [&](int g, int piece, int h) {
    const auto& a = geometries[g];
    Contact c;
    c.link = a.link;
    c.geometry = a.index;
    SignedDistanceResult r;
    Eigen::Isometry3d X_WB;
    if (piece >= 0) {
      const CollisionWorld::Piece& p = world_->piece(piece);
      c.object = p.object;
      X_WB = world_->X_WO(p.object);
      r = SignedDistance(*a.shape, X_WG0_[g], *p.shape, X_WB, query.check_distance_m);
    } else {
      c.other_link = geometries[h].link;
      c.other_geometry = geometries[h].index;
      X_WB = state.X_WL(c.other_link);
      r = SignedDistance(*a.shape, X_WG0_[g], *geometries[h].shape, X_WG0_[h],
                         query.check_distance_m);
    }
    if (r.distance < query.check_distance_m) {
      c.distance_m = r.distance;
      c.p_WA = r.p_WA;
      c.p_WB = r.p_WB;
      c.n_W = r.n_W;
      c.p_LA = state.X_WL(a.link).inverse() * r.p_WA;
      c.p_BB = X_WB.inverse() * r.p_WB;
      contacts->push_back(c);
    }
    return true;
  });
}

void RobotCollisionChecker::SweptContacts(const kinematics::KinematicsState& state0,
                                          const kinematics::KinematicsState& state1,
                                          const ContactQuery& query,
                                          std::vector<SweptContact>* contacts) {
  contacts->clear();
  UpdateBoxes(state0, state1);
  const auto& geometries = robot_->geometries();
  ForEachCandidate(query, query.check_distance_m, [&](int g, int piece, int h) {
    const auto& a = geometries[g];
    SweptContact c;
    c.link = a.link;
    c.geometry = a.index;
    SweptDistanceResult r;
    Eigen::Isometry3d X_WB0, X_WB1;
    if (piece >= 0) {
      const CollisionWorld::Piece& p = world_->piece(piece);
      c.object = p.object;
      X_WB0 = X_WB1 = world_->X_WO(p.object);
      r = SweptSignedDistance(*a.shape, X_WG0_[g], X_WG1_[g], *p.shape, X_WB0, X_WB1,
                              query.check_distance_m);
    } else {
      const auto& b = geometries[h];
      c.other_link = b.link;
      c.other_geometry = b.index;
      X_WB0 = state0.X_WL(b.link);
      X_WB1 = state1.X_WL(b.link);
      r = SweptSignedDistance(*a.shape, X_WG0_[g], X_WG1_[g], *b.shape, X_WG0_[h], X_WG1_[h],
                              query.check_distance_m);
    }
    if (r.distance < query.check_distance_m) {
      c.distance_m = r.distance;
      c.n_W = r.n_W;
      const Arc arc_a = ArcCorrection(X_WG0_[g], X_WG1_[g], a.bounding_radius_m);
      const Arc arc_b =
          piece >= 0 ? Arc{} : ArcCorrection(X_WG0_[h], X_WG1_[h], geometries[h].bounding_radius_m);
      c.arc_correction_m = arc_a.correction_m + arc_b.correction_m;
      const Eigen::Isometry3d& X_WA0 = state0.X_WL(a.link);
      const Eigen::Isometry3d& X_WA1 = state1.X_WL(a.link);
      c.a = {r.a, X_WA0.inverse() * r.a.p0_W, X_WA1.inverse() * r.a.p1_W, arc_a.gradient_W};
      c.b = {r.b, X_WB0.inverse() * r.b.p0_W, X_WB1.inverse() * r.b.p1_W, arc_b.gradient_W};
      contacts->push_back(c);
    }
    return true;
  });
}

void RobotCollisionChecker::SweptContactsWithRobot(const kinematics::KinematicsState& state0,
                                                   const kinematics::KinematicsState& state1,
                                                   const RobotCollisionModel& other,
                                                   const Eigen::Isometry3d& X_WB,
                                                   const kinematics::KinematicsState& other0,
                                                   const kinematics::KinematicsState& other1,
                                                   const ContactQuery& query, int first_object,
                                                   std::vector<SweptContact>* contacts) {
  ++stats_.queries;
  UpdateBoxes(state0, state1);
  const auto& geometries = robot_->geometries();
  const auto& others = other.geometries();
  const double margin = query.check_distance_m;
  for (int h = 0; h < static_cast<int>(others.size()); ++h) {
    const auto& b = others[h];
    const Eigen::Isometry3d X_WL0 = X_WB * other0.X_WL(b.link);
    const Eigen::Isometry3d X_WL1 = X_WB * other1.X_WL(b.link);
    const Eigen::Isometry3d X_WH0 = X_WL0 * b.X_LG, X_WH1 = X_WL1 * b.X_LG;
    Eigen::Vector3d lo, hi;
    SweptBox(*b.shape, X_WH0, X_WH1, &lo, &hi);
    // The other robot's motion is not a variable: its d_arc has no gradient here.
    const double arc_b = ArcCorrection(X_WH0, X_WH1, b.bounding_radius_m).correction_m;
    for (int g = 0; g < static_cast<int>(geometries.size()); ++g) {
      const auto& a = geometries[g];
      if (!active_link_[a.link] || !BoxesWithin(lo_[g], hi_[g], lo, hi, margin)) continue;
      ++stats_.narrowphase_calls;
      const SweptDistanceResult r =
          SweptSignedDistance(*a.shape, X_WG0_[g], X_WG1_[g], *b.shape, X_WH0, X_WH1, margin);
      if (r.distance >= margin) continue;
      SweptContact c;
      c.link = a.link;
      c.geometry = a.index;
      c.object = first_object + h;
      c.distance_m = r.distance;
      c.n_W = r.n_W;
      const Arc arc_a = ArcCorrection(X_WG0_[g], X_WG1_[g], a.bounding_radius_m);
      c.arc_correction_m = arc_b + arc_a.correction_m;
      c.a = {r.a, state0.X_WL(a.link).inverse() * r.a.p0_W,
             state1.X_WL(a.link).inverse() * r.a.p1_W, arc_a.gradient_W};
      c.b = {r.b, X_WL0.inverse() * r.b.p0_W, X_WL1.inverse() * r.b.p1_W};
      contacts->push_back(c);
    }
  }
}

bool RobotCollisionChecker::InCollision(const kinematics::KinematicsState& state,
                                        const ContactQuery& query) {
  UpdateBoxes(state, state);
  const auto& geometries = robot_->geometries();
  bool colliding = false;
  ForEachCandidate(query, 0.0, [&](int g, int piece, int h) {
    const auto& a = geometries[g];
    double d;
    if (piece >= 0) {
      const CollisionWorld::Piece& p = world_->piece(piece);
      d = SignedDistance(*a.shape, X_WG0_[g], *p.shape, world_->X_WO(p.object), 0).distance;
    } else {
      d = SignedDistance(*a.shape, X_WG0_[g], *geometries[h].shape, X_WG0_[h], 0).distance;
    }
    colliding = d < 0;
    return !colliding;
  });
  return colliding;
}

}  // namespace trajopt::collision
