#include "tests/support/shared_data.h"

#include <cstdlib>
#include <filesystem>

namespace trajopt::testing {

std::string SourceDir() { return TRAJOPT_SOURCE_DIR; }

std::optional<std::string> SharedDir() {
  std::filesystem::path dir;
  if (const char* env = std::getenv("TRAJOPT_SHARED_DIR"); env != nullptr && *env != '\0') {
    dir = env;
  } else {
    dir = std::filesystem::path(TRAJOPT_SOURCE_DIR) / ".." / "shared";
  }
  std::error_code ec;
  if (!std::filesystem::is_directory(dir, ec)) return std::nullopt;
  return std::filesystem::canonical(dir, ec).string();
}

}  // namespace trajopt::testing
