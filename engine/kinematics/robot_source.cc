// RobotSourceFromFiles: files on disk to a RobotSource, with mesh URIs
// resolved as ROS resolves them and confined to the folder they resolve in.

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <optional>
#include <sstream>
#include <system_error>

#include <fmt/format.h>
#include <fmt/ranges.h>
#include <tinyxml2.h>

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

// The <name> of the package.xml in `dir`, or "" when there is none.
std::string PackageName(const fs::path& dir) {
  std::error_code ec;
  if (!fs::is_regular_file(dir / "package.xml", ec)) return "";
  tinyxml2::XMLDocument doc;
  if (doc.LoadFile((dir / "package.xml").c_str()) != tinyxml2::XML_SUCCESS) return "";
  const tinyxml2::XMLElement* package = doc.FirstChildElement("package");
  const tinyxml2::XMLElement* name = package ? package->FirstChildElement("name") : nullptr;
  const char* text = name ? name->GetText() : nullptr;
  return text ? std::string(text) : "";
}

// How deep below a --package-path folder packages are looked for, as ROS
// crawls ROS_PACKAGE_PATH (without descending into a package).
constexpr int kMaxPackageDepth = 4;

std::optional<fs::path> FindPackageBelow(const fs::path& dir, std::string_view name, int depth) {
  const std::string found = PackageName(dir);
  if (!found.empty()) return found == name ? std::optional(dir) : std::nullopt;
  if (depth == 0) return std::nullopt;
  std::error_code ec;
  std::vector<fs::path> children;
  for (const auto& entry : fs::directory_iterator(dir, ec)) {
    if (entry.is_directory(ec) && !entry.is_symlink(ec)) children.push_back(entry.path());
  }
  std::sort(children.begin(), children.end());  // the same answer on every file system
  for (const fs::path& child : children) {
    if (auto hit = FindPackageBelow(child, name, depth - 1)) return hit;
  }
  return std::nullopt;
}

// The folder of ROS package `name`, as roslib finds it: the URDF's folder or
// one of its parents, else below a package path.
std::optional<fs::path> FindPackage(std::string_view name, const fs::path& urdf_dir,
                                    const std::vector<fs::path>& package_paths) {
  for (fs::path dir = urdf_dir;; dir = dir.parent_path()) {
    if (PackageName(dir) == name) return dir;
    if (dir == dir.parent_path()) break;
  }
  for (const fs::path& path : package_paths) {
    if (auto hit = FindPackageBelow(path, name, kMaxPackageDepth)) return hit;
  }
  return std::nullopt;
}

// A file `uri` may name, with the folder it must stay inside.
struct Candidate {
  fs::path path;
  fs::path root;
};

// Candidate files for `uri`, most specific first. `home` is the package the
// URDF belongs to (its nearest folder with a package.xml), else the URDF's
// folder: relative URIs stay inside it, and package://NAME/rest with no
// package NAME found (robots shipped without package.xml, like the shared
// Panda) is home/NAME/rest, then home/rest.
std::vector<Candidate> Candidates(std::string_view uri, const fs::path& urdf_dir,
                                  const fs::path& home,
                                  const std::vector<fs::path>& package_paths) {
  constexpr std::string_view kPackage = "package://";
  constexpr std::string_view kFile = "file://";
  if (uri.starts_with(kPackage)) {
    const std::string_view rest = uri.substr(kPackage.size());
    const auto slash = rest.find('/');
    if (slash == std::string_view::npos) return {{home / fs::path(rest), home}};
    const std::string_view name = rest.substr(0, slash);
    const fs::path inside(rest.substr(slash + 1));
    if (auto package = FindPackage(name, urdf_dir, package_paths)) {
      return {{*package / inside, *package}};
    }
    return {{home / fs::path(rest), home}, {home / inside, home}};
  }
  std::string_view path = uri.starts_with(kFile) ? uri.substr(kFile.size()) : uri;
  const fs::path p(path);
  return {{p.is_absolute() ? p : urdf_dir / p, home}};
}

StatusOr<std::string> ReadMesh(std::string_view uri, const fs::path& urdf_dir, const fs::path& home,
                               const std::vector<fs::path>& package_paths) {
  std::vector<std::string> tried;
  for (const auto& [candidate, root] : Candidates(uri, urdf_dir, home, package_paths)) {
    const fs::path lexical = candidate.lexically_normal();
    if (!IsInside(lexical, root)) {
      return InvalidArgument(
          "MESH_OUTSIDE_ROOT",
          fmt::format("mesh '{}' resolves to '{}', outside the folder '{}' it resolves in", uri,
                      lexical.string(), root.string()));
    }
    std::error_code ec;
    const fs::path real = fs::canonical(candidate, ec);
    if (ec) {
      tried.push_back(lexical.string());
      continue;
    }
    if (!IsInside(real, root)) {
      return InvalidArgument("MESH_OUTSIDE_ROOT",
                             fmt::format("mesh '{}' resolves (through a symlink) to '{}', outside "
                                         "the folder '{}' it resolves in",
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
                                           const std::vector<std::string>& package_paths) {
  RobotSource source;
  source.name = urdf_path;
  source.srdf_name = srdf_path;
  TRAJOPT_ASSIGN_OR_RETURN(source.urdf_xml, ReadFile(urdf_path, "URDF"));
  if (!srdf_path.empty()) {
    TRAJOPT_ASSIGN_OR_RETURN(source.srdf_xml, ReadFile(srdf_path, "SRDF"));
  }
  std::error_code ec;
  const fs::path urdf_dir = fs::canonical(fs::absolute(urdf_path).parent_path(), ec);
  std::vector<fs::path> paths;
  for (const std::string& path : package_paths) {
    paths.push_back(fs::canonical(path, ec));
    if (ec) {
      return NotFound("FILE_NOT_FOUND", fmt::format("package path '{}': {}", path, ec.message()));
    }
  }
  fs::path home = urdf_dir;
  for (fs::path dir = urdf_dir;; dir = dir.parent_path()) {
    if (!PackageName(dir).empty()) {
      home = dir;
      break;
    }
    if (dir == dir.parent_path()) break;
  }
  source.read_mesh = [urdf_dir, home, paths](std::string_view uri) {
    return ReadMesh(uri, urdf_dir, home, paths);
  };
  return source;
}

}  // namespace trajopt::kinematics
