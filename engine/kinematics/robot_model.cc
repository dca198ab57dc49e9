#include "engine/kinematics/robot_model.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <exception>
#include <map>
#include <mutex>
#include <set>
#include <utility>

#include <console_bridge/console.h>
#include <fmt/format.h>
#include <urdf_parser/urdf_parser.h>

#include "engine/kinematics/mesh_loader.h"
#include "engine/kinematics/srdf.h"
#include "engine/kinematics/urdf_structure.h"

namespace trajopt::kinematics {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

// Keeps urdfdom's console messages out of stderr and puts the first error
// into the Status instead.
class CapturingOutputHandler : public console_bridge::OutputHandler {
 public:
  void log(const std::string& text, console_bridge::LogLevel level, const char* /*filename*/,
           int /*line*/) override {
    if (level >= console_bridge::CONSOLE_BRIDGE_LOG_ERROR && first_error.empty()) {
      first_error = text;
    }
  }
  std::string first_error;
};

StatusOr<urdf::ModelInterfaceSharedPtr> ParseWithUrdfdom(const std::string& xml,
                                                         std::string_view file) {
  // console_bridge's output handler is process-wide.
  static std::mutex mutex;
  std::lock_guard<std::mutex> lock(mutex);
  CapturingOutputHandler handler;
  console_bridge::OutputHandler* previous = console_bridge::getOutputHandler();
  console_bridge::useOutputHandler(&handler);
  urdf::ModelInterfaceSharedPtr model;
  std::string exception;
  try {
    model = urdf::parseURDF(xml);
  } catch (const std::exception& e) {
    exception = e.what();
  }
  console_bridge::useOutputHandler(previous);
  if (model == nullptr) {
    const std::string why = !exception.empty()             ? exception
                            : !handler.first_error.empty() ? handler.first_error
                                                           : "urdfdom rejected the file";
    return InvalidArgument("URDF_PARSE_ERROR", fmt::format("{}: {}", file, why));
  }
  if (model->links_.size() > static_cast<size_t>(kMaxLinks)) {
    return InvalidArgument("TOO_MANY_LINKS", fmt::format("{}: {} links; at most {}", file,
                                                         model->links_.size(), kMaxLinks));
  }
  return model;
}

// Prefixes the message of a non-OK status, keeping its code and reason.
Status Annotate(const Status& status, std::string_view prefix) {
  Status out(status.code(), fmt::format("{}: {}", prefix, std::string(status.message())));
  return WithReason(out, ReasonOf(status));
}

// urdf_structure::Check has rejected nan and inf in every numeric attribute.
Eigen::Isometry3d ToIsometry(const urdf::Pose& pose) {
  const urdf::Rotation& r = pose.rotation;
  Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
  X.translation() = Eigen::Vector3d(pose.position.x, pose.position.y, pose.position.z);
  X.linear() = Eigen::Quaterniond(r.w, r.x, r.y, r.z).normalized().toRotationMatrix();
  return X;
}

struct PendingMimic {
  int joint;
  std::string master;
};

}  // namespace

class RobotModelBuilder {
 public:
  RobotModelBuilder(const RobotSource& source, const LoadOptions& options)
      : source_(source),
        options_(options),
        file_(source.name.empty() ? "robot" : source.name),
        srdf_file_(!source.srdf_name.empty() ? source.srdf_name : file_ + " (SRDF)"),
        model_(new RobotModel()) {}

  StatusOr<std::shared_ptr<const RobotModel>> Build() {
    TRAJOPT_ASSIGN_OR_RETURN(tree_, urdf_structure::Check(source_.urdf_xml, file_));
    TRAJOPT_ASSIGN_OR_RETURN(urdf_, ParseWithUrdfdom(source_.urdf_xml, file_));
    TRAJOPT_RETURN_IF_ERROR(CheckParsersAgree());
    model_->name_ = tree_.robot_name;
    if (!source_.srdf_xml.empty()) {
      TRAJOPT_ASSIGN_OR_RETURN(srdf_, srdf::Parse(source_.srdf_xml, srdf_file_));
    }
    TRAJOPT_RETURN_IF_ERROR(ChooseBase());
    TRAJOPT_RETURN_IF_ERROR(AddTree());
    TRAJOPT_RETURN_IF_ERROR(AssignDofs());
    TRAJOPT_RETURN_IF_ERROR(AddCollisionGeometry());
    ComputeSupport();
    DisableAdjacentPairs();
    TRAJOPT_RETURN_IF_ERROR(AddSrdf());
    return std::shared_ptr<const RobotModel>(std::move(model_));
  }

 private:
  // Virtual joints of a planar or floating joint, in chain order.
  struct AxisJoint {
    const char* suffix;
    const char* moveit_name;  // MoveIt's variable name for an SRDF virtual joint
    JointType type;
    Eigen::Vector3d axis;
  };

  static std::vector<AxisJoint> Expansion(bool floating, const Eigen::Vector3d& plane_normal) {
    if (floating) {
      return {{"x", "trans_x", JointType::kPrismatic, Eigen::Vector3d::UnitX()},
              {"y", "trans_y", JointType::kPrismatic, Eigen::Vector3d::UnitY()},
              {"z", "trans_z", JointType::kPrismatic, Eigen::Vector3d::UnitZ()},
              {"yaw", "yaw", JointType::kContinuous, Eigen::Vector3d::UnitZ()},
              {"pitch", "pitch", JointType::kContinuous, Eigen::Vector3d::UnitY()},
              {"roll", "roll", JointType::kContinuous, Eigen::Vector3d::UnitX()}};
    }
    // The plane's in-plane directions: world x, y for the usual normal z.
    const Eigen::Vector3d n = plane_normal.normalized();
    const Eigen::Vector3d u =
        n.isApprox(Eigen::Vector3d::UnitZ()) ? Eigen::Vector3d::UnitX() : n.unitOrthogonal();
    return {{"x", "x", JointType::kPrismatic, u},
            {"y", "y", JointType::kPrismatic, n.cross(u)},
            {"yaw", "theta", JointType::kContinuous, n}};
  }

