// RobotModel::Load on a URDF, an SRDF and the meshes the URDF names, as
// RegisterRobot passes them (tests/fuzz/README.md has the input layout).
// Meshes are parsed in this process by ParseMeshFile, as the CLI does, but
// only as OBJ or STL: assimp's other formats are mesh_fuzzer's, and their
// hangs and aborts inside assimp would end this fuzzer's runs too. The
// first byte ('0' + n) picks the base joint (n % 3: none, planar, floating)
// and the hull budget (n / 3 % 4 * 8 vertices, 0: all).

#include <cstddef>
#include <cstdint>
#include <map>
#include <string>

#include <fmt/format.h>

#include "engine/kinematics/mesh_loader.h"
#include "engine/kinematics/robot_model.h"
#include "tests/fuzz/fuzz_support.h"

namespace trajopt::fuzz {
namespace {

constexpr std::string_view kSrdfMarker = "\n@@srdf\n";
constexpr std::string_view kMeshMarker = "\n@@mesh ";

StatusOr<TriangleMesh> ParseObjOrStl(std::string_view bytes, std::string_view uri,
                                     const Eigen::Vector3d& scale) {
  if (!uri.ends_with(".obj") && !uri.ends_with(".stl")) {
    return InvalidArgument("MESH_PARSE_ERROR", fmt::format("{}: not OBJ or STL", uri));
  }
  return kinematics::ParseMeshFile(bytes, uri, scale);
}

}  // namespace
}  // namespace trajopt::fuzz

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace trajopt;
  using namespace trajopt::fuzz;
  if (size < 1) return 0;
  const uint8_t flags = Digit(data[0]);
  const std::vector<std::string_view> parts = Split(AsText(data + 1, size - 1), kMeshMarker);
  const std::vector<std::string_view> robot = Split(parts[0], kSrdfMarker);
  std::map<std::string, std::string, std::less<>> meshes;
  for (size_t i = 1; i < parts.size(); ++i) {
    const size_t eol = parts[i].find('\n');
    if (eol == std::string_view::npos) continue;
    meshes.emplace(parts[i].substr(0, eol), parts[i].substr(eol + 1));
  }

  kinematics::RobotSource source;
  source.urdf_xml = robot[0];
  if (robot.size() > 1) source.srdf_xml = robot[1];
  source.name = "fuzz.urdf";
  source.read_mesh = [&meshes](std::string_view uri) -> StatusOr<std::string> {
    auto it = meshes.find(uri);
    if (it == meshes.end()) {
      return InvalidArgument("MESH_NOT_FOUND", fmt::format("{}: not in the input", uri));
    }
    return it->second;
  };
  kinematics::LoadOptions options;
  options.base = static_cast<kinematics::BaseJoint>(flags % 4);
  options.max_hull_vertices = (flags / 3) % 4 * 8;  // 0 (all), 8, 16, 24
  options.parse_mesh = ParseObjOrStl;

  auto model = kinematics::RobotModel::Load(source, options);
  if (Accepted(model, "RobotModel::Load")) CheckModel(*model);
  return 0;
}
