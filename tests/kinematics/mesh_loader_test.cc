// Mesh files (OBJ, STL, DAE) to triangles and hulls.

#include <cmath>
#include <string>

#include <fmt/format.h>
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "engine/kinematics/mesh_loader.h"

namespace trajopt::kinematics {
namespace {

using ::testing::HasSubstr;

// A unit cube centred at `c`, 12 triangles, as Wavefront OBJ.
std::string CubeObj(double cx = 0, double cy = 0, double cz = 0) {
  std::string obj;
  for (int i = 0; i < 8; ++i) {
    obj += fmt::format("v {} {} {}\n", cx + ((i & 1) ? 0.5 : -0.5), cy + ((i & 2) ? 0.5 : -0.5),
                       cz + ((i & 4) ? 0.5 : -0.5));
  }
  obj +=
      "f 1 3 4\nf 1 4 2\nf 5 6 8\nf 5 8 7\nf 1 2 6\nf 1 6 5\n"
      "f 3 7 8\nf 3 8 4\nf 1 5 7\nf 1 7 3\nf 2 4 8\nf 2 8 6\n";
  return obj;
}

// The same cube as ASCII STL: every triangle repeats its vertices.
std::string CubeStl() {
  const double v[8][3] = {{-.5, -.5, -.5}, {.5, -.5, -.5}, {-.5, .5, -.5}, {.5, .5, -.5},
                          {-.5, -.5, .5},  {.5, -.5, .5},  {-.5, .5, .5},  {.5, .5, .5}};
  const int f[12][3] = {{0, 2, 3}, {0, 3, 1}, {4, 5, 7}, {4, 7, 6}, {0, 1, 5}, {0, 5, 4},
                        {2, 6, 7}, {2, 7, 3}, {0, 4, 6}, {0, 6, 2}, {1, 3, 7}, {1, 7, 5}};
  std::string stl = "solid cube\n";
  for (const auto& t : f) {
    stl += " facet normal 0 0 0\n  outer loop\n";
    for (int k : t) stl += fmt::format("   vertex {} {} {}\n", v[k][0], v[k][1], v[k][2]);
    stl += "  endloop\n endfacet\n";
  }
  return stl + "endsolid cube\n";
}

// A Collada tetrahedron in a node translated by (1, 2, 3), Z up.
std::string TetrahedronDae() {
  return R"(<?xml version="1.0" encoding="utf-8"?>
<COLLADA xmlns="http://www.collada.org/2005/11/COLLADASchema" version="1.4.1">
  <asset><unit name="meter" meter="1"/><up_axis>Z_UP</up_axis></asset>
  <library_geometries>
    <geometry id="tet" name="tet">
      <mesh>
        <source id="tet-pos">
          <float_array id="tet-pos-array" count="12">0 0 0 1 0 0 0 1 0 0 0 1</float_array>
          <technique_common>
            <accessor source="#tet-pos-array" count="4" stride="3">
              <param name="X" type="float"/><param name="Y" type="float"/><param name="Z" type="float"/>
            </accessor>
          </technique_common>
        </source>
        <vertices id="tet-vtx"><input semantic="POSITION" source="#tet-pos"/></vertices>
        <triangles count="4">
          <input semantic="VERTEX" source="#tet-vtx" offset="0"/>
          <p>0 2 1 0 1 3 0 3 2 1 2 3</p>
        </triangles>
      </mesh>
    </geometry>
  </library_geometries>
  <library_visual_scenes>
    <visual_scene id="scene" name="scene">
      <node id="part" name="part">
        <translate>1 2 3</translate>
        <instance_geometry url="#tet"/>
      </node>
    </visual_scene>
  </library_visual_scenes>
  <scene><instance_visual_scene url="#scene"/></scene>
</COLLADA>
)";
}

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

}  // namespace
}  // namespace trajopt::kinematics
