#include "engine/io/cell_file.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <map>
#include <set>
#include <system_error>

#include <absl/strings/cord.h>
#include <fmt/format.h>
#include <fmt/ranges.h>
#include <yaml-cpp/yaml.h>

#include "engine/io/moveit_yaml.h"
#include "engine/io/text_file.h"

namespace trajopt::io {
namespace {

namespace fs = std::filesystem;

// What every field of one document shares: the name errors start with and
// where unknown keys are reported.
struct Document {
  std::string_view source;
  std::vector<std::string>* warnings;
};

// A YAML node with its path from the document root, so that every error and
// warning can say where it is ("robots[1].base_pose.orientation").
class Field {
 public:
  Field(const YAML::Node& node, std::string path, const Document* document)
      : node_(node), path_(std::move(path)), document_(document) {}

  const YAML::Node& node() const { return node_; }
  const std::string& path() const { return path_; }
  bool present() const { return node_.IsDefined() && !node_.IsNull(); }

  Status Error(std::string_view reason, std::string_view what) const {
    return InvalidArgument(reason, fmt::format("{}: {}: {}", document_->source, path_, what));
  }
  Status Invalid(std::string_view what) const { return Error(kCellInvalidField, what); }

  Field Child(std::string_view key) const {
    std::string child_path = path_.empty() ? std::string(key) : fmt::format("{}.{}", path_, key);
    YAML::Node child =
        node_.IsMap() ? node_[std::string(key)] : YAML::Node(YAML::NodeType::Undefined);
    return Field(child, std::move(child_path), document_);
  }
  Field Element(size_t i) const {
    return Field(node_[i], fmt::format("{}[{}]", path_, i), document_);
  }

  StatusOr<Field> Required(std::string_view key) const {
    Field child = Child(key);
    if (!child.present()) return child.Error(kCellMissingField, "missing");
    return child;
  }

  // The keys of this map in file order. yaml-cpp keeps a repeated key and
  // answers lookups with the first one, so a repetition would silently drop
  // a value: it is an error.
  StatusOr<std::vector<std::string>> Keys() const {
    if (!node_.IsMap()) return Invalid("expected a map");
    std::vector<std::string> keys;
    std::set<std::string> seen;
    for (const auto& entry : node_) {
      if (!entry.first.IsScalar()) return Invalid("expected string keys");
      const std::string& key = entry.first.Scalar();
      if (!seen.insert(key).second) return Child(key).Invalid("given twice");
      keys.push_back(key);
    }
    return keys;
  }

  // Checks this is a map without repeated keys and warns about each key
  // outside `known`.
  Status WarnUnknownKeys(const std::vector<std::string_view>& known) const {
    TRAJOPT_ASSIGN_OR_RETURN(std::vector<std::string> keys, Keys());
    for (const std::string& key : keys) {
      if (std::find(known.begin(), known.end(), key) == known.end()) {
        document_->warnings->push_back(
            fmt::format("{}: {}: unknown key, ignored", document_->source, Child(key).path()));
      }
    }
    return Status();
  }

  StatusOr<size_t> ListSize() const {
    if (!node_.IsSequence()) return Invalid("expected a list");
    return node_.size();
  }

  StatusOr<double> Number() const {
    double value = 0;
    if (!node_.IsScalar() || !YAML::convert<double>::decode(node_, value)) {
      return Invalid("expected a number");
    }
    if (!std::isfinite(value)) return Invalid(fmt::format("{} is not finite", node_.Scalar()));
    return value;
  }

  StatusOr<std::string> NonEmptyString() const {
    if (!node_.IsScalar()) return Invalid("expected a string");
    if (node_.Scalar().empty()) return Invalid("empty");
    return node_.Scalar();
  }