  StatusOr<int> AddLink(const std::string& name, int parent_joint) {
    if (!names_.insert("link:" + name).second) {
      return InvalidArgument(
          "DUPLICATE_NAME",
          fmt::format("{}: link '{}' is defined twice (URDF links and the links added for "
                      "virtual joints share one namespace)",
                      file_, name));
    }
    const int index = static_cast<int>(model_->links_.size());
    Link link;
    link.name = name;
    link.parent_joint = parent_joint;
    model_->links_.push_back(std::move(link));
    link_index_[name] = index;
    return index;
  }

  // Adds `joint` and then its child link named `child`; returns the child.
  StatusOr<int> AddJointAndChild(Joint joint, const std::string& child) {
    if (!names_.insert("joint:" + joint.name).second) {
      return InvalidArgument("DUPLICATE_NAME",
                             fmt::format("{}: joint '{}' is defined twice", file_, joint.name));
    }
    const int index = static_cast<int>(model_->joints_.size());
    joint.child_link = static_cast<int>(model_->links_.size());
    joint_index_[joint.name] = index;
    model_->joints_.push_back(std::move(joint));
    return AddLink(child, index);
  }

  // A planar or floating joint as a chain of 1-DOF joints, recorded under
  // `key`, named "<prefix>_x", ... or, with `moveit_names`, "<prefix>/x",
  // ...; the last one's child is `child`.
  StatusOr<int> AddExpanded(const std::string& key, const std::string& prefix, bool moveit_names,
                            bool floating, const Eigen::Vector3d& plane_normal, int parent,
                            const Eigen::Isometry3d& X_PJ, const std::string& child,
                            bool is_virtual) {
    const auto axes = Expansion(floating, plane_normal);
    int link = parent;
    for (size_t i = 0; i < axes.size(); ++i) {
      Joint j;
      j.name = moveit_names ? prefix + "/" + axes[i].moveit_name : prefix + "_" + axes[i].suffix;
      j.type = axes[i].type;
      j.parent_link = link;
      j.X_PJ = i == 0 ? X_PJ : Eigen::Isometry3d::Identity();
      j.axis = axes[i].axis;
      j.is_virtual = is_virtual;
      const bool last = i + 1 == axes.size();
      std::string between = child + "_" + j.name;
      std::replace(between.begin(), between.end(), '/', '_');
      expanded_members_[key].push_back(static_cast<int>(model_->joints_.size()));
      TRAJOPT_ASSIGN_OR_RETURN(link, AddJointAndChild(j, last ? child : between));
    }
    return link;
  }

  // The base: options_.base, where kFromSrdf reads the SRDF's virtual
  // joints. MoveIt names the base DOFs after a virtual joint of the base's
  // type on the root; one on another link would leave the root where it is.
  Status ChooseBase() {
    const SrdfVirtualJoint* moving = nullptr;  // the first planar or floating one
    for (const SrdfVirtualJoint& vj : srdf_.virtual_joints) {
      const bool known = std::find(tree_.links.begin(), tree_.links.end(), vj.child_link) !=
                         tree_.links.end();
      if (vj.type == "fixed" || !known) continue;  // an unknown link is AddSrdf's UNKNOWN_LINK
      if (vj.child_link != tree_.root) {
        return SrdfError("INVALID_VIRTUAL_JOINT", vj.line,
                         fmt::format("virtual_joint '{}' ({}): child link '{}' is not the URDF "
                                     "root '{}'",
                                     vj.name, vj.type, vj.child_link, tree_.root));
      }
      if (moving == nullptr) {
        moving = &vj;
      } else if (vj.name == moving->name && vj.type == moving->type) {
        model_->warnings_.push_back(fmt::format(
            "{}: line {}: virtual_joint '{}' is defined again (first at line {}); the first is "
            "used",
            srdf_file_, vj.line, vj.name, moving->line));
      } else {
        return SrdfError("INVALID_VIRTUAL_JOINT", vj.line,
                         fmt::format("virtual_joint '{}' ({}): the root already has virtual_joint "
                                     "'{}' ({}, line {})",
                                     vj.name, vj.type, moving->name, moving->type, moving->line));
      }
    }
    BaseJoint base = options_.base;
    if (base == BaseJoint::kFromSrdf) {
      base = moving != nullptr && moving->type == "planar" ? BaseJoint::kPlanar : BaseJoint::kNone;
      if (moving != nullptr && moving->type == "floating") {
        model_->warnings_.push_back(fmt::format(
            "{}: line {}: virtual_joint '{}' is floating: the robot stands at the world origin "
            "(register it with a floating base to plan that)",
            srdf_file_, moving->line, moving->name));
      }
    }
    model_->base_ = base;
    const char* type = base == BaseJoint::kPlanar ? "planar" : "floating";
    if (moving != nullptr && moving->type == type) base_name_ = moving->name;
    return absl::OkStatus();
  }

