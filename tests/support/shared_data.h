#pragma once
// Locates ../shared (the benchmark problems and robot models beside the
// checkout). It is not part of the product, so tests that need it skip.

#include <optional>
#include <string>

#include <filesystem>

#include <gtest/gtest.h>

namespace trajopt::testing {

// $TRAJOPT_SHARED_DIR, else <source dir>/../shared; nullopt when absent.
std::optional<std::string> SharedDir();

// The source tree's root (for the project's own demo robot and scene).
std::string SourceDir();

}  // namespace trajopt::testing

// Skips the current test with a message when ../shared/<relative> is missing;
// otherwise binds `var` to its absolute path.
#define TRAJOPT_REQUIRE_SHARED(var, relative)                                          \
  std::string var;                                                                     \
  do {                                                                                 \
    auto trajopt_dir_ = ::trajopt::testing::SharedDir();                               \
    if (!trajopt_dir_) GTEST_SKIP() << "../shared is absent (set TRAJOPT_SHARED_DIR)"; \
    var = *trajopt_dir_ + "/" + (relative);                                            \
    if (!std::filesystem::exists(var)) GTEST_SKIP() << var << " is missing";           \
  } while (false)
