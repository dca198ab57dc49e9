#pragma once
// Reading problem files from disk, shared by the importers and the tools.

#include <string>

#include "engine/common/status.h"

namespace trajopt::io {

// The whole content of the file at `path`; NotFound (reason FILE_NOT_FOUND)
// naming the path when it cannot be opened or read.
StatusOr<std::string> ReadTextFile(const std::string& path);

// The last component of `path` ("dir/scene0001.yaml" -> "scene0001.yaml"),
// which error messages use to name the file.
std::string FileName(const std::string& path);

}  // namespace trajopt::io
