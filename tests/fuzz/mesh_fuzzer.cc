// kinematics::LoadMesh with ParseMeshFile, in this process: assimp on the
// bytes, then the welding, manifold check and convex hull of a collision
// mesh. The first line is "EXT [MAX_HULL_VERTICES]": the URI's extension,
// which is assimp's format hint (empty: none, assimp guesses from the
// bytes), and the hull's vertex budget (0 or absent: all); the rest is the
// file. The service runs the same parser in its sandbox child
// (server/mesh_sandbox.h), whose memory and CPU limits and exit are what
// contain an input that makes assimp allocate, loop or abort: deploy/fuzz.sh
// reports those without failing, and fails on what reaches our own code.

#include <algorithm>
#include <charconv>
#include <cstddef>
#include <cstdint>
#include <string>

#include "engine/common/geometry.h"
#include "engine/kinematics/mesh_loader.h"
#include "tests/fuzz/fuzz_support.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace trajopt;
  const std::string_view input = fuzz::AsText(data, size);
  const size_t eol = input.find('\n');
  if (eol == std::string_view::npos) return 0;
  const std::string_view header = input.substr(0, eol);
  const std::string_view bytes = input.substr(eol + 1);
  const size_t space = header.find(' ');
  const std::string extension(header.substr(0, space));
  int max_hull_vertices = 0;
  if (space != std::string_view::npos) {
    const std::string_view number = header.substr(space + 1);
    std::from_chars(number.data(), number.data() + number.size(), max_hull_vertices);
    if (max_hull_vertices < 0 || max_hull_vertices > 64) return 0;
  }
  const std::string uri = extension.empty() ? "fuzz" : "fuzz." + extension;

  auto mesh = kinematics::LoadMesh(bytes, uri, Eigen::Vector3d::Ones(), max_hull_vertices);
  if (!fuzz::Accepted(mesh, "LoadMesh")) return 0;
  const Status valid = ValidateShape(*mesh, uri);
  if (!valid.ok()) fuzz::Fail("a loaded mesh fails ValidateShape", valid.ToString());
  // ComputeConvexHull keeps at least 4 vertices whatever the budget.
  if (max_hull_vertices > 0 &&
      mesh->hull->vertices.size() > static_cast<size_t>(std::max(max_hull_vertices, 4))) {
    fuzz::Fail("hull above its vertex budget", uri);
  }
  return 0;
}
