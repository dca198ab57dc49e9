#pragma once
// The obstacles of a scene as Bullet convex pieces in a dynamic AABB tree
// (btDbvt): the broadphase that hands the narrowphase only the pieces within
// d_check of a robot link (Sec. IV-A: only pairs closer than d_check are
// linearized).
//
// Queries are const, safe from many threads at once, and allocate nothing
// once the output vector has grown: the service builds a world once per
// stored scene (planning::PreparedScene) and every plan in it reads that one.
// The Bullet shapes are immutable and shared between copies (a copy costs
// one shared_ptr per piece plus rebuilding the tree), for a caller that
// wants to move or remove obstacles in its own copy.

#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <Eigen/Geometry>

#include "engine/collision/narrowphase.h"
#include "engine/collision/scene.h"
#include "engine/common/status.h"

namespace trajopt::collision {

class CollisionWorld {
 public:
  // One convex piece of an obstacle: the whole shape, or one triangle of a mesh.
  struct Piece {
    int object = -1;       // index of the object it belongs to
    ConvexShapePtr shape;  // null once the object is removed
  };

  CollisionWorld();
  ~CollisionWorld();
  CollisionWorld(const CollisionWorld& other);
  CollisionWorld& operator=(const CollisionWorld& other);
  CollisionWorld(CollisionWorld&& other) noexcept;
  CollisionWorld& operator=(CollisionWorld&& other) noexcept;

  // Every object of a valid scene (see ValidateScene).
  static StatusOr<CollisionWorld> FromScene(const Scene& scene);

  // Errors name the object: DUPLICATE_OBJECT_ID, INVALID_OBJECT_ID, the shape
  // and pose reasons of ValidateShape / ValidatePose, UNKNOWN_OBJECT (NotFound).
  Status AddObject(const SceneObject& object);
  Status MoveObject(std::string_view id, const Eigen::Isometry3d& X_WO);
  Status RemoveObject(std::string_view id);

  // Object indices are stable: removing an object leaves its index unused.
  std::optional<int> FindObject(std::string_view id) const;
  int num_live_objects() const;
  int object_capacity() const;  // indices are in [0, object_capacity())
  bool is_live(int object) const;
  const std::string& object_id(int object) const;
  const Eigen::Isometry3d& X_WO(int object) const;

  const Piece& piece(int piece) const;

  // Appends to `pieces` (cleared first), in increasing order, every piece
  // whose AABB overlaps the box [lo - margin, hi + margin]. Overlap of the
  // AABBs is necessary for a
  // distance below `margin`, so no closer pair is missed.
  void PiecesNear(const Eigen::Vector3d& lo_W, const Eigen::Vector3d& hi_W, double margin_m,
                  std::vector<int>* pieces) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace trajopt::collision