  Status AddTree() {
    const std::string& root = tree_.root;
    int root_index = -1;
    if (model_->base_ == BaseJoint::kNone) {
      TRAJOPT_ASSIGN_OR_RETURN(root_index, AddLink(root, -1));
    } else {
      TRAJOPT_ASSIGN_OR_RETURN(const int world, AddLink(root + "_base", -1));
      TRAJOPT_ASSIGN_OR_RETURN(
          root_index,
          AddExpanded(kBaseKey, base_name_.empty() ? "base" : base_name_, !base_name_.empty(),
                      model_->base_ == BaseJoint::kFloating, Eigen::Vector3d::UnitZ(), world,
                      Eigen::Isometry3d::Identity(), root, /*is_virtual=*/true));
    }
    std::multimap<std::string, const urdf_structure::JointEdge*> children;
    for (const auto& j : tree_.joints) children.emplace(j.parent, &j);
    // Depth-first, children in document order; a stack of (link, its index).
    std::vector<std::pair<std::string, int>> stack = {{root, root_index}};
    while (!stack.empty()) {
      const auto [name, index] = stack.back();
      stack.pop_back();
      auto [begin, end] = children.equal_range(name);
      std::vector<std::pair<std::string, int>> added;
      for (auto it = begin; it != end; ++it) {
        TRAJOPT_ASSIGN_OR_RETURN(const int child, AddUrdfJoint(*it->second, index));
        added.emplace_back(it->second->child, child);
      }
      stack.insert(stack.end(), added.rbegin(), added.rend());
    }
    return absl::OkStatus();
  }

  // urdf_structure (tinyxml2) and urdfdom (tinyxml) read the same bytes; a
  // name they read differently (an XML entity, say) would leave a link's
  // geometry or a joint unmatched, so it is refused.
  Status CheckParsersAgree() const {
    for (const std::string& link : tree_.links) {
      if (urdf_->getLink(link) == nullptr) {
        return InvalidArgument(
            "URDF_PARSE_ERROR",
            fmt::format("{}: link '{}': its name is read differently by urdfdom (XML entities "
                        "or special characters in names are not supported)",
                        file_, link));
      }
    }
    for (const urdf_structure::JointEdge& joint : tree_.joints) {
      if (urdf_->getJoint(joint.name) == nullptr) {
        return InvalidArgument(
            "URDF_PARSE_ERROR",
            fmt::format("{}: joint '{}': its name is read differently by urdfdom (XML entities "
                        "or special characters in names are not supported)",
                        file_, joint.name));
      }
    }
    return absl::OkStatus();
  }

  StatusOr<int> AddUrdfJoint(const urdf_structure::JointEdge& edge, int parent) {
    const urdf::JointConstSharedPtr u = urdf_->getJoint(edge.name);
    const std::string element = fmt::format("joint '{}'", edge.name);
    const Eigen::Isometry3d X_PJ = ToIsometry(u->parent_to_joint_origin_transform);
    TRAJOPT_RETURN_IF_ERROR(CheckOrigin(X_PJ, element));
    const Eigen::Vector3d axis(u->axis.x, u->axis.y, u->axis.z);
    if (u->type == urdf::Joint::FLOATING || u->type == urdf::Joint::PLANAR) {
      Eigen::Vector3d plane_normal = Eigen::Vector3d::UnitZ();  // unused by a floating joint
      if (u->type == urdf::Joint::PLANAR) {
        TRAJOPT_ASSIGN_OR_RETURN(plane_normal, UnitAxis(axis, element, "the plane normal (axis)"));
      }
      return AddExpanded(edge.name, edge.name, /*moveit_names=*/false,
                         u->type == urdf::Joint::FLOATING, plane_normal, parent, X_PJ, edge.child,
                         /*is_virtual=*/false);
    }
    Joint j;
    j.name = edge.name;
    j.parent_link = parent;
    j.X_PJ = X_PJ;
    switch (u->type) {
      case urdf::Joint::FIXED:
        j.type = JointType::kFixed;
        break;
      case urdf::Joint::REVOLUTE:
        j.type = JointType::kRevolute;
        break;
      case urdf::Joint::CONTINUOUS:
        j.type = JointType::kContinuous;
        break;
      case urdf::Joint::PRISMATIC:
        j.type = JointType::kPrismatic;
        break;
      default:
        return InvalidArgument("URDF_PARSE_ERROR",
                               fmt::format("{}: {}: unknown joint type", file_, element));
    }
    if (j.type != JointType::kFixed) {
      TRAJOPT_ASSIGN_OR_RETURN(j.axis, UnitAxis(axis, element, "axis"));
      TRAJOPT_RETURN_IF_ERROR(ReadLimits(*u, element));
      if (u->mimic != nullptr) {
        j.mimic_multiplier = u->mimic->multiplier;
        j.mimic_offset = u->mimic->offset;
        mimics_.push_back({static_cast<int>(model_->joints_.size()), u->mimic->joint_name});
      }
    }
    return AddJointAndChild(std::move(j), edge.child);
  }

  // An origin farther out than any coordinate the engine takes
  // (kMaxCoordinateM) puts every link below it out of reach of the
  // collision checks' arithmetic.
  Status CheckOrigin(const Eigen::Isometry3d& X, std::string_view element) const {
    return ValidatePose(X, fmt::format("{}: {}: origin", file_, element));
  }

  // The direction of a joint's axis (finite: urdfdom refuses the rest) as a
  // unit vector. stableNormalized: normalized() squares the components, so an
  // axis of (0, 1, 1e300) overflowed to a zero vector (found by
  // urdf_srdf_fuzzer).
  StatusOr<Eigen::Vector3d> UnitAxis(const Eigen::Vector3d& axis, std::string_view element,
                                     std::string_view what) const {
    if (axis.stableNorm() < 1e-9) {
      return InvalidArgument("INVALID_AXIS", fmt::format("{}: {}: {} is zero", file_, element, what));
    }
    return Eigen::Vector3d(axis.stableNormalized());
  }

