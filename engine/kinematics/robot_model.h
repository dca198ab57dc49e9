#pragma once
// The immutable robot model (Pinocchio's Model/Data split): one
// `const RobotModel` per loaded robot, shared by every worker thread; each
// worker keeps its own KinematicsState (kinematics_state.h).
//
// Every degree of freedom is a 1-DOF joint. Planar and floating virtual base
// joints are expanded into chains of 1-DOF virtual joints in front of the root
// (planar: x, y, yaw; floating: x, y, z, then yaw, pitch, roll about z, y, x),
// so mobile bases (18-DOF PR2) and floating humanoids (Atlas) use the same
// FK and Jacobian code as arms.

#include <functional>
#include <limits>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <Eigen/Geometry>

#include "engine/common/geometry.h"
#include "engine/common/status.h"
#include "engine/kinematics/mesh_loader.h"

namespace trajopt::kinematics {

enum class JointType {
  kFixed,
  kRevolute,    // bounded rotation about `axis`
  kContinuous,  // unbounded rotation about `axis` (limits are +-infinity)
  kPrismatic,   // translation along `axis`
};

struct Joint {
  std::string name;
  JointType type = JointType::kFixed;
  int parent_link = -1;
  int child_link = -1;
  Eigen::Isometry3d X_PJ = Eigen::Isometry3d::Identity();  // joint frame in parent link
  Eigen::Vector3d axis = Eigen::Vector3d::UnitZ();         // unit, in the joint frame
  // Index into the configuration vector; -1 for fixed and mimic joints.
  int dof = -1;
  // A mimic joint follows another: value = multiplier * q[mimic_dof] + offset.
  int mimic_dof = -1;
  double mimic_multiplier = 1.0;
  double mimic_offset = 0.0;
  bool is_virtual = false;  // added by BaseJoint, not in the URDF
};

// One collision element of a link, at pose X_LG in the link frame.
struct CollisionGeometry {
  Shape shape;
  Eigen::Isometry3d X_LG = Eigen::Isometry3d::Identity();
};

// Drake-style URDFs mark contact points with spheres of radius 0; those are
// not collision volumes: they are left out of `collision` and kept, as
// points, in `contact_points_L` (the Atlas's sole corners).
struct Link {
  std::string name;
  int parent_joint = -1;  // -1 for the root
  std::vector<CollisionGeometry> collision;
  // The URDF <inertial>: mass (kg; 0 without one) and the centre of mass in
  // the link frame (the inertial origin), for the whole-body centre of mass.
  double mass_kg = 0.0;
  Eigen::Vector3d p_LCm = Eigen::Vector3d::Zero();
  // Contact points in the link frame, in document order.
  std::vector<Eigen::Vector3d> contact_points_L;
};

// A planning group from the SRDF: the DOFs it moves, in SRDF order.
struct Group {
  std::string name;
  std::vector<int> dofs;
  std::string tip_link;  // last link of a chain group; empty otherwise
};

// A named configuration of a group (SRDF group_state), one value per group DOF.
struct GroupState {
  std::string name;
  std::string group;
  Eigen::VectorXd values;
};

enum class BaseJoint {
  kNone,      // the URDF root is fixed to the world
  kPlanar,    // x, y, yaw in front of the root (mobile base)
  kFloating,  // x, y, z, yaw, pitch, roll in front of the root (humanoid)
  kFromSrdf,  // as the SRDF says: planar for a planar virtual joint, else none
};

// Virtual base DOFs, in this order, in front of the URDF root:
//   kPlanar:   x, y (prismatic along world x, y), yaw (about z)
//   kFloating: x, y, z, yaw, pitch, roll
//              (X_W,root = T(x, y, z) Rz(yaw) Ry(pitch) Rx(roll))
// named as MoveIt names the variables of the SRDF's virtual joint V of that
// type on the root ("V/x", "V/y", "V/theta"; "V/trans_x", "V/trans_y",
// "V/trans_z", "V/yaw", "V/pitch", "V/roll"), or, without one, "base_x",
// "base_y", ("base_z"), "base_yaw", ("base_pitch", "base_roll").
// The new root link is "<root>_base" (fixed to the world) and the links
// between the virtual joints are "<root>_<joint>" ('/' read as '_').
// A URDF floating or planar joint J (parent P, child C) expands the same way:
// joints J_x, J_y, (J_z), J_yaw, (J_pitch, J_roll), links "<C>_J_x", ...
//
// kFromSrdf gives a planar base for a planar virtual joint, and none for a
// floating one: that is how MoveIt configurations place a fixed arm (the
// Panda's), and a floating base is asked for with kFloating. A group naming
// the SRDF virtual joint gets all base DOFs (none without a base).
// The most links a URDF may have (the PR2 has 95, Atlas 29). Collision pairs grow as
// the square of the links: a 20,000-link chain took 9.4 s and 5 GB to
// register, and at 1,000 links it takes 0.1 s and 51 MB.
inline constexpr int kMaxLinks = 1000;

struct LoadOptions {
  BaseJoint base = BaseJoint::kFromSrdf;
  // Upper bound on the vertices of each link's convex hull; 0 keeps all hull
  // vertices. Fewer vertices make GJK cheaper at a small loss of accuracy.
  // Decimation keeps a farthest-point subset of the hull vertices (the first
  // is the one farthest from the centroid, each next one the farthest from
  // those kept), so the reduced hull lies inside the full one.
  int max_hull_vertices = 0;
  // Reads a mesh file's triangles (engine/kinematics/mesh_loader.h): assimp
  // in this process by default; the service passes its sandboxed parser.
  MeshParser parse_mesh = ParseMeshFile;
};

// An SRDF <virtual_joint>, as written (type: "fixed", "planar", "floating").
struct SrdfVirtualJoint {
  int line = 0;
  std::string name;
  std::string type;
  std::string parent_frame;
  std::string child_link;
};

// A joint that moves a link, for the Jacobians: d(joint value)/d q[dof] is
// `scale` (1 for the joint that owns the DOF, the multiplier for a mimic).
struct JointSupport {
  int joint = -1;
  int dof = -1;
  double scale = 1.0;
};

// What a robot is loaded from: the URDF and SRDF text and a way to read the
// meshes the URDF names. Files on disk and meshes sent over the wire both
// arrive here, so there is one loading path.
struct RobotSource {
  std::string urdf_xml;
  std::string srdf_xml;   // empty: no SRDF
  std::string name;       // used in error messages, e.g. the URDF's path
  std::string srdf_name;  // used in SRDF error messages; empty: "<name> (SRDF)"
  // Returns the bytes of the mesh named by `uri` (exactly as the URDF spells
  // it), or an error naming the URI (not found, outside its folder, ...).
  std::function<StatusOr<std::string>(std::string_view uri)> read_mesh;
};

// Reads a URDF (and optional SRDF, "" for none) from disk. Mesh URIs
// resolve as ROS resolves them, inside the URDF's home: the package it
// belongs to (its nearest folder with a package.xml), else its own folder.
//   package://NAME/rest  rest inside the package NAME: the folder whose
//                        package.xml names it, found in the URDF's folder or
//                        one of its parents, else below a `package_paths`
//                        folder (ROS_PACKAGE_PATH, up to 4 levels deep);
//                        without such a package, home/NAME/rest, then
//                        home/rest
//   file:///abs, /abs    the absolute path, inside home
//   file://rel, rel      relative to the URDF's folder, inside home
// A URI must stay inside the package or home it resolves in: one that
// leaves it (.., symlinks) is MESH_OUTSIDE_ROOT, a missing file
// MESH_NOT_FOUND; a package path that does not exist is FILE_NOT_FOUND.
StatusOr<RobotSource> RobotSourceFromFiles(const std::string& urdf_path,
                                           const std::string& srdf_path,
                                           const std::vector<std::string>& package_paths = {});

class RobotModel {
 public:
  // Builds the model; every error names the file and the element. Reasons:
  // URDF_PARSE_ERROR, SRDF_PARSE_ERROR, DUPLICATE_NAME, UNKNOWN_LINK,
  // UNKNOWN_JOINT, UNKNOWN_GROUP, JOINT_CYCLE, MULTIPLE_ROOTS, GROUP_CYCLE,
  // INVALID_CHAIN, JOINT_NOT_IN_GROUP, INVALID_AXIS, INVALID_LIMITS,
  // INVALID_MIMIC, NON_FINITE_VALUE, INVALID_SHAPE_SIZE, INVALID_GEOMETRY,
  // INVALID_INERTIAL (a negative mass), INVALID_OPTIONS, and
  // for meshes MESH_NOT_FOUND, MESH_OUTSIDE_ROOT, MESH_PARSE_ERROR,
  // EMPTY_MESH, DEGENERATE_MESH, INVALID_SCALE.
  // SRDF groups list DOFs only: fixed and mimic joints contribute none; a
  // group_state leaves unlisted group DOFs at default_configuration().
  static StatusOr<std::shared_ptr<const RobotModel>> Load(const RobotSource& source,
                                                          const LoadOptions& options = {});

