#include "engine/io/moveit_yaml.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <memory>
#include <set>

#include <fmt/format.h>
#include <yaml-cpp/yaml.h>

#include "engine/common/convex_hull.h"
#include "engine/io/text_file.h"

namespace trajopt::io {
namespace {

constexpr char kParseError[] = "MOVEIT_YAML_PARSE_ERROR";
constexpr char kInvalidField[] = "MOVEIT_YAML_INVALID_FIELD";

// A YAML node with its path from the document root, so every error can say
// where it is ("world.collision_objects[3].primitives[0].dimensions").
class Field {
 public:
  Field(YAML::Node node, std::string path, std::string_view source)
      : node_(std::move(node)), path_(std::move(path)), source_(source) {}

  const YAML::Node& node() const { return node_; }
  const std::string& path() const { return path_; }
  bool present() const { return node_.IsDefined() && !node_.IsNull(); }

  Status Error(std::string_view what) const {
    return InvalidArgument(kInvalidField, fmt::format("{}: {}: {}", source_, path_, what));
  }

  // The child `key` of this map (undefined when missing).
  Field Child(std::string_view key) const {
    std::string child_path = path_.empty() ? std::string(key) : fmt::format("{}.{}", path_, key);
    YAML::Node child =
        node_.IsMap() ? node_[std::string(key)] : YAML::Node(YAML::NodeType::Undefined);
    return Field(child, std::move(child_path), source_);
  }
  Field Element(size_t i) const {
    return Field(node_[i], fmt::format("{}[{}]", path_, i), source_);
  }

  StatusOr<Field> Required(std::string_view key) const {
    Field child = Child(key);
    if (!child.present()) return child.Error("missing");
    return child;
  }

  // Rejects keys of this map outside `known`, naming the first one.
  Status CheckKeys(std::initializer_list<std::string_view> known) const {
    if (!node_.IsMap()) return Error("expected a map");
    for (const auto& entry : node_) {
      const std::string key = entry.first.as<std::string>();
      if (std::find(known.begin(), known.end(), key) == known.end()) {
        return Child(key).Error("unsupported field");
      }
    }
    return Status();
  }

  StatusOr<size_t> SequenceSize() const {
    if (!node_.IsSequence()) return Error("expected a list");
    return node_.size();
  }

  StatusOr<double> Number() const {
    double value = 0;
    if (!node_.IsScalar() || !YAML::convert<double>::decode(node_, value) ||
        !std::isfinite(value)) {
      return Error("expected a finite number");
    }
    return value;
  }
  StatusOr<std::string> String() const {
    if (!node_.IsScalar()) return Error("expected a string");
    return node_.Scalar();
  }
  StatusOr<std::vector<double>> Numbers() const {
    TRAJOPT_ASSIGN_OR_RETURN(size_t size, SequenceSize());
    std::vector<double> values;
    for (size_t i = 0; i < size; ++i) {
      TRAJOPT_ASSIGN_OR_RETURN(double value, Element(i).Number());
      values.push_back(value);
    }
    return values;
  }
  StatusOr<std::vector<double>> Numbers(size_t expected) const {
    auto values = Numbers();
    if (!values.ok() || values->size() != expected) {
      return Error(fmt::format("expected {} numbers", expected));
    }
    return values;
  }
  StatusOr<std::vector<std::string>> Strings() const {
    TRAJOPT_ASSIGN_OR_RETURN(size_t size, SequenceSize());
    std::vector<std::string> values;
    for (size_t i = 0; i < size; ++i) {
      TRAJOPT_ASSIGN_OR_RETURN(std::string value, Element(i).String());
      values.push_back(std::move(value));
    }
    return values;
  }
  // An empty list or absent: the field says nothing.
  bool EmptyOrAbsent() const {
    return !present() || (node_.IsSequence() && node_.size() == 0) ||
           (node_.IsMap() && node_.size() == 0);
  }

