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
#include <assimp/BaseImporter.h>
#include <assimp/Importer.hpp>
#include <assimp/importerdesc.h>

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

  // Fails on indices past what the file holds: assimp passes a face's
  // indices and a node's mesh numbers through as the file states them.
  Status Add(const aiNode& node, const aiMatrix4x4& X_WN, std::string_view uri) {
    for (unsigned m = 0; m < node.mNumMeshes; ++m) {
      if (node.mMeshes[m] >= scene_.mNumMeshes) {
        return InvalidArgument("MESH_PARSE_ERROR",
                               fmt::format("{}: a node names mesh {} of {}", uri,
                                           node.mMeshes[m], scene_.mNumMeshes));
      }
      const aiMesh& mesh = *scene_.mMeshes[node.mMeshes[m]];
      std::vector<int> index(mesh.mNumVertices);
      for (unsigned v = 0; v < mesh.mNumVertices; ++v) {
        const aiVector3D p = X_WN * mesh.mVertices[v];
        index[v] = Weld(Eigen::Vector3d(p.x * scale_.x(), p.y * scale_.y(), p.z * scale_.z()));
      }
      for (unsigned f = 0; f < mesh.mNumFaces; ++f) {
        const aiFace& face = mesh.mFaces[f];
        if (face.mNumIndices != 3) continue;  // points and lines carry no surface
        std::array<int, 3> t;
        for (int k = 0; k < 3; ++k) {
          if (face.mIndices[k] >= mesh.mNumVertices) {
            return InvalidArgument(
                "MESH_PARSE_ERROR",
                fmt::format("{}: face {} names vertex {} of {}", uri, f, face.mIndices[k],
                            mesh.mNumVertices));
          }
          t[k] = index[face.mIndices[k]];
        }
        if (t[0] == t[1] || t[1] == t[2] || t[0] == t[2]) continue;  // zero-area sliver
        mesh_.triangles.push_back(t);
      }
    }
    for (unsigned c = 0; c < node.mNumChildren; ++c) {
      TRAJOPT_RETURN_IF_ERROR(
          Add(*node.mChildren[c], X_WN * node.mChildren[c]->mTransformation, uri));
    }
    return absl::OkStatus();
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

// The formats robots ship meshes in. assimp's other importers are removed
// from each Importer: several choose a file by its first bytes whatever its
// name (a ".stl" that starts with "ply" would reach the PLY reader), and in
// assimp 5.2.5 the PLY reader loops forever and the OFF reader aborts on
// hostile input (found by fuzzing).
constexpr std::array<std::string_view, 5> kMeshFormats = {"stl", "obj", "dae", "gltf", "glb"};

bool ReadsAMeshFormat(const aiImporterDesc& desc) {
  std::string_view extensions = desc.mFileExtensions;  // "stl stla"
  while (!extensions.empty()) {
    const size_t space = extensions.find(' ');
    const std::string_view ext = extensions.substr(0, space);
    if (std::find(kMeshFormats.begin(), kMeshFormats.end(), ext) != kMeshFormats.end()) {
      return true;
    }
    extensions = space == std::string_view::npos ? "" : extensions.substr(space + 1);
  }
  return false;
}

void KeepOnlyMeshFormats(Assimp::Importer& importer) {
  std::vector<Assimp::BaseImporter*> others;
  for (size_t i = 0; i < importer.GetImporterCount(); ++i) {
    if (!ReadsAMeshFormat(*importer.GetImporterInfo(i))) others.push_back(importer.GetImporter(i));
  }
  for (Assimp::BaseImporter* other : others) {
    importer.UnregisterLoader(other);
    delete other;  // UnregisterLoader hands ownership back
  }
}

}  // namespace

StatusOr<TriangleMesh> ParseMeshFile(std::string_view bytes, std::string_view uri,
                                     const Eigen::Vector3d& scale) {
  const std::string hint = ExtensionOf(uri);
  if (std::find(kMeshFormats.begin(), kMeshFormats.end(), hint) == kMeshFormats.end()) {
    return InvalidArgument(
        "UNSUPPORTED_MESH_FORMAT",
        fmt::format("{}: mesh files must be STL, OBJ, COLLADA (.dae) or glTF (.gltf, .glb)", uri));
  }
  Assimp::Importer importer;
  KeepOnlyMeshFormats(importer);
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
  TRAJOPT_RETURN_IF_ERROR(merger.Add(*scene->mRootNode, aiMatrix4x4(), uri));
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