  // One robot of a composite: its links and joints named "<prefix>/<name>",
  // its root link fixed at X_WR in the composite's root frame.
  struct Part {
    std::string prefix;
    std::shared_ptr<const RobotModel> model;
    Eigen::Isometry3d X_WR = Eigen::Isometry3d::Identity();
  };
  // Several robots as one (a cell's robots planned together): a root link
  // "world" carrying each part. DOFs are the parts' in order; groups, group
  // states and disabled pairs are each part's, prefixed; every pair of links
  // of two parts is checked for collision. One more group, `joined`, has the
  // DOFs of the (prefixed) groups `joined_groups`, in order. Parts need
  // distinct, non-empty prefixes without '/' and no base joint of their own
  // (INVALID_ARGUMENT INVALID_PART); UNKNOWN_GROUP for a group no part has.
  static StatusOr<std::shared_ptr<const RobotModel>> Compose(
      std::string name, const std::vector<Part>& parts, const std::string& joined = "",
      const std::vector<std::string>& joined_groups = {});

  const std::string& name() const { return name_; }

  // Links in topological order: a parent precedes its children; 0 is the root.
  const std::vector<Link>& links() const { return links_; }
  // Joints in topological order; joint i's child is a link after its parent.
  const std::vector<Joint>& joints() const { return joints_; }
  int num_dofs() const { return static_cast<int>(dof_joint_.size()); }

