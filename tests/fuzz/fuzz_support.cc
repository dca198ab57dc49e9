#include "tests/fuzz/fuzz_support.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>

#include <fmt/format.h>

#include "engine/collision/robot_geometry.h"
#include "engine/common/geometry.h"
#include "engine/kinematics/kinematics_state.h"

namespace trajopt::fuzz {
namespace {

using kinematics::JointType;
using kinematics::RobotModel;

void Expect(bool holds, std::string_view what, std::string_view detail = "") {
  if (!holds) Fail(what, detail);
}

bool IsDof(const RobotModel& model, int dof) { return dof >= 0 && dof < model.num_dofs(); }

void CheckLinksAndJoints(const RobotModel& model) {
  const int links = static_cast<int>(model.links().size());
  const int joints = static_cast<int>(model.joints().size());
  Expect(links >= 1, "model without links");
  Expect(model.links()[0].parent_joint == -1, "link 0 is not the root");
  for (int j = 0; j < joints; ++j) {
    const kinematics::Joint& joint = model.joints()[j];
    Expect(joint.parent_link >= 0 && joint.parent_link < joint.child_link &&
               joint.child_link < links,
           "joint links out of topological order", joint.name);
    Expect(model.links()[joint.child_link].parent_joint == j, "child link's parent joint differs",
           joint.name);
    Expect(Accepted(ValidatePose(joint.X_PJ, joint.name), "joint origin"), "invalid joint origin",
           joint.name);
    if (joint.type != JointType::kFixed) {
      Expect(joint.axis.allFinite() && std::abs(joint.axis.norm() - 1) < 1e-9,
             "moving joint axis is not a unit vector", joint.name);
    }
    if (joint.dof >= 0) {
      Expect(IsDof(model, joint.dof) && model.dof_joint(joint.dof) == j,
             "joint and DOF tables disagree", joint.name);
      Expect(joint.type != JointType::kFixed, "fixed joint with a DOF", joint.name);
    }
    if (joint.mimic_dof >= 0) {
      Expect(IsDof(model, joint.mimic_dof) && joint.dof == -1, "mimic joint DOF out of range",
             joint.name);
      Expect(std::isfinite(joint.mimic_multiplier) && std::isfinite(joint.mimic_offset),
             "mimic factors not finite", joint.name);
    }
  }
  for (int l = 1; l < links; ++l) {
    const int parent = model.links()[l].parent_joint;
    Expect(parent >= 0 && parent < joints && model.joints()[parent].child_link == l,
           "non-root link without its joint", model.links()[l].name);
  }
  for (const kinematics::Link& link : model.links()) {
    for (const kinematics::CollisionGeometry& g : link.collision) {
      Expect(Accepted(ValidateShape(g.shape, link.name), "collision shape"),
             "invalid collision shape kept", link.name);
      Expect(Accepted(ValidatePose(g.X_LG, link.name), "collision pose"),
             "invalid collision pose kept", link.name);
    }
  }
}

void CheckDofs(const RobotModel& model) {
  const int n = model.num_dofs();
  Expect(model.lower_limits().size() == n && model.upper_limits().size() == n &&
             model.velocity_limits().size() == n && model.default_configuration().size() == n,
         "limit vectors differ from the DOF count");
  for (int d = 0; d < n; ++d) {
    const double lower = model.lower_limits()(d), upper = model.upper_limits()(d);
    const std::string name = model.dof_name(d);
    Expect(!std::isnan(lower) && !std::isnan(upper) && lower <= upper, "limits out of order", name);
    Expect(model.velocity_limits()(d) > 0, "velocity limit not positive", name);
    const double q = model.default_configuration()(d);
    Expect(std::isfinite(q) && q >= lower && q <= upper, "default outside the limits", name);
  }
  for (int l = 0; l < static_cast<int>(model.links().size()); ++l) {
    const std::vector<int>& dofs = model.supporting_dofs(l);
    Expect(std::is_sorted(dofs.begin(), dofs.end()) &&
               std::adjacent_find(dofs.begin(), dofs.end()) == dofs.end(),
           "supporting DOFs not ascending", model.links()[l].name);
    for (int d : dofs) Expect(IsDof(model, d), "supporting DOF out of range", model.links()[l].name);
    for (const kinematics::JointSupport& s : model.supporting_joints(l)) {
      Expect(IsDof(model, s.dof) && s.joint >= 0 &&
                 s.joint < static_cast<int>(model.joints().size()) && std::isfinite(s.scale),
             "supporting joint out of range", model.links()[l].name);
    }
  }
}

void CheckGroups(const RobotModel& model) {
  for (const kinematics::Group& group : model.groups()) {
    Expect(model.FindGroup(group.name) != nullptr, "group not found by its name", group.name);
    std::vector<int> dofs = group.dofs;
    for (int d : dofs) Expect(IsDof(model, d), "group DOF out of range", group.name);
    std::sort(dofs.begin(), dofs.end());
    Expect(std::adjacent_find(dofs.begin(), dofs.end()) == dofs.end(), "group lists a DOF twice",
           group.name);
    if (!group.tip_link.empty()) {
      Expect(model.FindLink(group.tip_link).has_value(), "chain tip is not a link", group.name);
    }
  }
  for (const kinematics::GroupState& state : model.group_states()) {
    const kinematics::Group* group = model.FindGroup(state.group);
    Expect(group != nullptr, "group state of an unknown group", state.name);
    Expect(state.values.size() == static_cast<Eigen::Index>(group->dofs.size()) &&
               state.values.allFinite(),
           "group state values do not fit the group", state.name);
  }
}

}  // namespace

void Fail(std::string_view what, std::string_view detail) {
  std::fprintf(stderr, "FUZZ INVARIANT BROKEN: %.*s: %.*s\n", static_cast<int>(what.size()),
               what.data(), static_cast<int>(detail.size()), detail.data());
  std::abort();
}

void CheckError(const Status& status, std::string_view where) {
  Expect(!status.ok(), "an error expected", where);
  const std::string detail = fmt::format("{}: {}", where, status.ToString());
  Expect(!ReasonOf(status).empty(), "error without a reason", detail);
  Expect(!status.message().empty(), "error without a message", detail);
  // INTERNAL and UNKNOWN are what a client gets for a server bug; bad input
  // has a code of its own.
  Expect(status.code() != absl::StatusCode::kInternal &&
             status.code() != absl::StatusCode::kUnknown,
         "bad input reported as a server fault", detail);
}

void CheckModel(const std::shared_ptr<const RobotModel>& model) {
  CheckLinksAndJoints(*model);
  CheckDofs(*model);
  CheckGroups(*model);
  kinematics::KinematicsState state(*model);
  kinematics::ForwardKinematics(*model, model->default_configuration(), &state);
  for (int l = 0; l < static_cast<int>(model->links().size()); ++l) {
    Expect(state.X_WL(l).matrix().allFinite(), "link pose not finite at the default",
           model->links()[l].name);
  }
  collision::RobotGeometryOptions options;
  options.allow_no_collision_geometry = true;
  Accepted(collision::RobotGeometry::Build(model, options), "RobotGeometry::Build");
}

void CheckScene(const collision::Scene& scene, std::string_view where) {
  const Status valid = collision::ValidateScene(scene);
  Expect(valid.ok(), "accepted scene fails ValidateScene", fmt::format("{}: {}", where, valid.ToString()));
  // ValidateScene does not check all that the collision worlds need: a mesh
  // whose triangles all have zero area passes it and is refused here.
  Accepted(planning::PreparedScene::Build(scene), where);
}

void CheckPlanRequest(const kinematics::RobotModel& model, const planning::PlanRequest& request,
                      std::string_view where) {
  const Status valid = planning::ValidatePlanRequest(model, request);
  if (valid.ok()) return;
  CheckError(valid, where);
  const std::string detail = fmt::format("{}: {}", where, valid.ToString());
  Expect(valid.code() == absl::StatusCode::kInvalidArgument, "plan request error not "
         "INVALID_ARGUMENT", detail);
  const std::string field = FieldOf(valid);
  Expect(!field.empty(), "plan request error names no field", detail);
  const std::string_view message(valid.message().data(), valid.message().size());
  Expect(message.starts_with(fmt::format("PlanRequest.{}:", field)),
         "plan request error does not start with its field", detail);
}

const RobotText& FuzzRobotText() {
  static const RobotText* text = [] {
    auto* t = new RobotText;
    t->urdf =
        "<robot name=\"fuzz_robot\"><link name=\"base\"/><link name=\"torso_link\"/>"
        "<joint name=\"torso\" type=\"prismatic\"><parent link=\"base\"/>"
        "<child link=\"torso_link\"/><axis xyz=\"0 0 1\"/>"
        "<limit lower=\"0\" upper=\"0.3\" velocity=\"0.1\" effort=\"10\"/></joint>";
    for (const char* side : {"r", "l"}) {
      t->srdf += fmt::format("<group name=\"{}arm\">", side[0] == 'r' ? "right" : "left");
      std::string previous = "torso_link";
      for (int i = 0; i < 7; ++i) {
        const std::string link = fmt::format("{}_link{}", side, i);
        t->urdf += fmt::format(
            "<link name=\"{0}\"><collision><geometry><box size=\"0.05 0.05 0.2\"/></geometry>"
            "</collision></link>"
            "<joint name=\"{1}_j{2}\" type=\"revolute\"><parent link=\"{3}\"/>"
            "<child link=\"{0}\"/><origin xyz=\"0 {5} 0.2\"/><axis xyz=\"{4}\"/>"
            "<limit lower=\"-2.5\" upper=\"2.5\" velocity=\"1.5\" effort=\"10\"/></joint>",
            link, side, i, previous, i % 2 == 0 ? "0 0 1" : "0 1 0",
            i == 0 ? (side[0] == 'r' ? "-0.3" : "0.3") : "0");
        t->srdf += fmt::format("<joint name=\"{}_j{}\"/>", side, i);
        previous = link;
      }
      t->srdf += "</group>";
    }
    t->urdf +=
        "<link name=\"r_tool\"/><joint name=\"r_tool_joint\" type=\"fixed\">"
        "<parent link=\"r_link6\"/><child link=\"r_tool\"/><origin xyz=\"0 0 0.1\"/></joint>"
        "<link name=\"box_x\"/><link name=\"box\"><collision><geometry>"
        "<sphere radius=\"0.1\"/></geometry></collision></link>"
        "<joint name=\"a_x\" type=\"prismatic\"><parent link=\"base\"/><child link=\"box_x\"/>"
        "<origin xyz=\"2 0 0\"/><axis xyz=\"1 0 0\"/>"
        "<limit lower=\"-5\" upper=\"5\" velocity=\"1\" effort=\"1\"/></joint>"
        "<joint name=\"a_y\" type=\"prismatic\"><parent link=\"box_x\"/><child link=\"box\"/>"
        "<axis xyz=\"0 1 0\"/><limit lower=\"-5\" upper=\"5\" velocity=\"1\" effort=\"1\"/>"
        "</joint></robot>";
    t->srdf = "<robot name=\"fuzz_robot\">" + t->srdf +
              "<group name=\"active\"><joint name=\"a_x\"/><joint name=\"a_y\"/></group>"
              "<group name=\"torso\"><joint name=\"torso\"/></group></robot>";
    return t;
  }();
  return *text;
}

std::shared_ptr<const kinematics::RobotModel> FuzzRobot() {
  static const std::shared_ptr<const kinematics::RobotModel> model = [] {
    kinematics::RobotSource source;
    source.urdf_xml = FuzzRobotText().urdf;
    source.srdf_xml = FuzzRobotText().srdf;
    source.name = "fuzz_robot.urdf";
    auto loaded = RobotModel::Load(source);
    if (!loaded.ok()) Fail("the fuzz robot does not load", loaded.status().ToString());
    return *std::move(loaded);
  }();
  return model;
}

std::vector<std::string_view> Split(std::string_view data, std::string_view marker) {
  std::vector<std::string_view> parts;
  for (;;) {
    const size_t at = data.find(marker);
    parts.push_back(data.substr(0, at));
    if (at == std::string_view::npos) return parts;
    data.remove_prefix(at + marker.size());
  }
}

}  // namespace trajopt::fuzz
