#include "tests/io/test_robot.h"

#include <string>

#include <fmt/format.h>
#include <gtest/gtest.h>

namespace trajopt::io::testing {
namespace {

// Appends a chain of 7 revolute joints named <prefix>_j<i> under `parent`.
std::string Arm(const std::string& prefix, const std::string& parent, std::string* srdf) {
  std::string urdf;
  std::string previous = parent;
  *srdf += fmt::format("<group name=\"{}arm\">", prefix == "r" ? "right" : "left");
  for (int i = 0; i < 7; ++i) {
    const std::string link = fmt::format("{}_link{}", prefix, i);
    urdf += fmt::format(
        "<link name=\"{0}\"><collision><geometry><box size=\"0.05 0.05 0.2\"/></geometry>"
        "</collision></link>"
        "<joint name=\"{1}_j{2}\" type=\"revolute\"><parent link=\"{3}\"/><child link=\"{0}\"/>"
        "<origin xyz=\"0 0 0.2\"/><axis xyz=\"{4}\"/>"
        "<limit lower=\"-2.5\" upper=\"2.5\" velocity=\"{5}\" effort=\"10\"/></joint>",
        link, prefix, i, previous, i % 2 == 0 ? "0 0 1" : "0 1 0", 1 + 0.25 * i);
    *srdf += fmt::format("<joint name=\"{}_j{}\"/>", prefix, i);
    previous = link;
  }
  *srdf += "</group>";
  return urdf;
}

}  // namespace

std::shared_ptr<const kinematics::RobotModel> TestRobot() {
  std::string srdf;
  std::string urdf =
      "<robot name=\"io_test_robot\"><link name=\"base\"/><link name=\"torso_link\"/>"
      "<joint name=\"torso\" type=\"prismatic\"><parent link=\"base\"/>"
      "<child link=\"torso_link\"/><axis xyz=\"0 0 1\"/>"
      "<limit lower=\"0\" upper=\"0.3\" velocity=\"0.1\" effort=\"10\"/></joint>";
  urdf += Arm("r", "torso_link", &srdf);
  urdf += Arm("l", "torso_link", &srdf);
  urdf +=
      "<link name=\"r_tool\"/><joint name=\"r_tool_joint\" type=\"fixed\">"
      "<parent link=\"r_link6\"/><child link=\"r_tool\"/><origin xyz=\"0 0 0.1\"/></joint>";
  urdf +=
      "<link name=\"box_x\"/><link name=\"box\"/>"
      "<joint name=\"a_x\" type=\"prismatic\"><parent link=\"base\"/><child link=\"box_x\"/>"
      "<axis xyz=\"1 0 0\"/><limit lower=\"-5\" upper=\"5\" velocity=\"1\" effort=\"1\"/></joint>"
      "<joint name=\"a_y\" type=\"prismatic\"><parent link=\"box_x\"/><child link=\"box\"/>"
      "<axis xyz=\"0 1 0\"/><limit lower=\"-5\" upper=\"5\" velocity=\"1\" effort=\"1\"/></joint>";
  urdf += "</robot>";
  srdf = "<robot name=\"io_test_robot\">"
         "<virtual_joint name=\"virtual_joint\" type=\"fixed\" parent_frame=\"world\" "
         "child_link=\"base\"/>" +
         srdf +
         "<group name=\"active\"><joint name=\"a_x\"/><joint name=\"a_y\"/></group>"
         "<group name=\"torso\"><joint name=\"torso\"/></group></robot>";
  kinematics::RobotSource source;
  source.urdf_xml = urdf;
  source.srdf_xml = srdf;
  source.name = "io_test_robot.urdf";
  auto model = kinematics::RobotModel::Load(source);
  EXPECT_TRUE(model.ok()) << model.status();
  return model.ok() ? *model : nullptr;
}

}  // namespace trajopt::io::testing
