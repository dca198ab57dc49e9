#include "engine/collision/collision_world.h"

#include <algorithm>
#include <limits>
#include <random>

#include <gtest/gtest.h>

#include "tests/collision/terrain.h"

namespace trajopt::collision {
namespace {

SceneObject BoxAt(const std::string& id, double x, double y, double z, double size = 0.2) {
  SceneObject object;
  object.id = id;
  object.shape = Box{Eigen::Vector3d::Constant(size)};
  object.X_WO.translation() = Eigen::Vector3d(x, y, z);
  return object;
}

std::vector<std::string> IdsNear(const CollisionWorld& world, const Eigen::Vector3d& p,
                                 double margin) {
  std::vector<int> pieces;
  world.PiecesNear(p, p, margin, &pieces);
  std::vector<std::string> ids;
  for (int piece : pieces) ids.push_back(world.object_id(world.piece(piece).object));
  std::sort(ids.begin(), ids.end());
  ids.erase(std::unique(ids.begin(), ids.end()), ids.end());
  return ids;
}

TEST(CollisionWorld, BroadphaseReturnsOnlyObjectsWithinTheMargin) {
  Scene scene;
  scene.objects = {BoxAt("near", 0.3, 0, 0), BoxAt("far", 2, 0, 0)};
  auto world = CollisionWorld::FromScene(scene);
  ASSERT_TRUE(world.ok()) << world.status();
  // "near" spans x in [0.2, 0.4]: a point at the origin is 0.2 away.
  EXPECT_TRUE(IdsNear(*world, Eigen::Vector3d::Zero(), 0.15).empty());
  EXPECT_EQ(IdsNear(*world, Eigen::Vector3d::Zero(), 0.25), std::vector<std::string>{"near"});
  EXPECT_EQ(IdsNear(*world, Eigen::Vector3d::Zero(), 2.0),
            (std::vector<std::string>{"far", "near"}));
}

TEST(CollisionWorld, MovedAndRemovedObjectsLeaveTheBroadphase) {
  CollisionWorld world;
  ASSERT_TRUE(world.AddObject(BoxAt("crate", 0.3, 0, 0)).ok());
  Eigen::Isometry3d far = Eigen::Isometry3d::Identity();
  far.translation() = Eigen::Vector3d(5, 0, 0);
  ASSERT_TRUE(world.MoveObject("crate", far).ok());
  EXPECT_TRUE(IdsNear(world, Eigen::Vector3d::Zero(), 0.5).empty());
  EXPECT_EQ(IdsNear(world, Eigen::Vector3d(5, 0, 0), 0), std::vector<std::string>{"crate"});
  EXPECT_EQ(world.X_WO(*world.FindObject("crate")).translation().x(), 5);

  ASSERT_TRUE(world.RemoveObject("crate").ok());
  EXPECT_TRUE(IdsNear(world, Eigen::Vector3d(5, 0, 0), 1).empty());
  EXPECT_FALSE(world.FindObject("crate").has_value());
  EXPECT_EQ(world.num_live_objects(), 0);
  // The id is free again.
  EXPECT_TRUE(world.AddObject(BoxAt("crate", 0, 0, 0)).ok());
}

TEST(CollisionWorld, CopiesShareShapesButMoveIndependently) {
  CollisionWorld original;
  ASSERT_TRUE(original.AddObject(BoxAt("crate", 0, 0, 0)).ok());
  CollisionWorld copy = original;
  Eigen::Isometry3d far = Eigen::Isometry3d::Identity();
  far.translation() = Eigen::Vector3d(5, 0, 0);
  ASSERT_TRUE(copy.MoveObject("crate", far).ok());
  EXPECT_EQ(IdsNear(original, Eigen::Vector3d::Zero(), 0), std::vector<std::string>{"crate"});
  EXPECT_TRUE(IdsNear(copy, Eigen::Vector3d::Zero(), 0).empty());
  EXPECT_EQ(original.piece(0).shape.get(), copy.piece(0).shape.get());
}

// FromScene inserts every object's leaves at once, AddObject one object's:
// the trees differ, the answers (pieces in index order) do not, so a plan
// does not depend on how its world was built.
TEST(CollisionWorld, AWorldBuiltAtOnceOrObjectByObjectAnswersAlike) {
  const Scene scene = testing::VoxelGrid(20);
  auto at_once = CollisionWorld::FromScene(scene);
  ASSERT_TRUE(at_once.ok()) << at_once.status();
  CollisionWorld one_by_one;
  for (const SceneObject& object : scene.objects) ASSERT_TRUE(one_by_one.AddObject(object).ok());
  std::vector<int> a, b;
  int found = 0;
  for (double x = -1; x < -0.6; x += 0.013) {
    const Eigen::Vector3d lo(x, -0.9, -0.55), hi(x + 0.05, -0.8, -0.45);
    at_once->PiecesNear(lo, hi, 0.01, &a);
    one_by_one.PiecesNear(lo, hi, 0.01, &b);
    EXPECT_EQ(a, b);
    EXPECT_TRUE(std::is_sorted(a.begin(), a.end()));
    found += static_cast<int>(a.size());
  }
  EXPECT_GT(found, 100);
}

TEST(CollisionWorld, MeshBroadphaseFindsExactlyTheTrianglesItShould) {
  Scene scene;
  scene.objects = {testing::Terrain(40), BoxAt("crate", 0.3, 0.1, -0.4)};
  auto built = CollisionWorld::FromScene(scene);
  ASSERT_TRUE(built.ok()) << built.status();
  const CollisionWorld& world = *built;
  const CollisionWorld copy = world;  // rebuilds its tree
  // Every piece whose AABB overlaps the query box, by brute force.
  const int num_pieces = 2 * 40 * 40 + 1;
  auto brute_force = [&](const Eigen::Vector3d& lo, const Eigen::Vector3d& hi) {
    std::vector<int> expected;
    for (int p = 0; p < num_pieces; ++p) {
      btVector3 plo, phi;
      world.piece(p).shape->getAabb(ToBt(world.X_WO(world.piece(p).object)), plo, phi);
      bool overlap = true;
      for (int k = 0; k < 3; ++k) overlap = overlap && plo[k] <= hi[k] && phi[k] >= lo[k];
      if (overlap) expected.push_back(p);
    }
    return expected;
  };
  std::mt19937 random(7);
  std::uniform_real_distribution<double> coordinate(-1.2, 1.2), size(0.0, 0.3);
  int found = 0;
  for (int query = 0; query < 200; ++query) {
    const Eigen::Vector3d lo(coordinate(random), coordinate(random), -0.6 + 0.2 * size(random));
    const Eigen::Vector3d hi = lo + Eigen::Vector3d(size(random), size(random), size(random));
    const std::vector<int> expected = brute_force(lo, hi);
    for (const CollisionWorld* w : {&world, &copy}) {
      std::vector<int> pieces;
      w->PiecesNear(lo, hi, 0.0, &pieces);
      std::sort(pieces.begin(), pieces.end());
      ASSERT_EQ(pieces, expected) << "query " << query;
    }
    found += static_cast<int>(expected.size());
  }
  EXPECT_GT(found, 200);  // the queries do reach the terrain
}

TEST(CollisionWorld, RejectsBadInputNamingTheObject) {
  CollisionWorld world;
  ASSERT_TRUE(world.AddObject(BoxAt("shelf", 0, 0, 0)).ok());

  Status duplicate = world.AddObject(BoxAt("shelf", 1, 0, 0));
  EXPECT_EQ(duplicate.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(ReasonOf(duplicate), "DUPLICATE_OBJECT_ID");
  EXPECT_NE(duplicate.message().find("'shelf'"), std::string::npos);

  Status degenerate = world.AddObject(BoxAt("plate", 0, 0, 0, 0.0));
  EXPECT_EQ(ReasonOf(degenerate), "INVALID_SHAPE_SIZE");
  EXPECT_NE(degenerate.message().find("'plate'"), std::string::npos);

  SceneObject nan_pose = BoxAt("ghost", 0, 0, 0);
  nan_pose.X_WO.translation().x() = std::numeric_limits<double>::quiet_NaN();
  Status non_finite = world.AddObject(nan_pose);
  EXPECT_EQ(ReasonOf(non_finite), "NON_FINITE_VALUE");
  EXPECT_NE(non_finite.message().find("'ghost'"), std::string::npos);
  EXPECT_FALSE(world.FindObject("ghost").has_value());

  Eigen::Isometry3d inf = Eigen::Isometry3d::Identity();
  inf.translation().y() = std::numeric_limits<double>::infinity();
  EXPECT_EQ(ReasonOf(world.MoveObject("shelf", inf)), "NON_FINITE_VALUE");

  Status unknown = world.RemoveObject("table");
  EXPECT_EQ(unknown.code(), absl::StatusCode::kNotFound);
  EXPECT_EQ(ReasonOf(unknown), "UNKNOWN_OBJECT");
  EXPECT_NE(unknown.message().find("'table'"), std::string::npos);
  EXPECT_EQ(ReasonOf(world.MoveObject("table", Eigen::Isometry3d::Identity())), "UNKNOWN_OBJECT");
}

TEST(ValidateScene, RejectsEmptyOverlongAndDuplicateIds) {
  Scene scene;
  scene.objects = {BoxAt("a", 0, 0, 0), BoxAt("a", 1, 0, 0)};
  EXPECT_EQ(ReasonOf(ValidateScene(scene)), "DUPLICATE_OBJECT_ID");
  EXPECT_EQ(ReasonOf(CollisionWorld::FromScene(scene).status()), "DUPLICATE_OBJECT_ID");
  scene.objects = {BoxAt("", 0, 0, 0)};
  EXPECT_EQ(ReasonOf(ValidateScene(scene)), "INVALID_OBJECT_ID");
  scene.objects = {BoxAt(std::string(kMaxIdBytes + 1, 'a'), 0, 0, 0)};
  EXPECT_EQ(ReasonOf(ValidateScene(scene)), "ID_TOO_LONG");
  scene.objects = {BoxAt(std::string(kMaxIdBytes, 'a'), 0, 0, 0)};
  EXPECT_TRUE(ValidateScene(scene).ok());
  scene.objects = {BoxAt("a", 0, 0, 0), BoxAt("b", 1, 0, 0)};
  EXPECT_TRUE(ValidateScene(scene).ok());
}

}  // namespace
}  // namespace trajopt::collision