 private:
  YAML::Node node_;
  std::string path_;
  std::string_view source_;
};

StatusOr<YAML::Node> ParseDocument(std::string_view yaml, std::string_view source) {
  try {
    YAML::Node root = YAML::Load(std::string(yaml));
    if (!root.IsMap()) {
      return InvalidArgument(kParseError,
                             fmt::format("{}: expected a YAML map at the top", source));
    }
    return root;
  } catch (const YAML::Exception& e) {
    return InvalidArgument(kParseError,
                           fmt::format("{}: YAML parse error at line {}, column {}: {}", source,
                                       e.mark.line + 1, e.mark.column + 1, e.msg));
  }
}

// A translation [x, y, z] and a unit quaternion [x, y, z, w]: a
// geometry_msgs/Pose (position, orientation) or Transform (translation,
// rotation).
StatusOr<Eigen::Isometry3d> ParsePose(const Field& field, const char* position = "position",
                                      const char* orientation = "orientation") {
  TRAJOPT_RETURN_IF_ERROR(field.CheckKeys({position, orientation}));
  TRAJOPT_ASSIGN_OR_RETURN(Field position_field, field.Required(position));
  TRAJOPT_ASSIGN_OR_RETURN(Field orientation_field, field.Required(orientation));
  TRAJOPT_ASSIGN_OR_RETURN(std::vector<double> p, position_field.Numbers(3));
  TRAJOPT_ASSIGN_OR_RETURN(std::vector<double> q, orientation_field.Numbers(4));
  Eigen::Quaterniond rotation(q[3], q[0], q[1], q[2]);
  const double norm = rotation.norm();
  // MBM writes unit quaternions to ~16 digits; anything far from unit is a
  // broken file rather than rounding.
  if (std::abs(norm - 1.0) > 1e-3) {
    return orientation_field.Error(fmt::format("quaternion norm is {}, expected 1", norm));
  }
  Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
  X.linear() = rotation.normalized().toRotationMatrix();
  X.translation() = Eigen::Vector3d(p[0], p[1], p[2]);
  return X;
}

// shape_msgs/SolidPrimitive: type (name or the message's enum number) and
// dimensions in the message's order.
StatusOr<Shape> ParsePrimitive(const Field& field) {
  TRAJOPT_RETURN_IF_ERROR(field.CheckKeys({"type", "dimensions"}));
  TRAJOPT_ASSIGN_OR_RETURN(Field type_field, field.Required("type"));
  TRAJOPT_ASSIGN_OR_RETURN(Field dims, field.Required("dimensions"));
  TRAJOPT_ASSIGN_OR_RETURN(std::string type, type_field.String());
  if (type == "box" || type == "1") {
    TRAJOPT_ASSIGN_OR_RETURN(std::vector<double> d, dims.Numbers(3));
    return Shape(Box{Eigen::Vector3d(d[0], d[1], d[2])});
  }
  if (type == "sphere" || type == "2") {
    TRAJOPT_ASSIGN_OR_RETURN(std::vector<double> d, dims.Numbers(1));
    return Shape(Sphere{d[0]});
  }
  if (type == "cylinder" || type == "3") {
    TRAJOPT_ASSIGN_OR_RETURN(std::vector<double> d, dims.Numbers(2));
    return Shape(Cylinder{.radius_m = d[1], .length_m = d[0]});
  }
  return type_field.Error(
      fmt::format("unsupported primitive type '{}' (box, sphere, cylinder)", type));
}

// shape_msgs/Mesh: vertices[] {x, y, z}, triangles[] {vertex_indices: [a, b, c]}.
StatusOr<Shape> ParseMesh(const Field& field, std::string_view source) {
  TRAJOPT_RETURN_IF_ERROR(field.CheckKeys({"vertices", "triangles"}));
  TRAJOPT_ASSIGN_OR_RETURN(Field vertices_field, field.Required("vertices"));
  TRAJOPT_ASSIGN_OR_RETURN(Field triangles_field, field.Required("triangles"));
  auto mesh = std::make_shared<TriangleMesh>();
  TRAJOPT_ASSIGN_OR_RETURN(size_t vertex_count, vertices_field.SequenceSize());
  for (size_t i = 0; i < vertex_count; ++i) {
    Field vertex = vertices_field.Element(i);
    TRAJOPT_RETURN_IF_ERROR(vertex.CheckKeys({"x", "y", "z"}));
    Eigen::Vector3d v;
    for (int axis = 0; axis < 3; ++axis) {
      TRAJOPT_ASSIGN_OR_RETURN(Field coordinate, vertex.Required(std::string(1, "xyz"[axis])));
      TRAJOPT_ASSIGN_OR_RETURN(v[axis], coordinate.Number());
    }
    mesh->vertices.push_back(v);
  }
  TRAJOPT_ASSIGN_OR_RETURN(size_t triangle_count, triangles_field.SequenceSize());
  for (size_t i = 0; i < triangle_count; ++i) {
    Field triangle = triangles_field.Element(i);
    TRAJOPT_RETURN_IF_ERROR(triangle.CheckKeys({"vertex_indices"}));
    TRAJOPT_ASSIGN_OR_RETURN(Field indices_field, triangle.Required("vertex_indices"));
    TRAJOPT_ASSIGN_OR_RETURN(std::vector<double> indices, indices_field.Numbers(3));
    std::array<int, 3> t{};
    for (int k = 0; k < 3; ++k) {
      if (indices[k] < 0 || indices[k] >= static_cast<double>(vertex_count) ||
          indices[k] != std::floor(indices[k])) {
        return indices_field.Error(
            fmt::format("vertex index {} is not one of the {} vertices", indices[k], vertex_count));
      }
      t[k] = static_cast<int>(indices[k]);
    }
    mesh->triangles.push_back(t);
  }
  std::string what = fmt::format("{}: {}", source, field.path());
  TRAJOPT_ASSIGN_OR_RETURN(ConvexHull hull, ComputeConvexHull(mesh->vertices, 0, what));
  return Shape(Mesh{.triangles = std::move(mesh),
                    .hull = std::make_shared<const ConvexHull>(std::move(hull)),
                    .source = std::move(what)});
}

// Appends the SceneObjects of one collision_objects[] entry.
Status ParseCollisionObject(const Field& object, std::string_view source,
                            std::vector<collision::SceneObject>* out) {
  TRAJOPT_RETURN_IF_ERROR(
      object.CheckKeys({"id", "pose", "primitives", "primitive_poses", "meshes", "mesh_poses"}));
  TRAJOPT_ASSIGN_OR_RETURN(Field id_field, object.Required("id"));
  TRAJOPT_ASSIGN_OR_RETURN(std::string id, id_field.String());
  if (id.empty()) return id_field.Error("empty id");
  Eigen::Isometry3d X_WB = Eigen::Isometry3d::Identity();
  if (Field pose = object.Child("pose"); pose.present()) {
    TRAJOPT_ASSIGN_OR_RETURN(X_WB, ParsePose(pose));
  }

  struct Part {
    Shape shape;
    Eigen::Isometry3d X_BO;
  };
  std::vector<Part> parts;
  for (const auto& [shapes_key, poses_key] :
       {std::pair{"primitives", "primitive_poses"}, std::pair{"meshes", "mesh_poses"}}) {
    Field shapes = object.Child(shapes_key);
    Field poses = object.Child(poses_key);
    if (shapes.EmptyOrAbsent() && poses.EmptyOrAbsent()) continue;
    TRAJOPT_ASSIGN_OR_RETURN(size_t shape_count, shapes.SequenceSize());
    TRAJOPT_ASSIGN_OR_RETURN(size_t pose_count, poses.SequenceSize());
    if (pose_count != shape_count) {
      return poses.Error(fmt::format("{} poses for {} {}", pose_count, shape_count, shapes_key));
    }
    for (size_t k = 0; k < shape_count; ++k) {
      StatusOr<Shape> shape = std::string_view(shapes_key) == "primitives"
                                  ? ParsePrimitive(shapes.Element(k))
                                  : ParseMesh(shapes.Element(k), source);
      if (!shape.ok()) return shape.status();
      TRAJOPT_ASSIGN_OR_RETURN(Eigen::Isometry3d X_BO, ParsePose(poses.Element(k)));
      parts.push_back({*std::move(shape), X_BO});
    }
  }
  if (parts.empty())
    return object.Error(fmt::format("object '{}' has no primitives or meshes", id));
  for (size_t k = 0; k < parts.size(); ++k) {
    out->push_back({.id = parts.size() == 1 ? id : fmt::format("{}/{}", id, k),
                    .shape = std::move(parts[k].shape),
                    .X_WO = X_WB * parts[k].X_BO});
  }
  return Status();
}

StatusOr<std::vector<double>> JointStatePositions(const Field& joint_state,
                                                  std::vector<std::string>* names) {
  TRAJOPT_RETURN_IF_ERROR(
      joint_state.CheckKeys({"name", "position", "velocity", "effort", "header"}));
  TRAJOPT_ASSIGN_OR_RETURN(Field name_field, joint_state.Required("name"));
  TRAJOPT_ASSIGN_OR_RETURN(Field position_field, joint_state.Required("position"));
  TRAJOPT_ASSIGN_OR_RETURN(*names, name_field.Strings());
  TRAJOPT_ASSIGN_OR_RETURN(std::vector<double> positions, position_field.Numbers());
  if (positions.size() != names->size()) {
    return position_field.Error(
        fmt::format("{} positions for {} joint names", positions.size(), names->size()));
  }
  return positions;
}

template <typename T>
StatusOr<T> LoadFile(const std::string& path,
                     StatusOr<T> (*parse)(std::string_view, std::string_view)) {
  TRAJOPT_ASSIGN_OR_RETURN(std::string text, ReadTextFile(path));
  return parse(text, FileName(path));
}

}  // namespace

StatusOr<collision::Scene> ParsePlanningSceneYaml(std::string_view yaml, std::string_view source) {
  TRAJOPT_ASSIGN_OR_RETURN(YAML::Node root_node, ParseDocument(yaml, source));
  try {
    Field root(root_node, "", source);
    TRAJOPT_RETURN_IF_ERROR(
        root.CheckKeys({"name", "robot_state", "robot_model_name", "fixed_frame_transforms",
                        "allowed_collision_matrix", "link_padding", "link_scale", "object_colors",
                        "world", "is_diff"}));
    collision::Scene scene;
    Field world = root.Child("world");
    if (world.present()) {
      TRAJOPT_RETURN_IF_ERROR(world.CheckKeys({"collision_objects"}));
      Field objects = world.Child("collision_objects");
      if (objects.present()) {
        TRAJOPT_ASSIGN_OR_RETURN(size_t count, objects.SequenceSize());
        for (size_t i = 0; i < count; ++i) {
          TRAJOPT_RETURN_IF_ERROR(ParseCollisionObject(objects.Element(i), source, &scene.objects));
        }
      }
    }
    if (Status valid = collision::ValidateScene(scene); !valid.ok()) {
      return InvalidArgument(kInvalidField,
                             fmt::format("{}: {}", source, std::string(valid.message())));
    }
    return scene;
  } catch (const YAML::Exception& e) {
    return InvalidArgument(kParseError, fmt::format("{}: {}", source, e.what()));
  }
}

StatusOr<collision::Scene> LoadPlanningSceneYaml(const std::string& path) {
  return LoadFile<collision::Scene>(path, &ParsePlanningSceneYaml);
}

StatusOr<Eigen::VectorXd> ParseJointLimitsYaml(std::string_view yaml,
                                               const kinematics::RobotModel& model,
                                               std::string_view source) {
  TRAJOPT_ASSIGN_OR_RETURN(YAML::Node root_node, ParseDocument(yaml, source));
  try {
    Field root(root_node, "", source);
    TRAJOPT_RETURN_IF_ERROR(root.CheckKeys({"joint_limits", "default_velocity_scaling_factor",
                                            "default_acceleration_scaling_factor"}));
    Eigen::VectorXd limits =
        Eigen::VectorXd::Constant(model.num_dofs(), std::numeric_limits<double>::quiet_NaN());
    TRAJOPT_ASSIGN_OR_RETURN(Field joints, root.Required("joint_limits"));
    if (!joints.node().IsMap()) return joints.Error("expected a map");
    for (const auto& entry : joints.node()) {
      const std::string name = entry.first.as<std::string>();
      Field joint = joints.Child(name);
      TRAJOPT_RETURN_IF_ERROR(joint.CheckKeys(
          {"has_velocity_limits", "max_velocity", "has_acceleration_limits", "max_acceleration",
           "has_deceleration_limits", "max_deceleration", "has_jerk_limits", "max_jerk",
           "has_effort_limits", "max_effort", "has_position_limits", "min_position",
           "max_position", "angle_wraparound"}));
      const auto& model_joints = model.joints();
      if (std::none_of(model_joints.begin(), model_joints.end(),
                       [&](const kinematics::Joint& j) { return j.name == name; })) {
        return joint.Error(fmt::format("robot '{}' has no joint '{}'", model.name(), name));
      }
      Field has = joint.Child("has_acceleration_limits");
      if (!has.present() || !has.node().as<bool>()) continue;
      TRAJOPT_ASSIGN_OR_RETURN(Field value_field, joint.Required("max_acceleration"));
      TRAJOPT_ASSIGN_OR_RETURN(const double value, value_field.Number());
      if (!(value > 0)) return value_field.Error("must be positive");
      if (const auto dof = model.FindDof(name)) limits(*dof) = value;
    }
    return limits;
  } catch (const YAML::Exception& e) {
    return InvalidArgument(kParseError, fmt::format("{}: {}", source, e.what()));
  }
}

StatusOr<MotionPlanRequest> ParseMotionPlanRequestYaml(std::string_view yaml,
                                                       std::string_view source) {
  TRAJOPT_ASSIGN_OR_RETURN(YAML::Node root_node, ParseDocument(yaml, source));
  try {
    Field root(root_node, "", source);
    TRAJOPT_RETURN_IF_ERROR(root.CheckKeys(
        {"workspace_parameters", "start_state", "goal_constraints", "path_constraints",
         "trajectory_constraints", "reference_trajectories", "pipeline_id", "planner_id",
         "group_name", "num_planning_attempts", "allowed_planning_time",
         "max_velocity_scaling_factor", "max_acceleration_scaling_factor",
         "cartesian_speed_limited_link", "max_cartesian_speed"}));
    for (std::string_view unsupported : {"path_constraints", "trajectory_constraints"}) {
      Field field = root.Child(unsupported);
      if (!field.EmptyOrAbsent()) {
        // A map of empty lists (MoveIt's default message) says nothing either.
        bool all_empty = field.node().IsMap();
        if (all_empty) {
          for (const auto& entry : field.node()) {
            const std::string key = entry.first.as<std::string>();
            all_empty = all_empty && (key == "name" || field.Child(key).EmptyOrAbsent());
          }
        }
        if (!all_empty) return field.Error("not supported");
      }
    }

    MotionPlanRequest request;
    TRAJOPT_ASSIGN_OR_RETURN(Field group_field, root.Required("group_name"));
    TRAJOPT_ASSIGN_OR_RETURN(request.group_name, group_field.String());

    TRAJOPT_ASSIGN_OR_RETURN(Field start_state, root.Required("start_state"));
    TRAJOPT_RETURN_IF_ERROR(start_state.CheckKeys(
        {"joint_state", "multi_dof_joint_state", "attached_collision_objects", "is_diff"}));
    if (Field attached = start_state.Child("attached_collision_objects");
        !attached.EmptyOrAbsent()) {
      return attached.Error("not supported");
    }
    TRAJOPT_ASSIGN_OR_RETURN(Field joint_state, start_state.Required("joint_state"));
    std::vector<std::string> names;
    TRAJOPT_ASSIGN_OR_RETURN(std::vector<double> positions,
                             JointStatePositions(joint_state, &names));
    std::set<std::string> seen;
    for (size_t i = 0; i < names.size(); ++i) {
      if (!seen.insert(names[i]).second) {
        return joint_state.Child("name").Error(fmt::format("joint '{}' listed twice", names[i]));
      }
      request.start.emplace_back(names[i], positions[i]);
    }
    if (Field multi = start_state.Child("multi_dof_joint_state"); !multi.EmptyOrAbsent()) {
      TRAJOPT_RETURN_IF_ERROR(
          multi.CheckKeys({"joint_names", "transforms", "twist", "wrench", "header"}));
      TRAJOPT_ASSIGN_OR_RETURN(Field names_field, multi.Required("joint_names"));
      TRAJOPT_ASSIGN_OR_RETURN(std::vector<std::string> joints, names_field.Strings());
      TRAJOPT_ASSIGN_OR_RETURN(Field transforms, multi.Required("transforms"));
      TRAJOPT_ASSIGN_OR_RETURN(size_t transform_count, transforms.SequenceSize());
      if (transform_count != joints.size()) {
        return transforms.Error(
            fmt::format("{} transforms for {} joint names", transform_count, joints.size()));
      }
      for (size_t i = 0; i < joints.size(); ++i) {
        if (!seen.insert(joints[i]).second) {
          return names_field.Error(fmt::format("joint '{}' listed twice", joints[i]));
        }
        TRAJOPT_ASSIGN_OR_RETURN(Eigen::Isometry3d X,
                                 ParsePose(transforms.Element(i), "translation", "rotation"));
        request.start_multi_dof.emplace_back(joints[i], X);
      }
    }

    TRAJOPT_ASSIGN_OR_RETURN(Field goals, root.Required("goal_constraints"));
    TRAJOPT_ASSIGN_OR_RETURN(size_t goal_count, goals.SequenceSize());
    if (goal_count != 1) {
      return goals.Error(
          fmt::format("{} goals given; exactly one joint-space goal is supported", goal_count));
    }
    Field goal = goals.Element(0);
    TRAJOPT_RETURN_IF_ERROR(goal.CheckKeys({"name", "joint_constraints", "position_constraints",
                                            "orientation_constraints", "visibility_constraints"}));
    for (std::string_view unsupported :
         {"position_constraints", "orientation_constraints", "visibility_constraints"}) {
      if (Field field = goal.Child(unsupported); !field.EmptyOrAbsent()) {
        return field.Error("not supported (only joint-space goals)");
      }
    }
    TRAJOPT_ASSIGN_OR_RETURN(Field joints, goal.Required("joint_constraints"));
    TRAJOPT_ASSIGN_OR_RETURN(size_t joint_count, joints.SequenceSize());
    for (size_t i = 0; i < joint_count; ++i) {
      Field joint = joints.Element(i);
      // Tolerances and weights configure MoveIt's goal sampler; the planner
      // reaches joint goals to its own 1e-3 rad.
      TRAJOPT_RETURN_IF_ERROR(joint.CheckKeys(
          {"joint_name", "position", "tolerance_above", "tolerance_below", "weight"}));
      TRAJOPT_ASSIGN_OR_RETURN(Field name_field, joint.Required("joint_name"));
      TRAJOPT_ASSIGN_OR_RETURN(Field position_field, joint.Required("position"));
      TRAJOPT_ASSIGN_OR_RETURN(std::string name, name_field.String());
      TRAJOPT_ASSIGN_OR_RETURN(double position, position_field.Number());
      if (!request.goal.emplace(name, position).second) {
        return name_field.Error(fmt::format("joint '{}' constrained twice", name));
      }
    }
    if (Field workspace = root.Child("workspace_parameters"); !workspace.EmptyOrAbsent()) {
      TRAJOPT_RETURN_IF_ERROR(workspace.CheckKeys({"header", "min_corner", "max_corner"}));
      TRAJOPT_ASSIGN_OR_RETURN(Field min_field, workspace.Required("min_corner"));
      TRAJOPT_ASSIGN_OR_RETURN(Field max_field, workspace.Required("max_corner"));
      TRAJOPT_ASSIGN_OR_RETURN(std::vector<double> lo, min_field.Numbers(3));
      TRAJOPT_ASSIGN_OR_RETURN(std::vector<double> hi, max_field.Numbers(3));
      const Eigen::AlignedBox3d box(Eigen::Vector3d(lo[0], lo[1], lo[2]),
                                    Eigen::Vector3d(hi[0], hi[1], hi[2]));
      if (box.min() != box.max()) request.workspace = box;
    }
    for (const auto& [key, target] :
         {std::pair{"max_velocity_scaling_factor", &request.velocity_scaling},
          std::pair{"max_acceleration_scaling_factor", &request.acceleration_scaling}}) {
      Field factor = root.Child(key);
      if (factor.EmptyOrAbsent()) continue;
      TRAJOPT_ASSIGN_OR_RETURN(const double value, factor.Number());
      if (!(value >= 0 && value <= 1)) return factor.Error("must be in [0, 1]");
      *target = value == 0 ? 1.0 : value;
    }
    return request;
  } catch (const YAML::Exception& e) {
    return InvalidArgument(kParseError, fmt::format("{}: {}", source, e.what()));
  }
}

StatusOr<MotionPlanRequest> LoadMotionPlanRequestYaml(const std::string& path) {
  return LoadFile<MotionPlanRequest>(path, &ParseMotionPlanRequestYaml);
}

namespace {

// The base variables of virtual joint `joint` at pose X (kinematics::BaseJoint
// names them); none, for a virtual joint the robot has no base for, at the
// identity.
StatusOr<std::vector<std::pair<std::string, double>>> BaseValues(
    const kinematics::RobotModel& model, const std::string& joint, const Eigen::Isometry3d& X,
    std::string_view source) {
  const auto& virtual_joints = model.srdf_virtual_joints();
  if (std::none_of(virtual_joints.begin(), virtual_joints.end(),
                   [&](const auto& vj) { return vj.name == joint; })) {
    return InvalidArgument(
        kInvalidField,
        fmt::format("{}: start_state.multi_dof_joint_state: '{}' is not a virtual joint of "
                    "robot '{}'",
                    source, joint, model.name()));
  }
  const Eigen::Matrix3d& R = X.linear();
  const Eigen::Vector3d& p = X.translation();
  auto error = [&](std::string_view why) {
    return InvalidArgument(
        kInvalidField,
        fmt::format("{}: start_state.multi_dof_joint_state: '{}' at ({}, {}, {}): {}", source,
                    joint, p.x(), p.y(), p.z(), why));
  };
  if (model.FindDof(joint + "/theta")) {  // planar
    if (std::abs(p.z()) > 1e-9 || std::abs(R(2, 2) - 1) > 1e-9) {
      return error("a planar base moves in the xy plane and turns about z only");
    }
    return std::vector<std::pair<std::string, double>>{
        {joint + "/x", p.x()},
        {joint + "/y", p.y()},
        {joint + "/theta", std::atan2(R(1, 0), R(0, 0))}};
  }
  if (model.FindDof(joint + "/yaw")) {  // floating: R = Rz(yaw) Ry(pitch) Rx(roll)
    return std::vector<std::pair<std::string, double>>{
        {joint + "/trans_x", p.x()},
        {joint + "/trans_y", p.y()},
        {joint + "/trans_z", p.z()},
        {joint + "/yaw", std::atan2(R(1, 0), R(0, 0))},
        {joint + "/pitch", std::asin(std::clamp(-R(2, 0), -1.0, 1.0))},
        {joint + "/roll", std::atan2(R(2, 1), R(2, 2))}};
  }
  if (p.norm() > 1e-9 || (R - Eigen::Matrix3d::Identity()).norm() > 1e-9) {
    return error("the robot has no base joint and stands at the world origin");
  }
  return std::vector<std::pair<std::string, double>>{};
}

}  // namespace

StatusOr<planning::PlanRequest> ToPlanRequest(const MotionPlanRequest& request,
                                              const kinematics::RobotModel& model,
                                              std::string_view source) {
  const kinematics::Group* group = model.FindGroup(request.group_name);
  if (group == nullptr) {
    return InvalidArgument(kInvalidField,
                           fmt::format("{}: group_name: robot '{}' has no group '{}'", source,
                                       model.name(), request.group_name));
  }
  std::vector<std::pair<std::string, double>> start = request.start;
  for (const auto& [joint, X] : request.start_multi_dof) {
    TRAJOPT_ASSIGN_OR_RETURN(auto values, BaseValues(model, joint, X, source));
    start.insert(start.end(), values.begin(), values.end());
  }
  Eigen::VectorXd q = model.default_configuration();
  for (const auto& [name, position] : start) {
    if (std::optional<int> dof = model.FindDof(name)) q[*dof] = position;
  }

  planning::PlanRequest plan;
  plan.group = group->name;
  const int k = static_cast<int>(group->dofs.size());
  plan.start.resize(k);
  Eigen::VectorXd goal(k);
  for (int i = 0; i < k; ++i) {
    const std::string& name = model.dof_name(group->dofs[i]);
    const bool in_start = std::any_of(start.begin(), start.end(),
                                      [&name](const auto& entry) { return entry.first == name; });
    if (!in_start) {
      return InvalidArgument(
          kInvalidField,
          fmt::format("{}: start_state.joint_state: group joint '{}' missing", source, name));
    }
    auto it = request.goal.find(name);
    if (it == request.goal.end()) {
      return InvalidArgument(
          kInvalidField,
          fmt::format("{}: goal_constraints[0].joint_constraints: group joint '{}' missing", source,
                      name));
    }
    plan.start[i] = q[group->dofs[i]];
    goal[i] = it->second;
  }
  for (const auto& [name, position] : request.goal) {
    std::optional<int> dof = model.FindDof(name);
    if (!dof || std::find(group->dofs.begin(), group->dofs.end(), *dof) != group->dofs.end()) {
      continue;
    }
    if (std::abs(position - q[*dof]) > 1e-9) {
      return InvalidArgument(
          kInvalidField,
          fmt::format("{}: goal_constraints[0].joint_constraints: joint '{}' is outside group '{}' "
                      "and its goal {} differs from its start {}",
                      source, name, group->name, position, q[*dof]));
    }
  }
  plan.fixed_positions = q;
  plan.goal = planning::JointGoal{goal};
  plan.workspace = request.workspace;
  plan.timing.velocity_scaling = request.velocity_scaling;
  plan.timing.acceleration_scaling = request.acceleration_scaling;
  return plan;
}

}  // namespace trajopt::io