  Status ReadLimits(const urdf::Joint& u, std::string_view element) {
    Limits limits;
    if (u.limits != nullptr) {
      // 0 is urdfdom's "not given"; a negative limit is a mistake.
      if (u.limits->velocity < 0) {
        return InvalidArgument("INVALID_LIMITS",
                               fmt::format("{}: {}: velocity limit {} is negative", file_, element,
                                           u.limits->velocity));
      }
      if (u.limits->velocity > 0) limits.velocity = u.limits->velocity;
      if (u.type != urdf::Joint::CONTINUOUS) {
        if (u.limits->lower > u.limits->upper) {
          return InvalidArgument(
              "INVALID_LIMITS", fmt::format("{}: {}: lower limit {} is above upper limit {}", file_,
                                            element, u.limits->lower, u.limits->upper));
        }
        limits.lower = u.limits->lower;
        limits.upper = u.limits->upper;
      }
    }
    limits_[u.name] = limits;
    return absl::OkStatus();
  }

  Status AssignDofs() {
    RobotModel& m = *model_;
    std::set<int> mimic_joints;
    for (const auto& p : mimics_) mimic_joints.insert(p.joint);
    std::vector<double> lower, upper, velocity;
    for (int i = 0; i < static_cast<int>(m.joints_.size()); ++i) {
      Joint& j = m.joints_[i];
      if (j.type == JointType::kFixed || mimic_joints.contains(i)) continue;
      j.dof = static_cast<int>(m.dof_joint_.size());
      m.dof_joint_.push_back(i);
      const auto it = limits_.find(j.name);
      const Limits limits = it == limits_.end() ? Limits{} : it->second;
      const bool bounded = j.type == JointType::kRevolute ||
                           (j.type == JointType::kPrismatic && it != limits_.end());
      lower.push_back(bounded ? limits.lower : -kInf);
      upper.push_back(bounded ? limits.upper : kInf);
      velocity.push_back(limits.velocity);
    }
    for (const auto& p : mimics_) {
      TRAJOPT_RETURN_IF_ERROR(ResolveMimic(p));
    }
    const int n = m.num_dofs();
    m.lower_ = Eigen::Map<Eigen::VectorXd>(lower.data(), n);
    m.upper_ = Eigen::Map<Eigen::VectorXd>(upper.data(), n);
    m.velocity_ = Eigen::Map<Eigen::VectorXd>(velocity.data(), n);
    m.default_q_ = Eigen::VectorXd::Zero(n).cwiseMax(m.lower_).cwiseMin(m.upper_);
    // What SRDF groups and states may name: URDF joints, expanded joints.
    for (const Joint& j : m.joints_) {
      named_dofs_[j.name] = j.dof >= 0 ? std::vector<int>{j.dof} : std::vector<int>{};
    }
    for (const auto& [prefix, members] : expanded_members_) {
      if (prefix == kBaseKey) continue;
      std::vector<int>& dofs = named_dofs_[prefix];
      for (int joint : members) dofs.push_back(m.joints_[joint].dof);
    }
    return absl::OkStatus();
  }

  // value = multiplier * master + offset, composed through mimics of mimics.
  Status ResolveMimic(const PendingMimic& p) {
    RobotModel& m = *model_;
    Joint& j = m.joints_[p.joint];
    const std::string element = fmt::format("joint '{}'", j.name);
    double multiplier = j.mimic_multiplier, offset = j.mimic_offset;
    std::string master = p.master;
    for (size_t hops = 0; hops <= m.joints_.size(); ++hops) {
      const auto it = joint_index_.find(master);
      if (it == joint_index_.end()) {
        return InvalidArgument(
            "UNKNOWN_JOINT",
            fmt::format("{}: {}: mimics joint '{}', which is not defined", file_, element, master));
      }
      const Joint& target = m.joints_[it->second];
      if (target.dof >= 0) {
        j.mimic_dof = target.dof;
        j.mimic_multiplier = multiplier;
        j.mimic_offset = offset;
        return absl::OkStatus();
      }
      if (target.mimic_dof >= 0) {  // a mimic resolved before this one
        j.mimic_dof = target.mimic_dof;
        j.mimic_multiplier = multiplier * target.mimic_multiplier;
        j.mimic_offset = multiplier * target.mimic_offset + offset;
        return absl::OkStatus();
      }
      const auto next = std::find_if(mimics_.begin(), mimics_.end(),
                                     [&](const PendingMimic& q) { return q.joint == it->second; });
      if (next == mimics_.end()) {
        return InvalidArgument(
            "INVALID_MIMIC",
            fmt::format("{}: {}: mimics joint '{}', which does not move", file_, element, master));
      }
      offset = multiplier * target.mimic_offset + offset;
      multiplier *= target.mimic_multiplier;
      // target still holds its own URDF multiplier/offset until resolved.
      master = next->master;
    }
    return InvalidArgument(
        "INVALID_MIMIC",
        fmt::format("{}: {}: mimic joints follow each other in a cycle", file_, element));
  }

  StatusOr<Shape> ToShape(const urdf::Geometry& g, const std::string& element) {
    switch (g.type) {
      case urdf::Geometry::BOX: {
        const auto& box = static_cast<const urdf::Box&>(g);
        return Shape(Box{Eigen::Vector3d(box.dim.x, box.dim.y, box.dim.z)});
      }
      case urdf::Geometry::SPHERE: {
        const auto& sphere = static_cast<const urdf::Sphere&>(g);
        return Shape(Sphere{sphere.radius});
      }
      case urdf::Geometry::CYLINDER: {
        const auto& cyl = static_cast<const urdf::Cylinder&>(g);
        return Shape(Cylinder{cyl.radius, cyl.length});
      }
      case urdf::Geometry::MESH: {
        const auto& mesh = static_cast<const urdf::Mesh&>(g);
        const Eigen::Vector3d scale(mesh.scale.x, mesh.scale.y, mesh.scale.z);
        const auto key =
            std::make_pair(mesh.filename, std::array<double, 3>{scale.x(), scale.y(), scale.z()});
        if (auto it = mesh_cache_.find(key); it != mesh_cache_.end()) return Shape(it->second);
        const std::string prefix = fmt::format("{}: {}", file_, element);
        if (!source_.read_mesh) {
          return Annotate(
              NotFound("MESH_NOT_FOUND",
                       fmt::format("mesh '{}': the source reads no meshes", mesh.filename)),
              prefix);
        }
        auto bytes = source_.read_mesh(mesh.filename);
        if (!bytes.ok()) return Annotate(bytes.status(), prefix);
        auto loaded =
            LoadMesh(*bytes, mesh.filename, scale, options_.max_hull_vertices, options_.parse_mesh);
        if (!loaded.ok()) return Annotate(loaded.status(), prefix);
        mesh_cache_.emplace(key, *loaded);
        return Shape(*std::move(loaded));
      }
    }
    return InvalidArgument("URDF_PARSE_ERROR",
                           fmt::format("{}: {}: unknown geometry type", file_, element));
  }

