// Mesh files (OBJ, STL, DAE) to triangles and hulls.

#include <cmath>
#include <fstream>
#include <string>

#include <fmt/format.h>
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "engine/kinematics/mesh_loader.h"
#include "tests/support/mesh_files.h"

namespace trajopt::kinematics {
namespace {

using testing::CubeObj;
using testing::CubeStl;
using testing::EmbeddedTetrahedronGltf;
using ::testing::HasSubstr;
using testing::TetrahedronDae;
using testing::TetrahedronGltf;
using testing::TetrahedronGltfBuffer;

TEST(LoadMesh, ReadsAnObjCubeWithScale) {
  auto mesh = LoadMesh(CubeObj(), "meshes/cube.obj", Eigen::Vector3d(2, 1, 0.5), 0);
  ASSERT_TRUE(mesh.ok()) << mesh.status();
  EXPECT_EQ(mesh->triangles->vertices.size(), 8u);
  EXPECT_EQ(mesh->triangles->triangles.size(), 12u);
  EXPECT_EQ(mesh->hull->vertices.size(), 8u);
  EXPECT_EQ(mesh->source, "meshes/cube.obj");
  for (const auto& v : mesh->hull->vertices) {
    EXPECT_DOUBLE_EQ(std::abs(v.x()), 1.0);
    EXPECT_DOUBLE_EQ(std::abs(v.y()), 0.5);
    EXPECT_DOUBLE_EQ(std::abs(v.z()), 0.25);
  }
}

TEST(LoadMesh, WeldsTheRepeatedVerticesOfAnStl) {
  auto mesh = LoadMesh(CubeStl(), "package://robot/cube.STL", Eigen::Vector3d::Ones(), 0);
  ASSERT_TRUE(mesh.ok()) << mesh.status();
  EXPECT_EQ(mesh->triangles->vertices.size(), 8u);
  EXPECT_EQ(mesh->triangles->triangles.size(), 12u);
  EXPECT_EQ(mesh->hull->vertices.size(), 8u);
}

TEST(LoadMesh, AppliesColladaNodeTransforms) {
  auto mesh = LoadMesh(TetrahedronDae(), "tet.dae", Eigen::Vector3d::Ones(), 0);
  ASSERT_TRUE(mesh.ok()) << mesh.status();
  ASSERT_EQ(mesh->triangles->vertices.size(), 4u);
  Eigen::Vector3d min = mesh->triangles->vertices[0];
  for (const auto& v : mesh->triangles->vertices) min = min.cwiseMin(v);
  EXPECT_TRUE(min.isApprox(Eigen::Vector3d(1, 2, 3), 1e-6)) << min.transpose();
}

TEST(LoadMesh, MergesEveryObjectOfTheFile) {
  const std::string two = "o a\n" + CubeObj() + "o b\n" +
                          // OBJ indices are global: the second cube's faces add 8.
                          [] {
                            std::string s;
                            for (int i = 0; i < 8; ++i) {
                              s += fmt::format("v {} {} {}\n", 3 + ((i & 1) ? 0.5 : -0.5),
                                               (i & 2) ? 0.5 : -0.5, (i & 4) ? 0.5 : -0.5);
                            }
                            return s + "f 9 11 12\nf 9 12 10\nf 13 14 16\nf 9 10 14\n";
                          }();
  auto mesh = LoadMesh(two, "two.obj", Eigen::Vector3d::Ones(), 0);
  ASSERT_TRUE(mesh.ok()) << mesh.status();
  EXPECT_EQ(mesh->triangles->triangles.size(), 16u);
  // The hull spans both: the first cube's x = -0.5 face, the second's x = 3.5 face.
  double min_x = 0, max_x = 0;
  for (const auto& v : mesh->hull->vertices) {
    min_x = std::min(min_x, v.x());
    max_x = std::max(max_x, v.x());
  }
  EXPECT_EQ(mesh->hull->vertices.size(), 8u);
  EXPECT_DOUBLE_EQ(min_x, -0.5);
  EXPECT_DOUBLE_EQ(max_x, 3.5);
}

// A client's mesh file may name other files (a glTF buffer, an OBJ mtllib).
// Reading them would hand the server's files to the client, as vertices in
// the answer or as an error that tells whether the file exists.
TEST(ParseMeshFile, OpensNoFileTheMeshNames) {
  auto embedded = ParseMeshFile(EmbeddedTetrahedronGltf(), "tet.gltf", Eigen::Vector3d::Ones());
  ASSERT_TRUE(embedded.ok()) << embedded.status();
  EXPECT_EQ(embedded->triangles.size(), 4u);

  const std::string path = ::testing::TempDir() + "tet_buffer.bin";
  std::ofstream(path, std::ios::binary) << TetrahedronGltfBuffer();
  for (const std::string& uri : {path, "file://" + path, "../../../../../../../.." + path}) {
    SCOPED_TRACE(uri);
    auto present = ParseMeshFile(TetrahedronGltf(uri), "tet.gltf", Eigen::Vector3d::Ones());
    ASSERT_FALSE(present.ok());
    EXPECT_EQ(ReasonOf(present.status()), "MESH_PARSE_ERROR");
    auto absent =
        ParseMeshFile(TetrahedronGltf(uri + ".absent"), "tet.gltf", Eigen::Vector3d::Ones());
    ASSERT_FALSE(absent.ok());
    std::string absent_message(absent.status().message());
    if (const auto at = absent_message.find(uri + ".absent"); at != std::string::npos) {
      absent_message.replace(at, uri.size() + 7, uri);
    }
    EXPECT_EQ(present.status().message(), absent_message);
  }
}

// assimp 5.2.5's PLY reader loops forever and its OFF reader aborts on
// hostile bytes (found by fuzzing); only the formats robots ship meshes in are
// read, and a file is read by the reader of its name, never by its first bytes.
TEST(ParseMeshFile, ReadsOnlyStlObjColladaAndGltfEachByItsName) {
  const std::string ply =
      "ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nproperty float y\n"
      "property float z\nelement face 4\nproperty list uchar int vertex_indices\nend_header\n"
      "0 0 0\n1 0 0\n0 1 0\n0 0 1\n3 0 2 1\n3 0 1 3\n3 0 3 2\n3 1 2 3\n";
  for (const char* uri : {"tet.ply", "tet.off", "tet.3ds", "tet"}) {
    SCOPED_TRACE(uri);
    auto refused = ParseMeshFile(ply, uri, Eigen::Vector3d::Ones());
    ASSERT_FALSE(refused.ok());
    EXPECT_EQ(ReasonOf(refused.status()), "UNSUPPORTED_MESH_FORMAT");
    EXPECT_THAT(refused.status().message(), HasSubstr(uri));
  }
  // Under a name it does not have, a PLY file is a broken STL.
  auto as_stl = ParseMeshFile(ply, "tet.stl", Eigen::Vector3d::Ones());
  ASSERT_FALSE(as_stl.ok());
  EXPECT_EQ(ReasonOf(as_stl.status()), "MESH_PARSE_ERROR");
  auto upper = ParseMeshFile(CubeStl(), "package://robot/cube.STL", Eigen::Vector3d::Ones());
  EXPECT_TRUE(upper.ok()) << upper.status();
}

}  // namespace
}  // namespace trajopt::kinematics
