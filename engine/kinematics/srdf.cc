#include "engine/kinematics/srdf.h"

#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <sstream>

#include <fmt/format.h>
#include <tinyxml2.h>

namespace trajopt::kinematics::srdf {
namespace {

using tinyxml2::XMLElement;

Status ParseError(std::string_view file, const XMLElement& e, std::string_view what) {
  return InvalidArgument("SRDF_PARSE_ERROR",
                         fmt::format("{}: line {}: <{}> {}", file, e.GetLineNum(), e.Name(), what));
}

StatusOr<std::string> Attribute(std::string_view file, const XMLElement& e, const char* name) {
  const char* value = e.Attribute(name);
  if (value == nullptr || *value == '\0') {
    return ParseError(file, e, fmt::format("needs the attribute '{}'", name));
  }
  return std::string(value);
}

StatusOr<std::vector<double>> Numbers(std::string_view file, const XMLElement& e,
                                      const std::string& joint, const std::string& text) {
  std::vector<double> values;
  std::istringstream words(text);
  std::string word;
  while (words >> word) {
    char* end = nullptr;
    errno = 0;
    const double v = std::strtod(word.c_str(), &end);
    if (end == word.c_str() || *end != '\0' || errno == ERANGE) {
      return ParseError(file, e,
                        fmt::format("joint '{}': value '{}' is not a number", joint, word));
    }
    if (!std::isfinite(v)) {
      return InvalidArgument("NON_FINITE_VALUE",
                             fmt::format("{}: line {}: joint '{}': value '{}' is not finite", file,
                                         e.GetLineNum(), joint, word));
    }
    values.push_back(v);
  }
  if (values.empty()) return ParseError(file, e, fmt::format("joint '{}': has no value", joint));
  return values;
}

StatusOr<Group> ParseGroup(std::string_view file, const XMLElement& e) {
  Group group;
  group.line = e.GetLineNum();
  TRAJOPT_ASSIGN_OR_RETURN(group.name, Attribute(file, e, "name"));
  for (const XMLElement* m = e.FirstChildElement(); m != nullptr; m = m->NextSiblingElement()) {
    const std::string_view tag = m->Name();
    GroupMember member;
    if (tag == "joint") {
      member.kind = GroupMember::Kind::kJoint;
    } else if (tag == "link") {
      member.kind = GroupMember::Kind::kLink;
    } else if (tag == "group") {
      member.kind = GroupMember::Kind::kSubgroup;
    } else if (tag == "chain") {
      member.kind = GroupMember::Kind::kChain;
      TRAJOPT_ASSIGN_OR_RETURN(member.name, Attribute(file, *m, "base_link"));
      TRAJOPT_ASSIGN_OR_RETURN(member.tip_link, Attribute(file, *m, "tip_link"));
      group.members.push_back(std::move(member));
      continue;
    } else {
      continue;  // passive_joint and extensions: not planned
    }
    TRAJOPT_ASSIGN_OR_RETURN(member.name, Attribute(file, *m, "name"));
    group.members.push_back(std::move(member));
  }
  return group;
}

StatusOr<GroupState> ParseGroupState(std::string_view file, const XMLElement& e) {
  GroupState state;
  state.line = e.GetLineNum();
  TRAJOPT_ASSIGN_OR_RETURN(state.name, Attribute(file, e, "name"));
  TRAJOPT_ASSIGN_OR_RETURN(state.group, Attribute(file, e, "group"));
  for (const XMLElement* j = e.FirstChildElement("joint"); j != nullptr;
       j = j->NextSiblingElement("joint")) {
    JointValue value;
    TRAJOPT_ASSIGN_OR_RETURN(value.joint, Attribute(file, *j, "name"));
    TRAJOPT_ASSIGN_OR_RETURN(std::string text, Attribute(file, *j, "value"));
    TRAJOPT_ASSIGN_OR_RETURN(value.values, Numbers(file, *j, value.joint, text));
    state.joints.push_back(std::move(value));
  }
  return state;
}

}  // namespace

StatusOr<Document> Parse(std::string_view xml, std::string_view file) {
  tinyxml2::XMLDocument doc;
  if (doc.Parse(xml.data(), xml.size()) != tinyxml2::XML_SUCCESS) {
    return InvalidArgument("SRDF_PARSE_ERROR", fmt::format("{}: line {}: malformed XML: {}", file,
                                                           doc.ErrorLineNum(), doc.ErrorStr()));
  }
  const XMLElement* robot = doc.RootElement();
  if (robot == nullptr || std::string_view(robot->Name()) != "robot") {
    return InvalidArgument("SRDF_PARSE_ERROR",
                           fmt::format("{}: the root element must be <robot>", file));
  }
  Document out;
  for (const XMLElement* e = robot->FirstChildElement(); e != nullptr;
       e = e->NextSiblingElement()) {
    const std::string_view tag = e->Name();
    if (tag == "group") {
      TRAJOPT_ASSIGN_OR_RETURN(Group group, ParseGroup(file, *e));
      out.groups.push_back(std::move(group));
    } else if (tag == "group_state") {
      TRAJOPT_ASSIGN_OR_RETURN(GroupState state, ParseGroupState(file, *e));
      out.group_states.push_back(std::move(state));
    } else if (tag == "virtual_joint") {
      SrdfVirtualJoint vj;
      vj.line = e->GetLineNum();
      TRAJOPT_ASSIGN_OR_RETURN(vj.name, Attribute(file, *e, "name"));
      TRAJOPT_ASSIGN_OR_RETURN(vj.type, Attribute(file, *e, "type"));
      TRAJOPT_ASSIGN_OR_RETURN(vj.parent_frame, Attribute(file, *e, "parent_frame"));
      TRAJOPT_ASSIGN_OR_RETURN(vj.child_link, Attribute(file, *e, "child_link"));
      if (vj.type != "fixed" && vj.type != "planar" && vj.type != "floating") {
        return ParseError(
            file, *e,
            fmt::format("'{}': type '{}' is not fixed, planar or floating", vj.name, vj.type));
      }
      out.virtual_joints.push_back(std::move(vj));
    } else if (tag == "disable_collisions") {
      DisabledPair pair;
      pair.line = e->GetLineNum();
      TRAJOPT_ASSIGN_OR_RETURN(pair.link1, Attribute(file, *e, "link1"));
      TRAJOPT_ASSIGN_OR_RETURN(pair.link2, Attribute(file, *e, "link2"));
      out.disabled_pairs.push_back(std::move(pair));
    }
  }
  return out;
}

}  // namespace trajopt::kinematics::srdf
