#pragma once
// SRDF text to plain data (tinyxml2). Names are resolved against the model by
// RobotModel::Load, which reports unknown ones.

#include <string>
#include <string_view>
#include <vector>

#include "engine/common/status.h"
#include "engine/kinematics/robot_model.h"

namespace trajopt::kinematics::srdf {

struct GroupMember {
  enum class Kind { kJoint, kLink, kChain, kSubgroup };
  Kind kind = Kind::kJoint;
  std::string name;      // joint, link, subgroup, or the chain's base link
  std::string tip_link;  // kChain only
};

struct Group {
  std::string name;
  std::vector<GroupMember> members;
  int line = 0;
};

struct JointValue {
  std::string joint;
  std::vector<double> values;  // one per DOF of the joint (several for a virtual joint)
};

struct GroupState {
  std::string name;
  std::string group;
  std::vector<JointValue> joints;
  int line = 0;
};

struct DisabledPair {
  std::string link1, link2;
  int line = 0;
};

struct Document {
  std::vector<Group> groups;
  std::vector<GroupState> group_states;
  std::vector<SrdfVirtualJoint> virtual_joints;
  std::vector<DisabledPair> disabled_pairs;
};

// Parses the SRDF; SRDF_PARSE_ERROR (malformed XML, missing attributes, a
// value that is not a number) or NON_FINITE_VALUE, naming `file` and line.
// Elements the planner has no use for (end_effector, passive_joint, ...) are
// skipped.
StatusOr<Document> Parse(std::string_view xml, std::string_view file);

}  // namespace trajopt::kinematics::srdf