  // Each URDF link's inertial, collision geometry and contact points.
  Status AddCollisionGeometry() {
    std::map<std::string_view, int> collision_counts;
    for (size_t l = 0; l < tree_.links.size(); ++l) {
      collision_counts[tree_.links[l]] = tree_.collision_counts[l];
    }
    for (Link& link : model_->links_) {
      const urdf::LinkConstSharedPtr u = urdf_->getLink(link.name);
      if (u == nullptr) continue;  // a virtual link
      if (u->inertial != nullptr) {
        if (u->inertial->mass < 0) {
          return InvalidArgument("INVALID_INERTIAL",
                                 fmt::format("{}: link '{}': mass {} is negative", file_, link.name,
                                             u->inertial->mass));
        }
        const Eigen::Isometry3d X_LI = ToIsometry(u->inertial->origin);
        TRAJOPT_RETURN_IF_ERROR(CheckOrigin(X_LI, fmt::format("link '{}' inertial", link.name)));
        link.mass_kg = u->inertial->mass;
        link.p_LCm = X_LI.translation();
      }
      // Fail closed: urdf_structure::Check has read every element, and a
      // shape urdfdom still left out would be one that plans pass through.
      if (static_cast<int>(u->collision_array.size()) != collision_counts[link.name]) {
        return InvalidArgument(
            "INVALID_GEOMETRY",
            fmt::format("{}: link '{}' has {} <collision> elements, of which urdfdom read {}",
                        file_, link.name, collision_counts[link.name], u->collision_array.size()));
      }
      for (size_t i = 0; i < u->collision_array.size(); ++i) {
        const urdf::Collision& c = *u->collision_array[i];
        const std::string element = fmt::format("link '{}' collision {}", link.name, i);
        if (c.geometry == nullptr) {
          return InvalidArgument("URDF_PARSE_ERROR",
                                 fmt::format("{}: {}: has no geometry", file_, element));
        }
        CollisionGeometry geometry;
        geometry.X_LG = ToIsometry(c.origin);
        TRAJOPT_RETURN_IF_ERROR(CheckOrigin(geometry.X_LG, element));
        TRAJOPT_ASSIGN_OR_RETURN(geometry.shape, ToShape(*c.geometry, element));
        if (const auto* sphere = std::get_if<Sphere>(&geometry.shape);
            sphere != nullptr && sphere->radius_m == 0) {
          link.contact_points_L.push_back(geometry.X_LG.translation());
          continue;
        }
        TRAJOPT_RETURN_IF_ERROR(
            ValidateShape(geometry.shape, fmt::format("{}: {}", file_, element)));
        link.collision.push_back(std::move(geometry));
      }
    }
    return absl::OkStatus();
  }

  void ComputeSupport() {
    RobotModel& m = *model_;
    const int n = static_cast<int>(m.links_.size());
    m.supporting_joints_.resize(n);
    m.supporting_dofs_.resize(n);
    // Topological order: a link's parent's lists are complete before it.
    for (int l = 0; l < n; ++l) {
      const int pj = m.links_[l].parent_joint;
      if (pj < 0) continue;
      const Joint& j = m.joints_[pj];
      auto& joints = m.supporting_joints_[l];
      joints = m.supporting_joints_[j.parent_link];
      if (j.dof >= 0) joints.push_back({pj, j.dof, 1.0});
      if (j.mimic_dof >= 0) joints.push_back({pj, j.mimic_dof, j.mimic_multiplier});
      auto& dofs = m.supporting_dofs_[l];
      for (const auto& s : joints) dofs.push_back(s.dof);
      std::sort(dofs.begin(), dofs.end());
      dofs.erase(std::unique(dofs.begin(), dofs.end()), dofs.end());
    }
  }

  // Links a joint connects are adjacent, and, as MoveIt's setup assistant
  // counts them, a link without geometry joins its neighbours. Links joined
  // through fixed joints only are parts of one rigid body: their distance is
  // the model's, the same in every configuration, so no plan can change it
  // and checking it only makes a permanent violation of a pair closer than
  // the safety margin (the PR2's head_mount_link and head_tilt_link, through
  // head_plate_frame, which has a box of its own).
  void DisableAdjacentPairs() {
    const size_t n = model_->links_.size();
    model_->self_collision_disabled_.assign(n, std::vector<bool>(n, false));
    std::vector<std::set<int>> neighbours(n);
    for (const Joint& j : model_->joints_) {
      neighbours[j.parent_link].insert(j.child_link);
      neighbours[j.child_link].insert(j.parent_link);
    }
    for (size_t l = 0; l < n; ++l) {
      if (!model_->links_[l].collision.empty()) continue;
      const std::vector<int> joined(neighbours[l].begin(), neighbours[l].end());
      for (int a : joined) {
        for (int b : joined) {
          if (a != b) neighbours[a].insert(b);
        }
      }
    }
    for (size_t a = 0; a < n; ++a) {
      for (int b : neighbours[a]) DisablePair(static_cast<int>(a), b);
    }
    // The first link up each link's chain whose parent joint moves (links
    // come in topological order).
    std::vector<int> body(n);
    for (size_t l = 0; l < n; ++l) {
      const int pj = model_->links_[l].parent_joint;
      const bool fixed = pj >= 0 && model_->joints_[pj].dof < 0 && model_->joints_[pj].mimic_dof < 0;
      body[l] = fixed ? body[model_->joints_[pj].parent_link] : static_cast<int>(l);
    }
    for (size_t a = 0; a < n; ++a) {
      for (size_t b = a + 1; b < n; ++b) {
        if (body[a] == body[b]) DisablePair(static_cast<int>(a), static_cast<int>(b));
      }
    }
  }

