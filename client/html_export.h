#pragma once
// `trajopt plan --html FILE`: the viewer's page (server/viewer.h) for one
// plan result, written standalone: three.js, the page's script and the
// robot, scene and motion inlined, so that it opens from the file with no
// server.

#include <string>
#include <vector>

#include "engine/common/status.h"
#include "trajopt/v1/trajopt.pb.h"

namespace trajopt::client {

// What the plan was made from, as `trajopt plan` names it.
struct PlanFiles {
  std::string urdf;
  std::string srdf;
  std::string scene;  // MoveIt PlanningScene YAML
  std::vector<std::string> package_paths;
};

// Loads the robot and the scene from `files` (their loaders' errors) and
// writes the page of `result` to `path` (FILE_NOT_WRITABLE). The robot is
// drawn with its collision geometry, the joints the trajectory does not name
// at the model's default configuration.
Status WritePlanHtml(const std::string& path, const PlanFiles& files, const v1::PlanResult& result);

}  // namespace trajopt::client
