#include "engine/collision/collision_world.h"

#include <algorithm>
#include <cstdint>
#include <map>
#include <utility>

#include <BulletCollision/BroadphaseCollision/btDbvt.h>
#include <fmt/format.h>

namespace trajopt::collision {
namespace {

btDbvtVolume AabbOf(const btConvexShape& shape, const Eigen::Isometry3d& X_WO) {
  btVector3 lo, hi;
  shape.getAabb(ToBt(X_WO), lo, hi);
  return btDbvtVolume::FromMM(lo, hi);
}

void* PieceTag(int piece) { return reinterpret_cast<void*>(static_cast<std::intptr_t>(piece)); }
int PieceOf(const btDbvtNode* leaf) {
  return static_cast<int>(reinterpret_cast<std::intptr_t>(leaf->data));
}

// A fixed pseudo-random key of an index (SplitMix64's finalizer).
std::uint64_t Scatter(std::uint64_t x) {
  x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ULL;
  x = (x ^ (x >> 27)) * 0x94d049bb133111ebULL;
  return x ^ (x >> 31);
}

struct Collector : btDbvt::ICollide {
  explicit Collector(std::vector<int>* out) : out(out) {}
  void Process(const btDbvtNode* leaf) override { out->push_back(PieceOf(leaf)); }
  std::vector<int>* out;
};

}  // namespace

struct CollisionWorld::Impl {
  struct Object {
    std::string id;
    Eigen::Isometry3d X_WO = Eigen::Isometry3d::Identity();
    std::vector<int> pieces;
    bool live = false;
  };

  std::vector<Object> objects;
  std::vector<Piece> pieces;
  std::vector<btDbvtNode*> leaves;  // per piece; null once removed
  std::map<std::string, int, std::less<>> by_id;
  btDbvt tree;

  Impl() = default;
  // The tree's nodes belong to one tree: a copy rebuilds them.
  Impl(const Impl& other) : objects(other.objects), pieces(other.pieces), by_id(other.by_id) {
    InsertLeaves(0);
  }

  // Adds `object` and its pieces, without their leaves (InsertLeaves).
  Status Stage(const SceneObject& object);

