// RobotSourceFromFiles: files on disk to a RobotSource, with mesh URIs
// confined to the model root.

#include <filesystem>
#include <fstream>
#include <sstream>
#include <system_error>

#include <fmt/format.h>
#include <fmt/ranges.h>

#include "engine/kinematics/robot_model.h"

namespace trajopt::kinematics {
namespace {

namespace fs = std::filesystem;

StatusOr<std::string> ReadFile(const fs::path& path, std::string_view what) {
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    return NotFound("FILE_NOT_FOUND",
                    fmt::format("{} '{}': cannot open the file", what, path.string()));
  }
  std::ostringstream bytes;
  bytes << in.rdbuf();
  return bytes.str();
}

// True when `path` (absolute, normalised) is `root` or below it.
bool IsInside(const fs::path& path, const fs::path& root) {
  auto p = path.begin();
  for (auto r = root.begin(); r != root.end(); ++r, ++p) {
    if (r->empty()) continue;  // a trailing separator
    if (p == path.end() || *p != *r) return false;
  }
  return true;
}

// Candidate files for `uri`, most specific first.
std::vector<fs::path> Candidates(std::string_view uri, const fs::path& root,
                                 const fs::path& urdf_dir) {
  constexpr std::string_view kPackage = "package://";
  constexpr std::string_view kFile = "file://";
  if (uri.starts_with(kPackage)) {
    const std::string_view rest = uri.substr(kPackage.size());
    const auto slash = rest.find('/');
    if (slash == std::string_view::npos) return {root / fs::path(rest)};
    return {root / fs::path(rest), root / fs::path(rest.substr(slash + 1))};
  }
  std::string_view path = uri.starts_with(kFile) ? uri.substr(kFile.size()) : uri;
  const fs::path p(path);
  return {p.is_absolute() ? p : urdf_dir / p};
}

StatusOr<std::string> ReadMesh(std::string_view uri, const fs::path& root,
                               const fs::path& urdf_dir) {
  std::vector<std::string> tried;
  for (const fs::path& candidate : Candidates(uri, root, urdf_dir)) {
    const fs::path lexical = candidate.lexically_normal();
    if (!IsInside(lexical, root)) {
      return InvalidArgument("MESH_OUTSIDE_ROOT",
                             fmt::format("mesh '{}' resolves to '{}', outside the model root '{}'",
                                         uri, lexical.string(), root.string()));
    }
    std::error_code ec;
    const fs::path real = fs::canonical(candidate, ec);
    if (ec) {
      tried.push_back(lexical.string());
      continue;
    }
    if (!IsInside(real, root)) {
      return InvalidArgument(
          "MESH_OUTSIDE_ROOT",
          fmt::format("mesh '{}' resolves (through a symlink) to '{}', outside the model root '{}'",
                      uri, real.string(), root.string()));
    }
    if (!fs::is_regular_file(real, ec)) {
      tried.push_back(lexical.string());
      continue;
    }
    auto bytes = ReadFile(real, "mesh");
    if (bytes.ok()) return bytes;
    tried.push_back(lexical.string());
  }
  return NotFound("MESH_NOT_FOUND",
                  fmt::format("mesh '{}' not found (tried '{}')", uri, fmt::join(tried, "', '")));
}

}  // namespace

StatusOr<RobotSource> RobotSourceFromFiles(const std::string& urdf_path,
                                           const std::string& srdf_path,
                                           const std::string& model_root) {
  RobotSource source;
  source.name = urdf_path;
  source.srdf_name = srdf_path;
  TRAJOPT_ASSIGN_OR_RETURN(source.urdf_xml, ReadFile(urdf_path, "URDF"));
  if (!srdf_path.empty()) {
    TRAJOPT_ASSIGN_OR_RETURN(source.srdf_xml, ReadFile(srdf_path, "SRDF"));
  }
  std::error_code ec;
  const fs::path urdf_dir = fs::canonical(fs::absolute(urdf_path).parent_path(), ec);
  const fs::path root = model_root.empty() ? urdf_dir : fs::canonical(model_root, ec);
  if (ec) {
    return NotFound("FILE_NOT_FOUND", fmt::format("model root '{}' of '{}': {}", model_root,
                                                  urdf_path, ec.message()));
  }
  if (!IsInside(urdf_dir, root)) {
    return InvalidArgument(
        "URDF_OUTSIDE_ROOT",
        fmt::format("URDF '{}' is outside its model root '{}'", urdf_path, root.string()));
  }
  source.read_mesh = [root, urdf_dir](std::string_view uri) {
    return ReadMesh(uri, root, urdf_dir);
  };
  return source;
}

}  // namespace trajopt::kinematics
