#pragma once
// Multi-robot workcells: cell.yaml as defined in
// benchmarks/cells_panda/FORMAT.md section 1 (robots with base poses and
// start states in one static scene, and tasks planned in the listed order),
// read into plain data.
//
// Only what the file itself can tell is checked here. What needs a robot model
// (joint names, limits, group membership, goals naming exactly the group's
// joints) is the caller's check after loading the URDF and SRDF.
//
// Errors are InvalidArgument with one of the reasons below, naming the file
// and the YAML path, e.g.
//   "cell.yaml: robots[1].base_pose.orientation: zero quaternion"

#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include <Eigen/Geometry>

#include "engine/collision/scene.h"
#include "engine/common/status.h"

namespace trajopt::io {

// Not YAML, or not a map at the top.
inline constexpr char kCellParseError[] = "CELL_YAML_PARSE_ERROR";
// A required key is absent (or null).
inline constexpr char kCellMissingField[] = "CELL_YAML_MISSING_FIELD";
// A value of the wrong kind or count, a non-finite number, a zero quaternion,
// an empty string, a robot name with '/', a negative start_time_s, a key or
// joint given twice in one map.
inline constexpr char kCellInvalidField[] = "CELL_YAML_INVALID_FIELD";
// Two robots with the same name.
inline constexpr char kCellDuplicateRobot[] = "CELL_YAML_DUPLICATE_ROBOT";
// A task naming a robot the cell does not have.
inline constexpr char kCellUnknownRobot[] = "CELL_YAML_UNKNOWN_ROBOT";
// A robot with tasks and no srdf (its groups define the tasks' joints).
inline constexpr char kCellMissingSrdf[] = "CELL_YAML_MISSING_SRDF";
// A robot's tasks not listed in strictly increasing start_time_s.
inline constexpr char kCellTaskOrder[] = "CELL_YAML_TASK_ORDER";

struct CellRobotSpec {
  std::string name;       // unique in the cell, non-empty, no '/'
  std::string urdf_path;  // a relative path in the file is joined to the cell's folder
  std::string srdf_path;  // likewise; empty when not given
  // Pose of the URDF root link in the scene frame; identity when base_pose
  // (or either of its keys) is absent. The quaternion is normalised.
  Eigen::Isometry3d X_WB = Eigen::Isometry3d::Identity();
  std::vector<std::pair<std::string, double>> start;  // joint -> value, in file order
};

struct CellTaskSpec {
  std::string robot;  // names one of CellSpec::robots
  std::string group;  // an SRDF group of that robot (not checked here)
  std::vector<std::pair<std::string, double>> goal;  // joint -> value, in file order
  double start_time_s = 0;                           // >= 0
};

struct CellSpec {
  // The top-level `name` when given, else the last component of the cell's
  // folder ("cell0001").
  std::string name;
  std::vector<CellRobotSpec> robots;  // at least one
  // The `scene` file, read by LoadPlanningSceneYaml; nullopt without `scene`.
  // That reader differs from FORMAT.md section 1: it skips the file's
  // allowed_collision_matrix (which the cell applies within each robot),
  // accepts meshes and rejects cones.
  std::optional<collision::Scene> scene;
  std::vector<CellTaskSpec> tasks;  // in planning (priority) order
  // One line per unknown key ("cell.yaml: robots[0].colour: unknown key,
  // ignored"): FORMAT.md ignores them, so they are reported, not rejected.
  std::vector<std::string> warnings;
};

// `folder` is the directory relative paths in the file are resolved against
// (unchanged when empty, i.e. relative to the working directory); `source`
// names the document in errors and warnings. A `scene` is read from disk;
// its errors keep their code and reason (MOVEIT_YAML_*, FILE_NOT_FOUND) and
// are prefixed with "<source>: scene: ". Every check on cell.yaml runs before
// the scene is read.
StatusOr<CellSpec> ParseCellYaml(std::string_view yaml, const std::string& folder,
                                 std::string_view source);
// Reads the file at `path` (NotFound, FILE_NOT_FOUND when it cannot) and
// parses it against its own folder, naming it by its file name in errors.
StatusOr<CellSpec> LoadCellYaml(const std::string& path);

}  // namespace trajopt::io