  void DisablePair(int a, int b) {
    model_->self_collision_disabled_[a][b] = true;
    model_->self_collision_disabled_[b][a] = true;
  }

  Status SrdfError(std::string_view reason, int line, std::string_view what) {
    return InvalidArgument(reason, fmt::format("{}: line {}: {}", srdf_file_, line, what));
  }

  Status AddSrdf() {
    if (source_.srdf_xml.empty()) return absl::OkStatus();
    RobotModel& m = *model_;
    for (const auto& vj : srdf_.virtual_joints) {
      if (!m.FindLink(vj.child_link)) {
        return InvalidArgument("UNKNOWN_LINK",
                               fmt::format("{}: virtual_joint '{}': child link '{}' is not defined",
                                           srdf_file_, vj.name, vj.child_link));
      }
      if (!named_dofs_.contains(vj.name)) {
        std::vector<int>& dofs = named_dofs_[vj.name];
        for (int joint : expanded_members_[kBaseKey]) dofs.push_back(m.joints_[joint].dof);
      }
    }
    m.srdf_virtual_joints_ = srdf_.virtual_joints;
    for (const auto& g : srdf_.groups) {
      if (!srdf_groups_.emplace(g.name, &g).second) {
        return SrdfError("DUPLICATE_NAME", g.line,
                         fmt::format("group '{}' is defined twice", g.name));
      }
    }
    for (const auto& g : srdf_.groups) {
      TRAJOPT_RETURN_IF_ERROR(ResolveGroup(g).status());
    }
    for (const auto& g : srdf_.groups) m.groups_.push_back(resolved_groups_.at(g.name));
    for (const auto& s : srdf_.group_states) TRAJOPT_RETURN_IF_ERROR(AddGroupState(s));
    for (const auto& p : srdf_.disabled_pairs) {
      const auto a = m.FindLink(p.link1);
      const auto b = m.FindLink(p.link2);
      if (!a || !b) {
        m.warnings_.push_back(
            fmt::format("{}: line {}: disable_collisions: link '{}' is not defined; pair ignored",
                        srdf_file_, p.line, a ? p.link2 : p.link1));
        continue;
      }
      DisablePair(*a, *b);
    }
    return absl::OkStatus();
  }

  // The DOFs of a chain from `base` (exclusive) to `tip`, root to tip.
  StatusOr<std::vector<int>> ChainDofs(const std::string& group, const srdf::GroupMember& chain,
                                       int line) {
    const RobotModel& m = *model_;
    const auto base = m.FindLink(chain.name);
    const auto tip = m.FindLink(chain.tip_link);
    if (!base || !tip) {
      return SrdfError("UNKNOWN_LINK", line,
                       fmt::format("group '{}': chain link '{}' is not defined", group,
                                   base ? chain.tip_link : chain.name));
    }
    std::vector<int> dofs;
    int link = *tip;
    while (link != *base) {
      const int pj = m.links_[link].parent_joint;
      if (pj < 0) {
        return SrdfError("INVALID_CHAIN", line,
                         fmt::format("group '{}': chain base '{}' is not an ancestor of tip '{}'",
                                     group, chain.name, chain.tip_link));
      }
      if (m.joints_[pj].dof >= 0) dofs.push_back(m.joints_[pj].dof);
      link = m.joints_[pj].parent_link;
    }
    std::reverse(dofs.begin(), dofs.end());
    return dofs;
  }

  StatusOr<const Group*> ResolveGroup(const srdf::Group& g) {
    if (auto it = resolved_groups_.find(g.name); it != resolved_groups_.end()) return &it->second;
    if (!resolving_.insert(g.name).second) {
      return SrdfError("GROUP_CYCLE", g.line,
                       fmt::format("group '{}' contains itself through its subgroups", g.name));
    }
    Group out;
    out.name = g.name;
    auto append = [&out](const std::vector<int>& dofs) {
      for (int d : dofs) {
        if (std::find(out.dofs.begin(), out.dofs.end(), d) == out.dofs.end()) out.dofs.push_back(d);
      }
    };
    for (const auto& member : g.members) {
      using Kind = srdf::GroupMember::Kind;
      switch (member.kind) {
        case Kind::kJoint: {
          const auto it = named_dofs_.find(member.name);
          if (it == named_dofs_.end()) {
            return SrdfError(
                "UNKNOWN_JOINT", g.line,
                fmt::format("group '{}': joint '{}' is not defined", g.name, member.name));
          }
          append(it->second);
          break;
        }
        case Kind::kLink: {
          const auto link = model_->FindLink(member.name);
          if (!link) {
            return SrdfError(
                "UNKNOWN_LINK", g.line,
                fmt::format("group '{}': link '{}' is not defined", g.name, member.name));
          }
          const int pj = model_->links_[*link].parent_joint;
          if (pj >= 0 && model_->joints_[pj].dof >= 0) append({model_->joints_[pj].dof});
          break;
        }
        case Kind::kChain: {
          TRAJOPT_ASSIGN_OR_RETURN(const std::vector<int> dofs, ChainDofs(g.name, member, g.line));
          append(dofs);
          if (g.members.size() == 1) out.tip_link = member.tip_link;
          break;
        }
        case Kind::kSubgroup: {
          const auto it = srdf_groups_.find(member.name);
          if (it == srdf_groups_.end()) {
            return SrdfError(
                "UNKNOWN_GROUP", g.line,
                fmt::format("group '{}': subgroup '{}' is not defined", g.name, member.name));
          }
          TRAJOPT_ASSIGN_OR_RETURN(const Group* sub, ResolveGroup(*it->second));
          append(sub->dofs);
          break;
        }
      }
    }
    resolving_.erase(g.name);
    return &resolved_groups_.emplace(g.name, std::move(out)).first->second;
  }