  // Inserts the leaves of the pieces from `first` on (those not removed),
  // in the order of a pseudo-random key of their index. btDbvt inserts a
  // leaf by descending toward the nearer child at each node, so leaves that
  // arrive in spatial order, as a mesh's triangles usually do, grow a chain
  // that each insertion walks: inserting a 180,000-triangle terrain took
  // 4.9 s in index order and 0.34 s scattered.
  void InsertLeaves(int first) {
    std::vector<std::pair<std::uint64_t, int>> order;
    for (int p = first; p < static_cast<int>(pieces.size()); ++p) {
      if (pieces[p].shape != nullptr) order.emplace_back(Scatter(p), p);
    }
    std::sort(order.begin(), order.end());
    leaves.resize(pieces.size(), nullptr);
    for (const auto& [key, p] : order) {
      leaves[p] =
          tree.insert(AabbOf(*pieces[p].shape, objects[pieces[p].object].X_WO), PieceTag(p));
    }
  }
};

CollisionWorld::CollisionWorld() : impl_(std::make_unique<Impl>()) {}
CollisionWorld::~CollisionWorld() = default;
CollisionWorld::CollisionWorld(const CollisionWorld& other)
    : impl_(std::make_unique<Impl>(*other.impl_)) {}
CollisionWorld& CollisionWorld::operator=(const CollisionWorld& other) {
  if (this != &other) impl_ = std::make_unique<Impl>(*other.impl_);
  return *this;
}
CollisionWorld::CollisionWorld(CollisionWorld&& other) noexcept = default;
CollisionWorld& CollisionWorld::operator=(CollisionWorld&& other) noexcept = default;

// The objects' leaves are inserted together, scattered, once all are
// staged: a scene's objects arrive in spatial order as a mesh's triangles do
// (a voxelized sensor scene lists its boxes row by row): object by object,
// 90,000 boxes of tests/collision/terrain.h's grid took 1.53 s instead of
// 0.29 s, and a plan with 100,000 inline spheres in a strip 7.2 s instead of
// 0.88 s, growing as the square of the count.
StatusOr<CollisionWorld> CollisionWorld::FromScene(const Scene& scene) {
  TRAJOPT_RETURN_IF_ERROR(ValidateScene(scene));
  CollisionWorld world;
  for (const SceneObject& object : scene.objects) {
    TRAJOPT_RETURN_IF_ERROR(world.impl_->Stage(object));
  }
  world.impl_->InsertLeaves(0);
  return world;
}

Status CollisionWorld::AddObject(const SceneObject& object) {
  const int first = static_cast<int>(impl_->pieces.size());
  TRAJOPT_RETURN_IF_ERROR(impl_->Stage(object));
  impl_->InsertLeaves(first);
  return absl::OkStatus();
}

Status CollisionWorld::Impl::Stage(const SceneObject& object) {
  if (object.id.empty()) {
    return InvalidArgument("INVALID_OBJECT_ID", "collision object: id is empty");
  }
  const std::string what = fmt::format("collision object '{}'", object.id);
  if (by_id.count(object.id) != 0) {
    return InvalidArgument("DUPLICATE_OBJECT_ID", fmt::format("{}: id already in use", what));
  }
  TRAJOPT_RETURN_IF_ERROR(ValidatePose(object.X_WO, what));
  TRAJOPT_ASSIGN_OR_RETURN(std::vector<ConvexShapePtr> shapes,
                           MakeConvexPieces(object.shape, MeshUse::kTriangles, what, object.mesh_model));
  const int index = static_cast<int>(objects.size());
  Object& added = objects.emplace_back();
  added.id = object.id;
  added.X_WO = object.X_WO;
  added.live = true;
  for (ConvexShapePtr& shape : shapes) {
    added.pieces.push_back(static_cast<int>(pieces.size()));
    pieces.push_back(Piece{index, std::move(shape)});
  }
  by_id.emplace(object.id, index);
  return absl::OkStatus();
}

Status CollisionWorld::MoveObject(std::string_view id, const Eigen::Isometry3d& X_WO) {
  const std::optional<int> index = FindObject(id);
  const std::string what = fmt::format("collision object '{}'", id);
  if (!index) return NotFound("UNKNOWN_OBJECT", fmt::format("{}: no such object", what));
  TRAJOPT_RETURN_IF_ERROR(ValidatePose(X_WO, what));
  Impl::Object& object = impl_->objects[*index];
  object.X_WO = X_WO;
  for (int p : object.pieces) {
    btDbvtVolume volume = AabbOf(*impl_->pieces[p].shape, X_WO);
    impl_->tree.update(impl_->leaves[p], volume);
  }
  return absl::OkStatus();
}

Status CollisionWorld::RemoveObject(std::string_view id) {
  const std::optional<int> index = FindObject(id);
  if (!index) {
    return NotFound("UNKNOWN_OBJECT", fmt::format("collision object '{}': no such object", id));
  }
  Impl::Object& object = impl_->objects[*index];
  for (int p : object.pieces) {
    impl_->tree.remove(impl_->leaves[p]);
    impl_->leaves[p] = nullptr;
    impl_->pieces[p].shape.reset();
  }
  object.pieces.clear();
  object.live = false;
  impl_->by_id.erase(impl_->by_id.find(id));
  return absl::OkStatus();
}

std::optional<int> CollisionWorld::FindObject(std::string_view id) const {
  auto it = impl_->by_id.find(id);
  if (it == impl_->by_id.end()) return std::nullopt;
  return it->second;
}

int CollisionWorld::num_live_objects() const { return static_cast<int>(impl_->by_id.size()); }
int CollisionWorld::object_capacity() const { return static_cast<int>(impl_->objects.size()); }
bool CollisionWorld::is_live(int object) const { return impl_->objects[object].live; }
const std::string& CollisionWorld::object_id(int object) const { return impl_->objects[object].id; }
const Eigen::Isometry3d& CollisionWorld::X_WO(int object) const {
  return impl_->objects[object].X_WO;
}
const CollisionWorld::Piece& CollisionWorld::piece(int piece) const { return impl_->pieces[piece]; }

void CollisionWorld::PiecesNear(const Eigen::Vector3d& lo_W, const Eigen::Vector3d& hi_W,
                                double margin_m, std::vector<int>* pieces) const {
  pieces->clear();
  const Eigen::Vector3d lo = lo_W.array() - margin_m;
  const Eigen::Vector3d hi = hi_W.array() + margin_m;
  const btDbvtVolume box =
      btDbvtVolume::FromMM(btVector3(lo.x(), lo.y(), lo.z()), btVector3(hi.x(), hi.y(), hi.z()));
  Collector collector(pieces);
  impl_->tree.collideTV(impl_->tree.m_root, box, collector);
  // In index order, not the tree's: the contacts, and so the QP rows and
  // the plan, then do not depend on the order leaves were inserted in.
  std::sort(pieces->begin(), pieces->end());
}

}  // namespace trajopt::collision