 private:
  YAML::Node node_;
  std::string path_;
  const Document* document_;
};

StatusOr<YAML::Node> ParseDocument(std::string_view yaml, std::string_view source) {
  try {
    YAML::Node root = YAML::Load(std::string(yaml));
    if (!root.IsMap()) {
      return InvalidArgument(kCellParseError,
                             fmt::format("{}: expected a YAML map at the top", source));
    }
    return root;
  } catch (const YAML::Exception& e) {
    return InvalidArgument(kCellParseError,
                           fmt::format("{}: YAML parse error at line {}, column {}: {}", source,
                                       e.mark.line + 1, e.mark.column + 1, e.msg));
  }
}

// A point or quaternion given either as a list in `axes` order or as a map
// keyed by the axis letters ({x:, y:, z:(, w:)}).
StatusOr<std::vector<double>> Coordinates(const Field& field, std::string_view axes) {
  std::vector<std::string_view> keys;
  for (size_t i = 0; i < axes.size(); ++i) keys.push_back(axes.substr(i, 1));
  const std::string as_list = fmt::format("[{}]", fmt::join(keys, ", "));
  std::vector<double> values;
  if (field.node().IsSequence()) {
    if (field.node().size() != axes.size()) {
      return field.Invalid(fmt::format("expected {} numbers {}", axes.size(), as_list));
    }
    for (size_t i = 0; i < axes.size(); ++i) {
      TRAJOPT_ASSIGN_OR_RETURN(double value, field.Element(i).Number());
      values.push_back(value);
    }
    return values;
  }
  if (!field.node().IsMap()) {
    return field.Invalid(
        fmt::format("expected a list {} or a map {{{}:}}", as_list, fmt::join(keys, ":, ")));
  }
  TRAJOPT_RETURN_IF_ERROR(field.WarnUnknownKeys(keys));
  for (std::string_view key : keys) {
    TRAJOPT_ASSIGN_OR_RETURN(Field coordinate, field.Required(key));
    TRAJOPT_ASSIGN_OR_RETURN(double value, coordinate.Number());
    values.push_back(value);
  }
  return values;
}

StatusOr<Eigen::Isometry3d> ParseBasePose(const Field& field) {
  TRAJOPT_RETURN_IF_ERROR(field.WarnUnknownKeys({"position", "orientation"}));
  Eigen::Isometry3d X_WB = Eigen::Isometry3d::Identity();
  if (Field position = field.Child("position"); position.present()) {
    TRAJOPT_ASSIGN_OR_RETURN(std::vector<double> p, Coordinates(position, "xyz"));
    X_WB.translation() = Eigen::Vector3d(p[0], p[1], p[2]);
  }
  if (Field orientation = field.Child("orientation"); orientation.present()) {
    TRAJOPT_ASSIGN_OR_RETURN(std::vector<double> q, Coordinates(orientation, "xyzw"));
    const Eigen::Quaterniond rotation(q[3], q[0], q[1], q[2]);
    if (!(rotation.norm() > 0)) return orientation.Invalid("zero quaternion");
    X_WB.linear() = rotation.normalized().toRotationMatrix();
  }
  return X_WB;
}

// {joint: value} in file order.
StatusOr<std::vector<std::pair<std::string, double>>> ParseJointValues(const Field& field) {
  TRAJOPT_ASSIGN_OR_RETURN(std::vector<std::string> joints, field.Keys());
  std::vector<std::pair<std::string, double>> values;
  for (const std::string& joint : joints) {
    TRAJOPT_ASSIGN_OR_RETURN(double value, field.Child(joint).Number());
    values.emplace_back(joint, value);
  }
  return values;
}

// `file` as written in the cell: relative to the cell's folder unless absolute.
std::string ResolvePath(const std::string& folder, const std::string& file) {
  if (folder.empty() || fs::path(file).is_absolute()) return file;
  return (fs::path(folder) / file).string();
}

// "cell0001" for "benchmarks/cells_panda/pair/cell0001/", and the working
// directory's name for "" or ".".
std::string FolderName(const std::string& folder) {
  std::error_code error;
  fs::path dir = fs::absolute(folder.empty() ? "." : folder, error);
  if (error) dir = folder;
  dir = dir.lexically_normal();
  if (!dir.has_filename()) dir = dir.parent_path();
  return dir.filename().string();
}

StatusOr<CellRobotSpec> ParseRobot(const Field& field, const std::string& folder) {
  TRAJOPT_RETURN_IF_ERROR(field.WarnUnknownKeys({"name", "urdf", "srdf", "base_pose", "start"}));
  CellRobotSpec robot;
  TRAJOPT_ASSIGN_OR_RETURN(Field name, field.Required("name"));
  TRAJOPT_ASSIGN_OR_RETURN(robot.name, name.NonEmptyString());
  if (robot.name.find('/') != std::string::npos) {
    return name.Invalid(
        fmt::format("'{}' contains '/', which separates robot and link in contacts", robot.name));
  }
  TRAJOPT_ASSIGN_OR_RETURN(Field urdf, field.Required("urdf"));
  TRAJOPT_ASSIGN_OR_RETURN(std::string urdf_file, urdf.NonEmptyString());
  robot.urdf_path = ResolvePath(folder, urdf_file);
  if (Field srdf = field.Child("srdf"); srdf.present()) {
    TRAJOPT_ASSIGN_OR_RETURN(std::string srdf_file, srdf.NonEmptyString());
    robot.srdf_path = ResolvePath(folder, srdf_file);
  }
  if (Field base_pose = field.Child("base_pose"); base_pose.present()) {
    TRAJOPT_ASSIGN_OR_RETURN(robot.X_WB, ParseBasePose(base_pose));
  }
  if (Field start = field.Child("start"); start.present()) {
    TRAJOPT_ASSIGN_OR_RETURN(robot.start, ParseJointValues(start));
  }
  return robot;
}

// Adds the tasks to `cell`, whose robots are already read from `robots`.
Status ParseTasks(const Field& tasks, const Field& robots, CellSpec* cell) {
  TRAJOPT_ASSIGN_OR_RETURN(size_t count, tasks.ListSize());
  struct LastTask {
    size_t index;
    double start_time_s;
  };
  std::map<std::string, LastTask> last_task_of_robot;
  for (size_t i = 0; i < count; ++i) {
    Field field = tasks.Element(i);
    TRAJOPT_RETURN_IF_ERROR(field.WarnUnknownKeys({"robot", "group", "goal", "start_time_s"}));
    CellTaskSpec task;
    TRAJOPT_ASSIGN_OR_RETURN(Field robot_field, field.Required("robot"));
    TRAJOPT_ASSIGN_OR_RETURN(task.robot, robot_field.NonEmptyString());
    const auto robot = std::find_if(cell->robots.begin(), cell->robots.end(),
                                    [&](const CellRobotSpec& r) { return r.name == task.robot; });
    if (robot == cell->robots.end()) {
      return robot_field.Error(kCellUnknownRobot, fmt::format("no robot named '{}'", task.robot));
    }
    if (robot->srdf_path.empty()) {
      return robots.Element(robot - cell->robots.begin())
          .Child("srdf")
          .Error(kCellMissingSrdf,
                 fmt::format("missing, but tasks[{}] plans robot '{}' and the SRDF's groups "
                             "define a task's joints",
                             i, task.robot));
    }
    TRAJOPT_ASSIGN_OR_RETURN(Field group, field.Required("group"));
    TRAJOPT_ASSIGN_OR_RETURN(task.group, group.NonEmptyString());
    TRAJOPT_ASSIGN_OR_RETURN(Field goal, field.Required("goal"));
    TRAJOPT_ASSIGN_OR_RETURN(task.goal, ParseJointValues(goal));
    TRAJOPT_ASSIGN_OR_RETURN(Field time, field.Required("start_time_s"));
    TRAJOPT_ASSIGN_OR_RETURN(task.start_time_s, time.Number());
    if (task.start_time_s < 0) {
      return time.Invalid(fmt::format("{} is negative", task.start_time_s));
    }
    const auto [last, first] =
        last_task_of_robot.try_emplace(task.robot, LastTask{i, task.start_time_s});
    if (!first) {
      if (!(task.start_time_s > last->second.start_time_s)) {
        return time.Error(
            kCellTaskOrder,
            fmt::format("{} is not after {}, the start of tasks[{}] of the same robot '{}'; a "
                        "robot's tasks must be listed in strictly increasing start_time_s",
                        task.start_time_s, last->second.start_time_s, last->second.index,
                        task.robot));
      }
      last->second = LastTask{i, task.start_time_s};
    }
    cell->tasks.push_back(std::move(task));
  }
  return Status();
}

// `status` with "<source>: scene: " before its message, code and payloads
// (the reason) kept.
Status InScene(const Status& status, std::string_view source) {
  Status prefixed(status.code(),
                  fmt::format("{}: scene: {}", source, std::string(status.message())));
  status.ForEachPayload([&prefixed](absl::string_view url, const absl::Cord& payload) {
    prefixed.SetPayload(url, payload);
  });
  return prefixed;
}

}  // namespace

StatusOr<CellSpec> ParseCellYaml(std::string_view yaml, const std::string& folder,
                                 std::string_view source) {
  TRAJOPT_ASSIGN_OR_RETURN(YAML::Node root_node, ParseDocument(yaml, source));
  CellSpec cell;
  std::string scene_path;
  try {
    const Document document{source, &cell.warnings};
    Field root(root_node, "", &document);
    TRAJOPT_RETURN_IF_ERROR(root.WarnUnknownKeys({"name", "robots", "scene", "tasks"}));
    if (Field name = root.Child("name"); name.present()) {
      TRAJOPT_ASSIGN_OR_RETURN(cell.name, name.NonEmptyString());
    } else {
      cell.name = FolderName(folder);
    }

    TRAJOPT_ASSIGN_OR_RETURN(Field robots, root.Required("robots"));
    TRAJOPT_ASSIGN_OR_RETURN(size_t robot_count, robots.ListSize());
    if (robot_count == 0) return robots.Invalid("expected at least one robot");
    for (size_t i = 0; i < robot_count; ++i) {
      Field field = robots.Element(i);
      TRAJOPT_ASSIGN_OR_RETURN(CellRobotSpec robot, ParseRobot(field, folder));
      for (size_t j = 0; j < i; ++j) {
        if (cell.robots[j].name == robot.name) {
          return field.Child("name").Error(
              kCellDuplicateRobot,
              fmt::format("'{}' is also the name of robots[{}]", robot.name, j));
        }
      }
      cell.robots.push_back(std::move(robot));
    }

    if (Field scene = root.Child("scene"); scene.present()) {
      TRAJOPT_ASSIGN_OR_RETURN(std::string scene_file, scene.NonEmptyString());
      scene_path = ResolvePath(folder, scene_file);
    }
    if (Field tasks = root.Child("tasks"); tasks.present()) {
      TRAJOPT_RETURN_IF_ERROR(ParseTasks(tasks, robots, &cell));
    }
  } catch (const YAML::Exception& e) {
    return InvalidArgument(kCellParseError, fmt::format("{}: {}", source, e.what()));
  }
  if (!scene_path.empty()) {
    StatusOr<collision::Scene> scene = LoadPlanningSceneYaml(scene_path);
    if (!scene.ok()) return InScene(scene.status(), source);
    cell.scene = *std::move(scene);
  }
  return cell;
}

StatusOr<CellSpec> LoadCellYaml(const std::string& path) {
  TRAJOPT_ASSIGN_OR_RETURN(std::string text, ReadTextFile(path));
  return ParseCellYaml(text, fs::path(path).parent_path().string(), FileName(path));
}

}  // namespace trajopt::io