  Status AddGroupState(const srdf::GroupState& s) {
    RobotModel& m = *model_;
    const Group* group = m.FindGroup(s.group);
    if (group == nullptr) {
      return SrdfError("UNKNOWN_GROUP", s.line,
                       fmt::format("group_state '{}': group '{}' is not defined", s.name, s.group));
    }
    if (m.FindGroupState(s.group, s.name) != nullptr) {
      return SrdfError(
          "DUPLICATE_NAME", s.line,
          fmt::format("group_state '{}' of group '{}' is defined twice", s.name, s.group));
    }
    GroupState state{s.name, s.group, Eigen::VectorXd(group->dofs.size())};
    // Joints the state leaves out keep their default value.
    for (size_t i = 0; i < group->dofs.size(); ++i) state.values(i) = m.default_q_(group->dofs[i]);
    for (const auto& jv : s.joints) {
      const auto it = named_dofs_.find(jv.joint);
      if (it == named_dofs_.end()) {
        return SrdfError(
            "UNKNOWN_JOINT", s.line,
            fmt::format("group_state '{}': joint '{}' is not defined", s.name, jv.joint));
      }
      const std::vector<int>& dofs = it->second;
      if (dofs.empty()) continue;  // fixed or mimic: follows from the others
      if (jv.values.size() != dofs.size()) {
        return SrdfError("SRDF_PARSE_ERROR", s.line,
                         fmt::format("group_state '{}': joint '{}' needs {} values, has {}", s.name,
                                     jv.joint, dofs.size(), jv.values.size()));
      }
      for (size_t k = 0; k < dofs.size(); ++k) {
        const auto pos = std::find(group->dofs.begin(), group->dofs.end(), dofs[k]);
        if (pos == group->dofs.end()) {
          return SrdfError("JOINT_NOT_IN_GROUP", s.line,
                           fmt::format("group_state '{}': joint '{}' is not in group '{}'", s.name,
                                       jv.joint, s.group));
        }
        state.values(pos - group->dofs.begin()) = jv.values[k];
      }
    }
    m.group_states_.push_back(std::move(state));
    return absl::OkStatus();
  }

  struct Limits {
    double lower = -kInf, upper = kInf, velocity = kInf;
  };

  const RobotSource& source_;
  const LoadOptions& options_;
  std::string file_, srdf_file_;
  std::unique_ptr<RobotModel> model_;
  urdf_structure::Tree tree_;
  urdf::ModelInterfaceSharedPtr urdf_;
  srdf::Document srdf_;
  std::set<std::string> names_;
  std::map<std::string, int> link_index_, joint_index_;
  std::map<std::string, Limits> limits_;
  std::vector<PendingMimic> mimics_;
  // The joints of each expanded URDF joint by its name, and of the base
  // under kBaseKey (no URDF joint has an empty name).
  static constexpr const char* kBaseKey = "";
  std::map<std::string, std::vector<int>> expanded_members_;
  std::string base_name_;  // the SRDF virtual joint the base DOFs are named after
  std::map<std::string, std::vector<int>> named_dofs_;        // joint name -> its DOFs
  std::map<std::pair<std::string, std::array<double, 3>>, Mesh> mesh_cache_;
  std::map<std::string, const srdf::Group*> srdf_groups_;
  std::map<std::string, Group> resolved_groups_;
  std::set<std::string> resolving_;
};

