// Every kind of bad input returns an error with a stable reason and a message
// naming the element and the file; nothing crashes or throws.

#include <algorithm>
#include <filesystem>
#include <string>

#include <fmt/format.h>
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "engine/kinematics/robot_model.h"
#include "tests/kinematics/kinematics_test_util.h"

namespace trajopt::kinematics {
namespace {

using ::testing::HasSubstr;
using testing::SourceFromStrings;
using testing::TempDir;
using testing::Urdf;

const char* kTwoLinks = R"(
  <link name="a"/>
  <link name="b"/>
  <joint name="j" type="revolute">
    <parent link="a"/><child link="b"/><axis xyz="0 0 1"/>
    <limit lower="-1" upper="1" effort="1" velocity="1"/>
  </joint>)";

// A link with one collision element of geometry `geometry` and origin `origin`.
std::string OneLink(const std::string& geometry, const std::string& origin = "0 0 0") {
  return Urdf(R"(<link name="body"><collision><origin xyz=")" + origin + R"("/><geometry>)" +
              geometry + "</geometry></collision></link>");
}

std::string Srdf(const std::string& body) { return "<robot name=\"test\">" + body + "</robot>"; }

// Loads and expects failure with `reason` and every one of `parts` in the message.
void ExpectError(const RobotSource& source, const std::string& reason,
                 const std::vector<std::string>& parts, const LoadOptions& options = {}) {
  auto model = RobotModel::Load(source, options);
  ASSERT_FALSE(model.ok()) << "loaded, expected " << reason;
  EXPECT_EQ(ReasonOf(model.status()), reason) << model.status();
  for (const auto& part : parts) {
    EXPECT_THAT(std::string(model.status().message()), HasSubstr(part));
  }
}

TEST(BadUrdf, MalformedXmlIsAParseErrorWithTheLine) {
  ExpectError(SourceFromStrings("<robot name=\"x\">\n<link name=\"a\">\n</robot>"),
              "URDF_PARSE_ERROR", {"test.urdf: line", "malformed XML"});
}

TEST(BadUrdf, RootElementMustBeRobot) {
  ExpectError(SourceFromStrings("<model name=\"x\"/>"), "URDF_PARSE_ERROR",
              {"test.urdf", "<robot>"});
}

TEST(BadUrdf, RevoluteJointWithoutLimitsIsRejectedByUrdfdom) {
  ExpectError(SourceFromStrings(Urdf(R"(<link name="a"/><link name="b"/>
      <joint name="j" type="revolute"><parent link="a"/><child link="b"/></joint>)")),
              "URDF_PARSE_ERROR", {"test.urdf", "j"});
}

// A chain of `links` links joined by fixed joints.
std::string Chain(int links) {
  std::string body = "<link name=\"l0\"/>";
  for (int i = 1; i < links; ++i) {
    body += fmt::format(R"(<link name="l{0}"/><joint name="j{0}" type="fixed">
        <parent link="l{1}"/><child link="l{0}"/></joint>)",
                        i, i - 1);
  }
  return Urdf(body);
}

TEST(BadUrdf, MoreLinksThanTheLimitAreRefused) {
  ExpectError(SourceFromStrings(Chain(kMaxLinks + 1)), "TOO_MANY_LINKS",
              {"test.urdf: 1001 links; at most 1000"});
  auto at_limit = RobotModel::Load(SourceFromStrings(Chain(kMaxLinks)));
  ASSERT_TRUE(at_limit.ok()) << at_limit.status();
  EXPECT_EQ((*at_limit)->links().size(), static_cast<size_t>(kMaxLinks));
}

TEST(BadUrdf, DuplicateLinkName) {
  ExpectError(SourceFromStrings(Urdf(R"(<link name="a"/><link name="a"/>)")), "DUPLICATE_NAME",
              {"test.urdf", "link 'a' is defined twice"});
}

TEST(BadUrdf, DuplicateJointName) {
  ExpectError(SourceFromStrings(Urdf(std::string(kTwoLinks) + R"(<link name="c"/>
      <joint name="j" type="fixed"><parent link="b"/><child link="c"/></joint>)")),
              "DUPLICATE_NAME", {"test.urdf", "joint 'j' is defined twice"});
}

TEST(BadUrdf, ExpandedFloatingJointNameClashingWithAUrdfJoint) {
  ExpectError(SourceFromStrings(Urdf(R"(<link name="a"/><link name="b"/><link name="c"/>
      <joint name="f" type="floating"><parent link="a"/><child link="b"/></joint>
      <joint name="f_x" type="fixed"><parent link="b"/><child link="c"/></joint>)")),
              "DUPLICATE_NAME", {"joint 'f_x' is defined twice"});
}

// Found by the URDF fuzzer: the engine's XML reader and urdfdom's read an
// unterminated entity differently, and the joint urdfdom did not know by that
// name was dereferenced as null.
TEST(BadUrdf, NamesTheTwoXmlReadersReadDifferentlyAreRefused) {
  ExpectError(SourceFromStrings(Urdf(R"(<link name="a"/><link name="b"/>
      <joint name="j&x" type="fixed"><parent link="a"/><child link="b"/></joint>)")),
              "URDF_PARSE_ERROR", {"test.urdf", "joint 'j&x'", "read differently by urdfdom"});
  ExpectError(SourceFromStrings(Urdf(R"(<link name="a"/>
      <link name="b&y"><collision><geometry><box size="1 1 1"/></geometry></collision></link>
      <joint name="j" type="fixed"><parent link="a"/><child link="b&y"/></joint>)")),
              "URDF_PARSE_ERROR", {"test.urdf", "link 'b&y'", "read differently by urdfdom"});
}

TEST(BadUrdf, JointNamingAnUnknownLink) {
  ExpectError(SourceFromStrings(Urdf(R"(<link name="a"/>
      <joint name="j" type="fixed"><parent link="a"/><child link="ghost"/></joint>)")),
              "UNKNOWN_LINK", {"test.urdf", "joint 'j'", "link 'ghost' is not defined"});
}

TEST(BadUrdf, JointCycleDetachedFromTheRoot) {
  // urdfdom accepts this: root r, and b <-> c joined both ways.
  ExpectError(SourceFromStrings(Urdf(R"(<link name="r"/><link name="b"/><link name="c"/>
      <joint name="bc" type="fixed"><parent link="b"/><child link="c"/></joint>
      <joint name="cb" type="fixed"><parent link="c"/><child link="b"/></joint>)")),
              "JOINT_CYCLE", {"test.urdf", "not connected to the root 'r'"});
}

TEST(BadUrdf, LinkWithTwoParentJointsIsAKinematicLoop) {
  ExpectError(SourceFromStrings(Urdf(R"(<link name="a"/><link name="b"/><link name="c"/>
      <joint name="ab" type="fixed"><parent link="a"/><child link="b"/></joint>
      <joint name="ac" type="fixed"><parent link="a"/><child link="c"/></joint>
      <joint name="bc" type="fixed"><parent link="b"/><child link="c"/></joint>)")),
              "JOINT_CYCLE", {"link 'c' is the child of both joint 'ac' and joint 'bc'"});
}

TEST(BadUrdf, EveryLinkHavingAParentIsACycle) {
  ExpectError(SourceFromStrings(Urdf(R"(<link name="a"/><link name="b"/>
      <joint name="ab" type="fixed"><parent link="a"/><child link="b"/></joint>
      <joint name="ba" type="fixed"><parent link="b"/><child link="a"/></joint>)")),
              "JOINT_CYCLE", {"test.urdf", "cycle"});
}

TEST(BadUrdf, TwoRoots) {
  ExpectError(SourceFromStrings(Urdf(R"(<link name="a"/><link name="b"/>)")), "MULTIPLE_ROOTS",
              {"links 'a', 'b' have no parent joint"});
}

TEST(BadUrdf, NonFiniteJointOrigin) {
  ExpectError(SourceFromStrings(Urdf(R"(<link name="a"/><link name="b"/>
      <joint name="j" type="fixed"><parent link="a"/><child link="b"/>
      <origin xyz="0 nan 0"/></joint>)")),
              "NON_FINITE_VALUE",
              {"test.urdf: line 5: joint 'j': <origin xyz=\"0 nan 0\"> is not finite"});
}

TEST(BadUrdf, NonFiniteBoxSize) {
  ExpectError(SourceFromStrings(OneLink(R"(<box size="1 inf 1"/>)")), "NON_FINITE_VALUE",
              {"test.urdf: line 3: link 'body': <box size=\"1 inf 1\"> is not finite"});
}

TEST(BadUrdf, NonFiniteCollisionOrigin) {
  ExpectError(SourceFromStrings(OneLink(R"(<sphere radius="1"/>)", "0 0 inf")), "NON_FINITE_VALUE",
              {"link 'body': <origin xyz=\"0 0 inf\">"});
}

TEST(BadUrdf, ZeroSizedBox) {
  ExpectError(SourceFromStrings(OneLink(R"(<box size="1 0 1"/>)")), "INVALID_SHAPE_SIZE",
              {"test.urdf: link 'body' collision 0", "box size"});
}

// urdfdom drops a collision element it cannot read and keeps the link, so a
// plan would pass through the shape the URDF meant: each is refused, naming
// the link and the element.
TEST(BadUrdf, CollisionGeometryThatCannotBeReadIsRefused) {
  const std::pair<std::string, std::string> cases[] = {
      {R"(<box size="0.1 0.1"/>)", R"(<box> size="0.1 0.1" must be 3 numbers)"},
      {R"(<box size="0.1 0.1 0.1 0.1"/>)", R"(<box> size="0.1 0.1 0.1 0.1" must be 3 numbers)"},
      {R"(<box/>)", "<box> needs the attribute 'size'"},
      {R"(<cylinder radius="abc" length="1"/>)", R"(<cylinder> radius="abc" must be 1 number)"},
      {R"(<cylinder radius="0.1"/>)", "<cylinder> needs the attribute 'length'"},
      {R"(<sphere/>)", "<sphere> needs the attribute 'radius'"},
      {R"(<sphere radius="0.1m"/>)", R"(<sphere> radius="0.1m" must be 1 number)"},
      {"", "<geometry> names no shape"},
      {R"(<sphere radius="1"/><box size="1 1 1"/>)", "<geometry> names more than one shape"},
      {R"(<capsule radius="1" length="1"/>)", "<capsule> is not a shape URDF defines"},
      {R"(<mesh filename="m.stl" scale="1 2"/>)", R"(<mesh> scale="1 2" must be 3 numbers)"},
      {R"(<mesh/>)", "<mesh> needs the attribute 'filename'"},
  };
  for (const auto& [geometry, message] : cases) {
    SCOPED_TRACE(geometry);
    ExpectError(SourceFromStrings(OneLink(geometry)), "INVALID_GEOMETRY",
                {"test.urdf: line 3: link 'body' collision 0: " + message});
  }
  ExpectError(SourceFromStrings(OneLink(R"(<sphere radius="1"/>)", "0 0")), "INVALID_GEOMETRY",
              {R"(link 'body' collision 0: <origin> xyz="0 0" must be 3 numbers)"});
  ExpectError(SourceFromStrings(Urdf(R"(<link name="body"><collision/></link>)")),
              "INVALID_GEOMETRY", {"link 'body' collision 0: <collision> has no <geometry>"});
  // The second element of a link is named by its index.
  ExpectError(SourceFromStrings(Urdf(R"(<link name="body">
      <collision><geometry><sphere radius="1"/></geometry></collision>
      <collision><geometry><box size="1 1"/></geometry></collision></link>)")),
              "INVALID_GEOMETRY", {"link 'body' collision 1: <box>"});
}

TEST(BadUrdf, NegativeVelocityLimitAndFarOriginsAreRefused) {
  ExpectError(SourceFromStrings(Urdf(R"(<link name="a"/><link name="b"/>
      <joint name="j" type="revolute"><parent link="a"/><child link="b"/><axis xyz="0 0 1"/>
      <limit lower="-1" upper="1" effort="1" velocity="-2"/></joint>)")),
              "INVALID_LIMITS", {"joint 'j': velocity limit -2 is negative"});
  ExpectError(SourceFromStrings(Urdf(R"(<link name="a"/><link name="b"/>
      <joint name="j" type="fixed"><origin xyz="1e300 0 0"/><parent link="a"/>
      <child link="b"/></joint>)")),
              "COORDINATE_OUT_OF_RANGE", {"joint 'j': origin: position (1e+300, 0, 0) is farther"});
  ExpectError(SourceFromStrings(OneLink(R"(<sphere radius="1"/>)", "0 0 1e300")),
              "COORDINATE_OUT_OF_RANGE", {"link 'body' collision 0: origin"});
}

TEST(BadUrdf, NegativeCylinderRadius) {
  ExpectError(SourceFromStrings(OneLink(R"(<cylinder radius="-0.1" length="1"/>)")),
              "INVALID_SHAPE_SIZE", {"link 'body' collision 0", "cylinder radius"});
}

TEST(BadUrdf, ZeroJointAxis) {
  ExpectError(SourceFromStrings(Urdf(R"(<link name="a"/><link name="b"/>
      <joint name="j" type="continuous"><parent link="a"/><child link="b"/>
      <axis xyz="0 0 0"/></joint>)")),
              "INVALID_AXIS", {"test.urdf", "joint 'j'", "axis is zero"});
}

// Found by urdf_srdf_fuzzer: normalizing (0, 1, 1e300) squared it to
// infinity and gave a zero axis.
TEST(BadUrdf, AnAxisWithAHugeComponentBecomesItsUnitDirection) {
  auto model = RobotModel::Load(SourceFromStrings(Urdf(R"(<link name="a"/><link name="b"/>
      <joint name="j" type="continuous"><parent link="a"/><child link="b"/>
      <axis xyz="0 1 1e300"/></joint>)")));
  ASSERT_TRUE(model.ok()) << model.status();
  const auto& joints = (*model)->joints();
  const auto j = std::find_if(joints.begin(), joints.end(),
                              [](const auto& joint) { return joint.name == "j"; });
  ASSERT_NE(j, joints.end());
  EXPECT_NEAR(j->axis.norm(), 1.0, 1e-12);
  EXPECT_NEAR(j->axis.z(), 1.0, 1e-12);
}

TEST(BadUrdf, LowerLimitAboveUpper) {
  ExpectError(SourceFromStrings(Urdf(R"(<link name="a"/><link name="b"/>
      <joint name="j" type="prismatic"><parent link="a"/><child link="b"/><axis xyz="1 0 0"/>
      <limit lower="1" upper="-1" effort="1" velocity="1"/></joint>)")),
              "INVALID_LIMITS", {"joint 'j'", "lower limit 1 is above upper limit -1"});
}

TEST(BadUrdf, MimicOfAnUnknownJoint) {
  ExpectError(SourceFromStrings(Urdf(R"(<link name="a"/><link name="b"/>
      <joint name="j" type="continuous"><parent link="a"/><child link="b"/>
      <mimic joint="nobody"/></joint>)")),
              "UNKNOWN_JOINT", {"joint 'j'", "mimics joint 'nobody'"});
}

TEST(BadUrdf, MimicOfAFixedJoint) {
  ExpectError(SourceFromStrings(Urdf(R"(<link name="a"/><link name="b"/><link name="c"/>
      <joint name="f" type="fixed"><parent link="a"/><child link="b"/></joint>
      <joint name="j" type="continuous"><parent link="b"/><child link="c"/>
      <mimic joint="f"/></joint>)")),
              "INVALID_MIMIC", {"joint 'j'", "mimics joint 'f', which does not move"});
}

TEST(BadOptions, NegativeHullBudget) {
  ExpectError(SourceFromStrings(Urdf("<link name=\"a\"/>")), "INVALID_OPTIONS",
              {"LoadOptions.max_hull_vertices = -3"}, {.max_hull_vertices = -3});
}

// --- meshes --------------------------------------------------------------

std::string MeshLink(const std::string& uri, const std::string& scale = "1 1 1") {
  return OneLink("<mesh filename=\"" + uri + "\" scale=\"" + scale + "\"/>");
}

const char* kTetrahedronObj =
    "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 3 2\nf 1 2 4\nf 1 4 3\nf 2 3 4\n";

TEST(BadMesh, MissingFile) {
  TempDir dir;
  const std::string urdf = dir.Write("robot.urdf", MeshLink("package://meshes/missing.obj"));
  auto source = RobotSourceFromFiles(urdf, "");
  ASSERT_TRUE(source.ok()) << source.status();
  ExpectError(*source, "MESH_NOT_FOUND",
              {urdf, "link 'body' collision 0", "mesh 'package://meshes/missing.obj' not found"});
}

TEST(BadMesh, DotDotOutsideTheRoot) {
  TempDir dir;
  dir.Write("secret.obj", kTetrahedronObj);
  const std::string urdf = dir.Write("model/robot.urdf", MeshLink("../secret.obj"));
  auto source = RobotSourceFromFiles(urdf, "");
  ASSERT_TRUE(source.ok()) << source.status();
  ExpectError(*source, "MESH_OUTSIDE_ROOT",
              {urdf, "link 'body'", "mesh '../secret.obj'", "outside the folder"});
}

TEST(BadMesh, AbsoluteFileUriOutsideTheRoot) {
  TempDir dir;
  const std::string secret = dir.Write("secret.obj", kTetrahedronObj);
  const std::string urdf = dir.Write("model/robot.urdf", MeshLink("file://" + secret));
  auto source = RobotSourceFromFiles(urdf, "");
  ASSERT_TRUE(source.ok()) << source.status();
  ExpectError(*source, "MESH_OUTSIDE_ROOT", {"outside the folder"});
}

TEST(BadMesh, SymlinkLeadingOutsideTheRoot) {
  TempDir dir;
  const std::string secret = dir.Write("secret.obj", kTetrahedronObj);
  const std::string urdf = dir.Write("model/robot.urdf", MeshLink("package://model/link.obj"));
  std::filesystem::create_symlink(secret, dir.path() / "model" / "link.obj");
  auto source = RobotSourceFromFiles(urdf, "");
  ASSERT_TRUE(source.ok()) << source.status();
  ExpectError(*source, "MESH_OUTSIDE_ROOT", {"through a symlink", "outside the folder"});
}

TEST(BadMesh, EmptyMesh) {
  ExpectError(SourceFromStrings(MeshLink("empty.obj"), "", {{"empty.obj", "v 0 0 0\nv 1 0 0\n"}}),
              "EMPTY_MESH", {"test.urdf: link 'body' collision 0", "empty.obj"});
}

// Meshes as shipped: fins and duplicated faces (an edge of three
// triangles), and flat panels, load; only a mesh with no area is refused.
TEST(MeshesAsShipped, NonManifoldAndFlatMeshesLoad) {
  for (const auto& [name, obj] : std::vector<std::pair<std::string, std::string>>{
           {"fin.obj", std::string(kTetrahedronObj) + "v 1 1 1\nf 1 2 5\n"},
           {"flat.obj", "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1 2 3\nf 1 3 4\n"}}) {
    auto model = RobotModel::Load(SourceFromStrings(MeshLink(name), "", {{name, obj}}));
    ASSERT_TRUE(model.ok()) << name << ": " << model.status();
    EXPECT_EQ((*model)->links()[0].collision.size(), 1u) << name;
  }
  ExpectError(SourceFromStrings(MeshLink("line.obj"), "",
                                {{"line.obj", "v 0 0 0\nv 1 0 0\nv 2 0 0\nf 1 2 3\n"}}),
              "DEGENERATE_MESH", {"link 'body' collision 0", "line.obj", "3 points not on one line"});
}

TEST(BadMesh, ZeroScale) {
  ExpectError(SourceFromStrings(MeshLink("tet.obj", "1 0 1"), "", {{"tet.obj", kTetrahedronObj}}),
              "INVALID_SCALE", {"link 'body' collision 0", "tet.obj", "scale (1, 0, 1)"});
}

TEST(BadMesh, NegativeScale) {
  ExpectError(SourceFromStrings(MeshLink("tet.obj", "-1 1 1"), "", {{"tet.obj", kTetrahedronObj}}),
              "INVALID_SCALE", {"tet.obj", "must be positive"});
}

TEST(BadMesh, NonFiniteScale) {
  ExpectError(SourceFromStrings(MeshLink("tet.obj", "1 nan 1"), "", {{"tet.obj", kTetrahedronObj}}),
              "NON_FINITE_VALUE", {"link 'body': <mesh", "scale=\"1 nan 1\">"});
}

TEST(BadMesh, BytesThatAreNoMesh) {
  ExpectError(SourceFromStrings(MeshLink("junk.stl"), "", {{"junk.stl", "\x01\x02garbage"}}),
              "MESH_PARSE_ERROR", {"link 'body' collision 0", "junk.stl", "cannot read"});
}

TEST(BadFiles, MissingUrdfFile) {
  auto source = RobotSourceFromFiles("/nonexistent/robot.urdf", "");
  ASSERT_FALSE(source.ok());
  EXPECT_EQ(ReasonOf(source.status()), "FILE_NOT_FOUND");
  EXPECT_THAT(std::string(source.status().message()), HasSubstr("/nonexistent/robot.urdf"));
}

TEST(MeshUris, PackageFileAndRelativeFormsResolveInsideTheUrdfsPackage) {
  TempDir dir;
  dir.Write("pkg/package.xml", "<package format=\"3\"><name>pkg</name></package>");
  dir.Write("pkg/meshes/a.obj", kTetrahedronObj);
  const std::string urdf = dir.Write("pkg/urdf/robot.urdf", "");
  auto source = RobotSourceFromFiles(urdf, "");
  ASSERT_TRUE(source.ok()) << source.status();
  for (const std::string& uri : std::vector<std::string>{
           "package://pkg/meshes/a.obj", "package://other_name/meshes/a.obj",
           "package://meshes/a.obj", "../meshes/a.obj", "file://../meshes/a.obj",
           "file://" + (dir.path() / "pkg/meshes/a.obj").string()}) {
    auto bytes = source->read_mesh(uri);
    ASSERT_TRUE(bytes.ok()) << uri << ": " << bytes.status();
    EXPECT_EQ(*bytes, kTetrahedronObj);
  }
}

// package://NAME is the package whose package.xml names NAME, wherever its
// folder is called: beside the URDF's package (a package path) or above it.
TEST(MeshUris, PackagesAreFoundByTheirPackageXmlName) {
  TempDir dir;
  dir.Write("ws/src/robot_description/package.xml",
            "<package format=\"3\"><name>my_robot_description</name></package>");
  dir.Write("ws/src/robot_description/meshes/a.obj", kTetrahedronObj);
  dir.Write("ws/src/grippers/hand/package.xml",
            "<package format=\"2\"><name>hand_description</name></package>");
  dir.Write("ws/src/grippers/hand/meshes/b.obj", kTetrahedronObj);
  dir.Write("ws/src/grippers/hand/secret.txt", "not a mesh");
  const std::string urdf = dir.Write("ws/src/robot_description/urdf/robot.urdf", "");

  auto alone = RobotSourceFromFiles(urdf, "");
  ASSERT_TRUE(alone.ok()) << alone.status();
  EXPECT_TRUE(alone->read_mesh("package://my_robot_description/meshes/a.obj").ok());
  // The other package is not above the URDF: only a package path finds it.
  EXPECT_EQ(ReasonOf(alone->read_mesh("package://hand_description/meshes/b.obj").status()),
            "MESH_NOT_FOUND");

  auto source = RobotSourceFromFiles(urdf, "", {(dir.path() / "ws/src").string()});
  ASSERT_TRUE(source.ok()) << source.status();
  auto b = source->read_mesh("package://hand_description/meshes/b.obj");
  ASSERT_TRUE(b.ok()) << b.status();
  EXPECT_EQ(*b, kTetrahedronObj);
  // Inside a package, never out of it.
  EXPECT_EQ(ReasonOf(source->read_mesh("package://hand_description/../../x.obj").status()),
            "MESH_OUTSIDE_ROOT");
  EXPECT_EQ(ReasonOf(RobotSourceFromFiles(urdf, "", {"/nonexistent/ws"}).status()),
            "FILE_NOT_FOUND");
}

// --- SRDF ---------------------------------------------------------------

TEST(BadSrdf, MalformedXml) {
  ExpectError(SourceFromStrings(Urdf(kTwoLinks), "<robot>\n<group name=\"g\">\n</robot>"),
              "SRDF_PARSE_ERROR", {"test.srdf: line", "malformed XML"});
}

TEST(BadSrdf, GroupNamingAnUnknownJoint) {
  ExpectError(
      SourceFromStrings(Urdf(kTwoLinks),
                        Srdf(R"(<group name="g"><joint name="j"/><joint name="ghost"/></group>)")),
      "UNKNOWN_JOINT", {"test.srdf: line 1", "group 'g': joint 'ghost' is not defined"});
}

TEST(BadSrdf, GroupNamingAnUnknownLink) {
  ExpectError(
      SourceFromStrings(Urdf(kTwoLinks), Srdf(R"(<group name="g"><link name="z"/></group>)")),
      "UNKNOWN_LINK", {"test.srdf", "group 'g': link 'z' is not defined"});
}

TEST(BadSrdf, ChainWithAnUnknownTip) {
  ExpectError(
      SourceFromStrings(Urdf(kTwoLinks),
                        Srdf(R"(<group name="g"><chain base_link="a" tip_link="z"/></group>)")),
      "UNKNOWN_LINK", {"group 'g': chain link 'z' is not defined"});
}

TEST(BadSrdf, ChainWhoseBaseIsNotAnAncestorOfItsTip) {
  ExpectError(
      SourceFromStrings(Urdf(kTwoLinks),
                        Srdf(R"(<group name="g"><chain base_link="b" tip_link="a"/></group>)")),
      "INVALID_CHAIN", {"group 'g': chain base 'b' is not an ancestor of tip 'a'"});
}

TEST(BadSrdf, UnknownSubgroup) {
  ExpectError(
      SourceFromStrings(Urdf(kTwoLinks), Srdf(R"(<group name="g"><group name="h"/></group>)")),
      "UNKNOWN_GROUP", {"group 'g': subgroup 'h' is not defined"});
}

TEST(BadSrdf, GroupsContainingEachOther) {
  ExpectError(SourceFromStrings(Urdf(kTwoLinks), Srdf(R"(<group name="g"><group name="h"/></group>
                                                    <group name="h"><group name="g"/></group>)")),
              "GROUP_CYCLE", {"contains itself"});
}

TEST(BadSrdf, DuplicateGroup) {
  ExpectError(SourceFromStrings(Urdf(kTwoLinks), Srdf(R"(<group name="g"/><group name="g"/>)")),
              "DUPLICATE_NAME", {"test.srdf", "group 'g' is defined twice"});
}

TEST(BadSrdf, GroupStateOfAnUnknownGroup) {
  ExpectError(
      SourceFromStrings(
          Urdf(kTwoLinks),
          Srdf(R"(<group_state name="s" group="g"><joint name="j" value="0"/></group_state>)")),
      "UNKNOWN_GROUP", {"group_state 's': group 'g' is not defined"});
}

TEST(BadSrdf, GroupStateNamingAJointOutsideItsGroup) {
  const std::string urdf = Urdf(std::string(kTwoLinks) + R"(<link name="c"/>
      <joint name="k" type="continuous"><parent link="b"/><child link="c"/></joint>)");
  ExpectError(SourceFromStrings(urdf, Srdf(R"(<group name="g"><joint name="j"/></group>
      <group_state name="s" group="g"><joint name="k" value="0"/></group_state>)")),
              "JOINT_NOT_IN_GROUP", {"group_state 's': joint 'k' is not in group 'g'"});
}

TEST(BadSrdf, GroupStateWithANonFiniteValue) {
  ExpectError(SourceFromStrings(Urdf(kTwoLinks), Srdf(R"(<group name="g"><joint name="j"/></group>
      <group_state name="s" group="g"><joint name="j" value="inf"/></group_state>)")),
              "NON_FINITE_VALUE", {"test.srdf: line 2", "joint 'j'", "not finite"});
}

TEST(BadSrdf, GroupStateWithAValueThatIsNoNumber) {
  ExpectError(SourceFromStrings(Urdf(kTwoLinks), Srdf(R"(<group name="g"><joint name="j"/></group>
      <group_state name="s" group="g"><joint name="j" value="half"/></group_state>)")),
              "SRDF_PARSE_ERROR", {"joint 'j': value 'half' is not a number"});
}

// MoveIt warns and goes on; so does the loader (Tesseract SRDFs name world
// objects in their disabled pairs).
TEST(BadSrdf, DisabledPairNamingAnUnknownLinkIsAWarning) {
  auto model = RobotModel::Load(SourceFromStrings(
      Urdf(kTwoLinks), Srdf(R"(<disable_collisions link1="a" link2="z" reason="Never"/>)")));
  ASSERT_TRUE(model.ok()) << model.status();
  ASSERT_EQ((*model)->warnings().size(), 1u);
  EXPECT_THAT((*model)->warnings()[0], HasSubstr("test.srdf: line 1: disable_collisions: link "
                                                 "'z' is not defined; pair ignored"));
}

TEST(BadSrdf, VirtualJointOfUnknownType) {
  ExpectError(
      SourceFromStrings(
          Urdf(kTwoLinks),
          Srdf(R"(<virtual_joint name="w" type="wobbly" parent_frame="world" child_link="a"/>)")),
      "SRDF_PARSE_ERROR", {"'w': type 'wobbly'"});
}

TEST(Srdf, VirtualJointInAGroupStandsForTheBaseDofs) {
  const std::string srdf = Srdf(R"(
      <virtual_joint name="world_joint" type="planar" parent_frame="odom" child_link="a"/>
      <group name="all"><joint name="world_joint"/><joint name="j"/></group>
      <group_state name="s" group="all"><joint name="world_joint" value="1 2 0.5"/></group_state>)");
  auto planar =
      RobotModel::Load(SourceFromStrings(Urdf(kTwoLinks), srdf), {.base = BaseJoint::kPlanar});
  ASSERT_TRUE(planar.ok()) << planar.status();
  EXPECT_EQ((*planar)->FindGroup("all")->dofs, (std::vector<int>{0, 1, 2, 3}));
  EXPECT_EQ((*planar)->FindGroupState("all", "s")->values,
            (Eigen::VectorXd(4) << 1, 2, 0.5, 0).finished());
  auto fixed = RobotModel::Load(SourceFromStrings(Urdf(kTwoLinks), Srdf(R"(
      <virtual_joint name="world_joint" type="planar" parent_frame="odom" child_link="a"/>
      <group name="all"><joint name="world_joint"/><joint name="j"/></group>)")),
                                {.base = BaseJoint::kNone});
  ASSERT_TRUE(fixed.ok()) << fixed.status();
  EXPECT_EQ((*fixed)->FindGroup("all")->dofs, (std::vector<int>{0}));
}

// As MoveIt reads an SRDF: a planar virtual joint on the root is the base,
// its variables named after it; a floating one is where a fixed arm stands.
TEST(Srdf, APlanarVirtualJointMakesTheBaseWithMoveItsNames) {
  auto planar = RobotModel::Load(SourceFromStrings(Urdf(kTwoLinks), Srdf(R"(
      <virtual_joint name="world_joint" type="planar" parent_frame="odom" child_link="a"/>
      <virtual_joint name="world_joint" type="planar" parent_frame="world" child_link="a"/>
      <group name="all"><joint name="world_joint"/><joint name="j"/></group>)")));
  ASSERT_TRUE(planar.ok()) << planar.status();
  const RobotModel& m = **planar;
  EXPECT_EQ(m.base_joint(), BaseJoint::kPlanar);
  ASSERT_EQ(m.num_dofs(), 4);
  EXPECT_EQ(m.dof_name(0), "world_joint/x");
  EXPECT_EQ(m.dof_name(1), "world_joint/y");
  EXPECT_EQ(m.dof_name(2), "world_joint/theta");
  EXPECT_TRUE(m.FindLink("a_world_joint_x"));
  EXPECT_EQ(m.FindGroup("all")->dofs, (std::vector<int>{0, 1, 2, 3}));
  ASSERT_EQ(m.warnings().size(), 1u);
  EXPECT_THAT(m.warnings()[0], HasSubstr("virtual_joint 'world_joint' is defined again"));

  auto floating = RobotModel::Load(SourceFromStrings(Urdf(kTwoLinks), Srdf(R"(
      <virtual_joint name="v" type="floating" parent_frame="world" child_link="a"/>)")));
  ASSERT_TRUE(floating.ok()) << floating.status();
  EXPECT_EQ((*floating)->base_joint(), BaseJoint::kNone);
  EXPECT_EQ((*floating)->num_dofs(), 1);
  ASSERT_EQ((*floating)->warnings().size(), 1u);
  EXPECT_THAT((*floating)->warnings()[0], HasSubstr("'v' is floating"));
  auto asked = RobotModel::Load(SourceFromStrings(Urdf(kTwoLinks), Srdf(R"(
      <virtual_joint name="v" type="floating" parent_frame="world" child_link="a"/>)")),
                                {.base = BaseJoint::kFloating});
  ASSERT_TRUE(asked.ok()) << asked.status();
  EXPECT_EQ((*asked)->dof_name(0), "v/trans_x");
  EXPECT_EQ((*asked)->dof_name(5), "v/roll");
}

TEST(Srdf, AMovingVirtualJointMustBeTheRootsOnlyOne) {
  ExpectError(SourceFromStrings(Urdf(kTwoLinks), Srdf(R"(
      <virtual_joint name="w" type="planar" parent_frame="world" child_link="b"/>)")),
              "INVALID_VIRTUAL_JOINT", {"line", "'w' (planar): child link 'b' is not the URDF root 'a'"});
  ExpectError(SourceFromStrings(Urdf(kTwoLinks), Srdf(R"(
      <virtual_joint name="w" type="planar" parent_frame="world" child_link="a"/>
      <virtual_joint name="v" type="floating" parent_frame="world" child_link="a"/>)")),
              "INVALID_VIRTUAL_JOINT", {"'v' (floating): the root already has virtual_joint 'w'"});
}

}  // namespace
}  // namespace trajopt::kinematics
