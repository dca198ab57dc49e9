#include "engine/collision/convex_decomposition.h"

#include <algorithm>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "engine/collision/collision_world.h"
#include "engine/collision/narrowphase.h"
#include "engine/collision/robot_geometry.h"
#include "engine/common/convex_hull.h"
#include "tests/collision/shelf_mesh.h"

namespace trajopt::collision {
namespace {

using ::testing::HasSubstr;

const testing::ShelfSize kShelf;

// Whether p lies in the convex hull (within 1e-9 m of it): on the inner side
// of the plane of every facet, facets oriented by the hull's centroid.
bool Contains(const ConvexHull& hull, const Eigen::Vector3d& p) {
  Eigen::Vector3d c = Eigen::Vector3d::Zero();
  for (const auto& v : hull.vertices) c += v;
  c /= static_cast<double>(hull.vertices.size());
  for (const auto& t : hull.triangles) {
    const Eigen::Vector3d& a = hull.vertices[t[0]];
    Eigen::Vector3d n = (hull.vertices[t[1]] - a).cross(hull.vertices[t[2]] - a);
    if (n.norm() < 1e-15) continue;
    n.normalize();
    if (n.dot(c - a) > 0) n = -n;
    if (n.dot(p - a) > 1e-9) return false;
  }
  return true;
}

bool InSomePiece(const ConvexDecomposition& d, const Eigen::Vector3d& p) {
  return std::any_of(d.pieces.begin(), d.pieces.end(),
                     [&](const ConvexHull& piece) { return Contains(piece, p); });
}

std::shared_ptr<const ConvexDecomposition> Decompose(const Mesh& mesh) {
  auto d = DecomposeMesh(mesh, DecompositionOptions{}, "shelf");
  EXPECT_TRUE(d.ok()) << d.status();
  return d.ok() ? *d : nullptr;
}

TEST(ConvexDecomposition, AShelfIsFarFromConvexAndABoxIsNot) {
  const Mesh shelf = testing::ShelfMesh(kShelf);
  const std::optional<double> volume = ClosedMeshVolume(*shelf.triangles);
  ASSERT_TRUE(volume.has_value());
  EXPECT_NEAR(*volume, testing::ShelfVolume(kShelf), 1e-12);
  EXPECT_NEAR(HullVolume(*shelf.hull), kShelf.depth_m * kShelf.height_m * kShelf.width_m, 1e-12);
  EXPECT_TRUE(IsFarFromConvex(shelf));
  EXPECT_TRUE(DecomposesByDefault(shelf));

  // A nearly solid shelf is nearly a box.
  testing::ShelfSize solid = kShelf;
  solid.thickness_m = 0.14;  // a 2 cm slot in a 30 cm block
  EXPECT_FALSE(IsFarFromConvex(testing::ShelfMesh(solid)));

  // An open mesh (one triangle removed) has no volume: never decomposed by
  // default.
  Mesh open = shelf;
  auto triangles = std::make_shared<TriangleMesh>(*shelf.triangles);
  triangles->triangles.pop_back();
  open.triangles = triangles;
  EXPECT_FALSE(ClosedMeshVolume(*triangles).has_value());
  EXPECT_FALSE(IsFarFromConvex(open));
}

TEST(ConvexDecomposition, PiecesCoverTheShelfAndLeaveItsCavityFree) {
  const Mesh shelf = testing::ShelfMesh(kShelf);
  const auto d = Decompose(shelf);
  ASSERT_NE(d, nullptr);
  EXPECT_GE(d->pieces.size(), 3u);
  EXPECT_LE(d->pieces.size(), 12u);
  // Every vertex, and every triangle's centroid, lies in some piece.
  for (const auto& v : shelf.triangles->vertices) EXPECT_TRUE(InSomePiece(*d, v)) << v.transpose();
  for (const auto& t : shelf.triangles->triangles) {
    const auto& v = shelf.triangles->vertices;
    const Eigen::Vector3d centroid = (v[t[0]] + v[t[1]] + v[t[2]]) / 3;
    EXPECT_TRUE(InSomePiece(*d, centroid)) << centroid.transpose();
  }
  // Points inside the boards and the back wall are covered too.
  const double t = kShelf.thickness_m, h = kShelf.height_m;
  for (const Eigen::Vector3d& p :
       {Eigen::Vector3d(0.2, 0.1, t / 2), Eigen::Vector3d(0.2, -0.1, h - t / 2),
        Eigen::Vector3d(t / 2, 0, h / 2)}) {
    EXPECT_TRUE(InSomePiece(*d, p)) << p.transpose();
  }
  // The cavity: inside the single hull, outside every piece.
  for (const Eigen::Vector3d& p :
       {Eigen::Vector3d(0.15, 0, h / 2), Eigen::Vector3d(0.25, 0.15, 0.1),
        Eigen::Vector3d(0.05, -0.15, 0.2)}) {
    EXPECT_TRUE(Contains(*shelf.hull, p)) << p.transpose();
    EXPECT_FALSE(InSomePiece(*d, p)) << p.transpose();
  }
}

TEST(ConvexDecomposition, TheCacheReturnsTheSamePiecesForTheSameBytes) {
  const Mesh a = testing::ShelfMesh(kShelf);
  const Mesh b = testing::ShelfMesh(kShelf);  // equal bytes, other objects
  ASSERT_NE(a.triangles, b.triangles);
  // Many workers at once: one decomposition.
  std::vector<std::shared_ptr<const ConvexDecomposition>> got(4);
  std::vector<std::thread> threads;
  for (int k = 0; k < 4; ++k) {
    threads.emplace_back([&, k] { got[k] = Decompose(k % 2 == 0 ? a : b); });
  }
  for (auto& thread : threads) thread.join();
  for (const auto& d : got) EXPECT_EQ(d, got[0]);
  ASSERT_NE(got[0], nullptr);

  // Other bytes (a thicker shelf), or other options: another decomposition.
  testing::ShelfSize thicker = kShelf;
  thicker.thickness_m = 0.03;
  EXPECT_NE(Decompose(testing::ShelfMesh(thicker)), got[0]);
  DecompositionOptions coarse;
  coarse.max_concavity_fraction = 0.5;
  auto other = DecomposeMesh(a, coarse, "shelf");
  ASSERT_TRUE(other.ok()) << other.status();
  EXPECT_NE(*other, got[0]);
}

TEST(ConvexDecomposition, ObstaclesAndLinksChooseHullTrianglesOrPieces) {
  const Mesh shelf = testing::ShelfMesh(kShelf);
  const auto d = Decompose(shelf);
  ASSERT_NE(d, nullptr);
  const auto pieces = [&](MeshUse use, MeshModel model) {
    auto p = MakeConvexPieces(shelf, use, "shelf", model);
    EXPECT_TRUE(p.ok()) << p.status();
    return p.ok() ? p->size() : 0;
  };
  EXPECT_EQ(pieces(MeshUse::kHull, MeshModel::kHull), 1u);
  EXPECT_EQ(pieces(MeshUse::kTriangles, MeshModel::kHull), 1u);
  EXPECT_EQ(pieces(MeshUse::kHull, MeshModel::kAuto), d->pieces.size());
  EXPECT_EQ(pieces(MeshUse::kTriangles, MeshModel::kDecomposition), d->pieces.size());

  // Not far from convex: kAuto keeps the use's model.
  testing::ShelfSize solid = kShelf;
  solid.thickness_m = 0.14;  // a 2 cm slot in a 30 cm block
  const Mesh block = testing::ShelfMesh(solid);
  auto hull = MakeConvexPieces(block, MeshUse::kHull, "block", MeshModel::kAuto);
  ASSERT_TRUE(hull.ok());
  EXPECT_EQ(hull->size(), 1u);
  auto triangles = MakeConvexPieces(block, MeshUse::kTriangles, "block", MeshModel::kAuto);
  ASSERT_TRUE(triangles.ok());
  EXPECT_EQ(triangles->size(), block.triangles->triangles.size());

  // A scene object's choice reaches the world: a point in the cavity is
  // 'inside' the hull piece and clear of every decomposed piece.
  SceneObject object{.id = "shelf", .shape = shelf};
  const Sphere probe{0.01};
  const auto ball = MakeConvexPieces(probe, MeshUse::kHull, "probe");
  ASSERT_TRUE(ball.ok());
  const Eigen::Isometry3d X_WP(Eigen::Translation3d(0.15, 0, kShelf.height_m / 2));
  for (MeshModel model : {MeshModel::kHull, MeshModel::kDecomposition}) {
    object.mesh_model = model;
    auto world = CollisionWorld::FromScene(Scene{{object}});
    ASSERT_TRUE(world.ok()) << world.status();
    std::vector<int> near;
    world->PiecesNear(X_WP.translation(), X_WP.translation(), 1.0, &near);
    ASSERT_FALSE(near.empty());
    double nearest = 1e9;
    for (int k : near) {
      nearest = std::min(
          nearest,
          SignedDistance(*ball->front(), X_WP, *world->piece(k).shape, world->X_WO(0)).distance);
    }
    if (model == MeshModel::kHull) {
      EXPECT_LT(nearest, -0.1);
    } else {
      EXPECT_GT(nearest, 0.1 - 0.01 - 1e-9);  // the cavity's half height less the probe
    }
  }
}

// A one-link robot whose link is the shelf, read from an OBJ file.
std::shared_ptr<const kinematics::RobotModel> ShelfRobot() {
  const Mesh shelf = testing::ShelfMesh(kShelf);
  std::string obj;
  for (const auto& v : shelf.triangles->vertices) {
    obj += "v " + std::to_string(v.x()) + " " + std::to_string(v.y()) + " " +
           std::to_string(v.z()) + "\n";
  }
  for (const auto& t : shelf.triangles->triangles) {
    obj += "f " + std::to_string(t[0] + 1) + " " + std::to_string(t[1] + 1) + " " +
           std::to_string(t[2] + 1) + "\n";
  }
  kinematics::RobotSource source;
  source.name = "shelf_robot";
  source.urdf_xml = R"(<robot name="shelf_robot"><link name="base">
      <collision><geometry><mesh filename="shelf.obj"/></geometry></collision></link></robot>)";
  source.read_mesh = [obj](std::string_view) -> StatusOr<std::string> { return obj; };
  auto model = kinematics::RobotModel::Load(source);
  EXPECT_TRUE(model.ok()) << model.status();
  return model.ok() ? *model : nullptr;
}

TEST(ConvexDecomposition, ARobotRegistrationChoosesHullOrPiecesForItsLinks) {
  const auto model = ShelfRobot();
  ASSERT_NE(model, nullptr);
  auto by_default = RobotGeometry::Build(model);
  ASSERT_TRUE(by_default.ok()) << by_default.status();
  const auto& pieces = (*by_default)->collision->geometries();
  EXPECT_GE(pieces.size(), 3u);
  for (const auto& g : pieces) {
    EXPECT_EQ(g.link, 0);
    EXPECT_EQ(g.index, 0);  // every piece belongs to the link's one mesh
  }
  auto hull = RobotGeometry::Build(model, {.link_meshes = MeshModel::kHull});
  ASSERT_TRUE(hull.ok()) << hull.status();
  EXPECT_EQ((*hull)->collision->geometries().size(), 1u);
}

TEST(ConvexDecomposition, BadInputsGiveAStableReason) {
  const Mesh shelf = testing::ShelfMesh(kShelf);
  auto reason = [](const Status& s) { return ReasonOf(s); };

  DecompositionOptions small;
  small.max_triangles = 10;
  auto too_large = DecomposeMesh(shelf, small, "obstacle 'shelf'");
  ASSERT_FALSE(too_large.ok());
  EXPECT_EQ(reason(too_large.status()), "MESH_TOO_LARGE_TO_DECOMPOSE");
  EXPECT_THAT(too_large.status().message(), HasSubstr("obstacle 'shelf'"));

  for (double concavity : {0.0, -1.0, 2.0, std::nan("")}) {
    DecompositionOptions bad;
    bad.max_concavity_fraction = concavity;
    auto r = DecomposeMesh(shelf, bad, "shelf");
    ASSERT_FALSE(r.ok());
    EXPECT_EQ(reason(r.status()), "DECOMPOSITION_OPTIONS_INVALID");
    EXPECT_THAT(r.status().message(), HasSubstr("max_concavity_fraction"));
  }
  DecompositionOptions no_pieces;
  no_pieces.min_pieces = 0;
  EXPECT_EQ(reason(DecomposeMesh(shelf, no_pieces, "shelf").status()),
            "DECOMPOSITION_OPTIONS_INVALID");

  Mesh broken = shelf;
  auto triangles = std::make_shared<TriangleMesh>(*shelf.triangles);
  triangles->triangles.front()[0] = 99;
  broken.triangles = triangles;
  EXPECT_EQ(reason(DecomposeMesh(broken, {}, "shelf").status()), "INVALID_MESH");
  triangles->triangles.front()[0] = 0;
  triangles->vertices.push_back(Eigen::Vector3d(std::nan(""), 0, 0));  // unused, still refused
  EXPECT_EQ(reason(DecomposeMesh(broken, {}, "shelf").status()), "NON_FINITE_VALUE");

  // Through the world: a decomposition that cannot be had fails closed.
  SceneObject object{.id = "shelf", .shape = broken, .mesh_model = MeshModel::kDecomposition};
  auto world = CollisionWorld::FromScene(Scene{{object}});
  ASSERT_FALSE(world.ok());
  EXPECT_EQ(reason(world.status()), "NON_FINITE_VALUE");
}

}  // namespace
}  // namespace trajopt::collision