  // The joint that owns each DOF and its name.
  int dof_joint(int dof) const { return dof_joint_[dof]; }
  const std::string& dof_name(int dof) const { return joints_[dof_joint_[dof]].name; }
  // Position limits (+-infinity for continuous and virtual translation DOFs).
  const Eigen::VectorXd& lower_limits() const { return lower_; }
  const Eigen::VectorXd& upper_limits() const { return upper_; }
  // Velocity limits in rad/s or m/s (+infinity when the URDF gives none).
  const Eigen::VectorXd& velocity_limits() const { return velocity_; }
  // Zero, clamped into the limits.
  const Eigen::VectorXd& default_configuration() const { return default_q_; }

  std::optional<int> FindLink(std::string_view name) const;
  std::optional<int> FindDof(std::string_view joint_name) const;
  const Group* FindGroup(std::string_view name) const;
  const std::vector<Group>& groups() const { return groups_; }
  const GroupState* FindGroupState(std::string_view group, std::string_view name) const;
  const std::vector<GroupState>& group_states() const { return group_states_; }

  // The DOFs whose motion moves `link` (its ancestors' DOFs and the DOFs their
  // mimic joints follow), ascending.
  const std::vector<int>& supporting_dofs(int link) const { return supporting_dofs_[link]; }
  // The moving joints (own DOF or mimic) between the root and `link`,
  // root first; what the Jacobians sum over.
  const std::vector<JointSupport>& supporting_joints(int link) const {
    return supporting_joints_[link];
  }

  BaseJoint base_joint() const { return base_; }
  const std::vector<SrdfVirtualJoint>& srdf_virtual_joints() const { return srdf_virtual_joints_; }

  // True when self-collision between the two links is not checked: the SRDF
  // disables the pair, or the links are adjacent (joined by one joint).
  bool SelfCollisionDisabled(int link_a, int link_b) const;

  // What loading passed over, one line each, as MoveIt warns of it: SRDF
  // disabled pairs naming a link the URDF lacks (Tesseract SRDFs name world
  // objects there, the PR2's "table_link").
  const std::vector<std::string>& warnings() const { return warnings_; }

 private:
  RobotModel() = default;
  friend class RobotModelBuilder;

  std::string name_;
  std::vector<Link> links_;
  std::vector<Joint> joints_;
  std::vector<int> dof_joint_;
  Eigen::VectorXd lower_, upper_, velocity_, default_q_;
  std::vector<Group> groups_;
  std::vector<GroupState> group_states_;
  std::vector<std::vector<int>> supporting_dofs_;
  std::vector<std::vector<JointSupport>> supporting_joints_;
  BaseJoint base_ = BaseJoint::kNone;
  std::vector<SrdfVirtualJoint> srdf_virtual_joints_;
  std::vector<std::vector<bool>> self_collision_disabled_;  // [link][link]
  std::vector<std::string> warnings_;
};

}  // namespace trajopt::kinematics