StatusOr<std::shared_ptr<const RobotModel>> RobotModel::Compose(
    std::string name, const std::vector<Part>& parts, const std::string& joined,
    const std::vector<std::string>& joined_groups) {
  std::shared_ptr<RobotModel> m(new RobotModel());
  m->name_ = std::move(name);
  m->links_.emplace_back().name = "world";
  int num_dofs = 0;
  for (const Part& part : parts) {
    if (part.model == nullptr || part.prefix.empty() ||
        part.prefix.find('/') != std::string::npos || part.model->base_ != BaseJoint::kNone) {
      return InvalidArgument("INVALID_PART",
                             fmt::format("composite '{}': part '{}' needs a model without a base "
                                         "joint and a non-empty prefix without '/'",
                                         m->name_, part.prefix));
    }
    for (const Part& other : parts) {
      if (&other != &part && other.prefix == part.prefix) {
        return InvalidArgument("INVALID_PART", fmt::format("composite '{}': prefix '{}' is used "
                                                           "twice",
                                                           m->name_, part.prefix));
      }
    }
    num_dofs += part.model->num_dofs();
  }
  m->lower_.resize(num_dofs);
  m->upper_.resize(num_dofs);
  m->velocity_.resize(num_dofs);
  m->default_q_.resize(num_dofs);
  m->supporting_joints_.resize(1);
  m->supporting_dofs_.resize(1);
  std::vector<int> link_offsets;
  int dof_offset = 0;
  for (const Part& part : parts) {
    const RobotModel& p = *part.model;
    const std::string prefix = part.prefix + "/";
    const int link_offset = static_cast<int>(m->links_.size());
    // One more joint per part: the fixed joint from the world to its root.
    const int joint_offset = static_cast<int>(m->joints_.size()) + 1;
    link_offsets.push_back(link_offset);
    Joint mount;
    mount.name = prefix + "mount";
    mount.parent_link = 0;
    mount.child_link = link_offset;
    mount.X_PJ = part.X_WR;
    mount.is_virtual = true;
    m->joints_.push_back(std::move(mount));
    for (const Link& link : p.links_) {
      Link renamed = link;
      renamed.name = prefix + link.name;
      renamed.parent_joint =
          link.parent_joint < 0 ? joint_offset - 1 : link.parent_joint + joint_offset;
      m->links_.push_back(std::move(renamed));
    }
    for (const Joint& joint : p.joints_) {
      Joint renamed = joint;
      renamed.name = prefix + joint.name;
      renamed.parent_link += link_offset;
      renamed.child_link += link_offset;
      if (renamed.dof >= 0) renamed.dof += dof_offset;
      if (renamed.mimic_dof >= 0) renamed.mimic_dof += dof_offset;
      m->joints_.push_back(std::move(renamed));
    }
    for (int d = 0; d < p.num_dofs(); ++d) m->dof_joint_.push_back(p.dof_joint_[d] + joint_offset);
    m->lower_.segment(dof_offset, p.num_dofs()) = p.lower_;
    m->upper_.segment(dof_offset, p.num_dofs()) = p.upper_;
    m->velocity_.segment(dof_offset, p.num_dofs()) = p.velocity_;
    m->default_q_.segment(dof_offset, p.num_dofs()) = p.default_q_;
    for (size_t l = 0; l < p.links_.size(); ++l) {
      std::vector<JointSupport> joints;
      std::vector<int> dofs;
      for (JointSupport s : p.supporting_joints_[l]) {
        s.joint += joint_offset;
        s.dof += dof_offset;
        joints.push_back(s);
      }
      for (int d : p.supporting_dofs_[l]) dofs.push_back(d + dof_offset);
      m->supporting_joints_.push_back(std::move(joints));
      m->supporting_dofs_.push_back(std::move(dofs));
    }
    for (Group group : p.groups_) {
      group.name = prefix + group.name;
      for (int& d : group.dofs) d += dof_offset;
      if (!group.tip_link.empty()) group.tip_link = prefix + group.tip_link;
      m->groups_.push_back(std::move(group));
    }
    for (GroupState state : p.group_states_) {
      state.group = prefix + state.group;
      m->group_states_.push_back(std::move(state));
    }
    for (const std::string& warning : p.warnings_) m->warnings_.push_back(prefix + ": " + warning);
    dof_offset += p.num_dofs();
  }
  if (!joined_groups.empty()) {
    Group together{joined, {}, ""};
    for (const std::string& group : joined_groups) {
      const Group* g = m->FindGroup(group);
      if (g == nullptr) {
        return InvalidArgument("UNKNOWN_GROUP",
                               fmt::format("composite '{}': no group '{}'", m->name_, group));
      }
      together.dofs.insert(together.dofs.end(), g->dofs.begin(), g->dofs.end());
    }
    m->groups_.push_back(std::move(together));
  }
  const size_t n = m->links_.size();
  m->self_collision_disabled_.assign(n, std::vector<bool>(n, false));
  for (size_t i = 0; i < parts.size(); ++i) {
    const RobotModel& p = *parts[i].model;
    for (size_t a = 0; a < p.links_.size(); ++a) {
      for (size_t b = 0; b < p.links_.size(); ++b) {
        m->self_collision_disabled_[link_offsets[i] + a][link_offsets[i] + b] =
            p.self_collision_disabled_[a][b];
      }
    }
    // The world link has no geometry; its mount joints make it adjacent.
    m->self_collision_disabled_[0][link_offsets[i]] = true;
    m->self_collision_disabled_[link_offsets[i]][0] = true;
  }
  return std::shared_ptr<const RobotModel>(std::move(m));
}

StatusOr<std::shared_ptr<const RobotModel>> RobotModel::Load(const RobotSource& source,
                                                             const LoadOptions& options) {
  if (options.max_hull_vertices < 0) {
    return InvalidArgument(
        "INVALID_OPTIONS",
        fmt::format("LoadOptions.max_hull_vertices = {}; must be >= 0", options.max_hull_vertices));
  }
  if (!options.parse_mesh) {
    return InvalidArgument("INVALID_OPTIONS", "LoadOptions.parse_mesh is empty");
  }
  try {
    return RobotModelBuilder(source, options).Build();
  } catch (const std::exception& e) {
    // urdfdom and assimp are wrapped where called; this is the last guard.
    return absl::InternalError(fmt::format("{}: loading failed: {}", source.name, e.what()));
  }
}

std::optional<int> RobotModel::FindLink(std::string_view name) const {
  for (size_t i = 0; i < links_.size(); ++i) {
    if (links_[i].name == name) return static_cast<int>(i);
  }
  return std::nullopt;
}

std::optional<int> RobotModel::FindDof(std::string_view joint_name) const {
  for (int d = 0; d < num_dofs(); ++d) {
    if (dof_name(d) == joint_name) return d;
  }
  return std::nullopt;
}

const Group* RobotModel::FindGroup(std::string_view name) const {
  for (const auto& g : groups_) {
    if (g.name == name) return &g;
  }
  return nullptr;
}

const GroupState* RobotModel::FindGroupState(std::string_view group, std::string_view name) const {
  for (const auto& s : group_states_) {
    if (s.group == group && s.name == name) return &s;
  }
  return nullptr;
}

bool RobotModel::SelfCollisionDisabled(int link_a, int link_b) const {
  return self_collision_disabled_[link_a][link_b];
}

}  // namespace trajopt::kinematics
