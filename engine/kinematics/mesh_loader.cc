#include "engine/kinematics/mesh_loader.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <map>
#include <memory>
#include <utility>

#include <assimp/postprocess.h>
#include <assimp/scene.h>
#include <fmt/format.h>
#include <assimp/IOStream.hpp>
#include <assimp/IOSystem.hpp>
#include <assimp/Importer.hpp>

#include "engine/common/convex_hull.h"

namespace trajopt::kinematics {
namespace {

std::string ExtensionOf(std::string_view uri) {
  const auto dot = uri.rfind('.');
  const auto slash = uri.rfind('/');
  if (dot == std::string_view::npos || (slash != std::string_view::npos && dot < slash)) {
    return "";
  }
  std::string ext(uri.substr(dot + 1));
  std::transform(ext.begin(), ext.end(), ext.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return ext;
}

// The file system assimp sees: nothing. ReadFileFromMemory serves the given
// bytes under a magic name and hands every other name to the importer's IO
// system, which by default opens files of this process: a glTF buffer
// "/etc/shadow", an OBJ mtllib, a COLLADA image. Here each such open fails
// alike, whether or not the file exists, so nothing outside the bytes is read
// and nothing tells which files exist.
class NoFilesIOSystem final : public Assimp::IOSystem {
 public:
  bool Exists(const char*) const override { return false; }
  char getOsSeparator() const override { return '/'; }
  Assimp::IOStream* Open(const char*, const char*) override { return nullptr; }
  void Close(Assimp::IOStream* stream) override { delete stream; }
  bool CreateDirectory(const std::string&) override { return false; }
  bool ChangeDirectory(const std::string&) override { return false; }
  bool DeleteFile(const std::string&) override { return false; }
};

// Merges the meshes below `node` into `out`, each vertex moved by the
// accumulated node transform and scaled; welds vertices at equal positions so
// that edges can be counted (STL repeats every vertex per face).
class MeshMerger {
 public:
  MeshMerger(const aiScene& scene, const Eigen::Vector3d& scale) : scene_(scene), scale_(scale) {}

  void Add(const aiNode& node, const aiMatrix4x4& X_WN) {
    for (unsigned m = 0; m < node.mNumMeshes; ++m) {
      const aiMesh& mesh = *scene_.mMeshes[node.mMeshes[m]];
      std::vector<int> index(mesh.mNumVertices);
      for (unsigned v = 0; v < mesh.mNumVertices; ++v) {
        const aiVector3D p = X_WN * mesh.mVertices[v];
        index[v] = Weld(Eigen::Vector3d(p.x * scale_.x(), p.y * scale_.y(), p.z * scale_.z()));
      }
      for (unsigned f = 0; f < mesh.mNumFaces; ++f) {
        const aiFace& face = mesh.mFaces[f];
        if (face.mNumIndices != 3) continue;  // points and lines carry no surface
        const std::array<int, 3> t = {index[face.mIndices[0]], index[face.mIndices[1]],
                                      index[face.mIndices[2]]};
        if (t[0] == t[1] || t[1] == t[2] || t[0] == t[2]) continue;  // zero-area sliver
        mesh_.triangles.push_back(t);
      }
    }
    for (unsigned c = 0; c < node.mNumChildren; ++c) {
      Add(*node.mChildren[c], X_WN * node.mChildren[c]->mTransformation);
    }
  }

  TriangleMesh& mesh() { return mesh_; }

 private:
  int Weld(const Eigen::Vector3d& p) {
    const std::array<double, 3> key = {p.x(), p.y(), p.z()};
    auto [it, inserted] = welded_.try_emplace(key, static_cast<int>(mesh_.vertices.size()));
    if (inserted) mesh_.vertices.push_back(p);
    return it->second;
  }

  const aiScene& scene_;
  Eigen::Vector3d scale_;
  TriangleMesh mesh_;
  std::map<std::array<double, 3>, int> welded_;
};

}  // namespace

StatusOr<TriangleMesh> ParseMeshFile(std::string_view bytes, std::string_view uri,
                                     const Eigen::Vector3d& scale) {
  const std::string hint = ExtensionOf(uri);
  Assimp::Importer importer;
  importer.SetIOHandler(new NoFilesIOSystem());  // the importer owns it
  const aiScene* scene = nullptr;
  try {
    scene = importer.ReadFileFromMemory(
        bytes.data(), bytes.size(), aiProcess_Triangulate | aiProcess_SortByPType, hint.c_str());
  } catch (const std::exception& e) {
    return InvalidArgument("MESH_PARSE_ERROR",
                           fmt::format("{}: cannot read the mesh: {}", uri, e.what()));
  }
  if (scene == nullptr || scene->mRootNode == nullptr) {
    return InvalidArgument("MESH_PARSE_ERROR", fmt::format("{}: cannot read the mesh: {}", uri,
                                                           importer.GetErrorString()));
  }
  MeshMerger merger(*scene, scale);
  merger.Add(*scene->mRootNode, aiMatrix4x4());
  return std::move(merger.mesh());
}

StatusOr<Mesh> LoadMesh(std::string_view bytes, std::string_view uri, const Eigen::Vector3d& scale,
                        int max_hull_vertices, const MeshParser& parse) {
  for (int i = 0; i < 3; ++i) {
    if (!std::isfinite(scale(i)) || scale(i) <= 0) {
      return InvalidArgument("INVALID_SCALE",
                             fmt::format("{}: mesh scale ({}, {}, {}) must be positive and finite",
                                         uri, scale.x(), scale.y(), scale.z()));
    }
  }
  TRAJOPT_ASSIGN_OR_RETURN(TriangleMesh triangles, parse(bytes, uri, scale));
  for (const auto& v : triangles.vertices) TRAJOPT_RETURN_IF_ERROR(ValidatePoint(v, uri));
  if (triangles.triangles.empty()) {
    return InvalidArgument("EMPTY_MESH", fmt::format("{}: mesh has no triangles", uri));
  }
  // Only vertices used by a triangle count for the hull.
  std::vector<bool> used(triangles.vertices.size(), false);
  for (const auto& t : triangles.triangles) used[t[0]] = used[t[1]] = used[t[2]] = true;
  std::vector<Eigen::Vector3d> points;
  for (size_t i = 0; i < used.size(); ++i) {
    if (used[i]) points.push_back(triangles.vertices[i]);
  }
  TRAJOPT_ASSIGN_OR_RETURN(ConvexHull hull, ComputeConvexHull(points, max_hull_vertices, uri));
  Mesh mesh;
  mesh.triangles = std::make_shared<TriangleMesh>(std::move(triangles));
  mesh.hull = std::make_shared<ConvexHull>(std::move(hull));
  mesh.source = std::string(uri);
  return mesh;
}

}  // namespace trajopt::kinematics
