#pragma once
// What the problem generators (make_cells.cc, make_pr2_problems.cc) share:
// numbers drawn the same on every compiler, numbers written as they read
// back, and files written or failed loudly.

#include <cstdint>
#include <filesystem>
#include <fstream>
#include <random>
#include <string>

#include <fmt/format.h>

#include "engine/common/status.h"

namespace trajopt::bench {

// Uniform numbers from mt19937_64's raw output: the standard fixes the
// engine bit for bit but leaves the distributions to each library, and the
// problems must not change with the compiler. Seeded by the run's seed and
// two indices (a family or layout, a problem or cell).
class Rng {
 public:
  Rng(uint64_t seed, int family, int problem) {
    std::seed_seq seq{static_cast<uint32_t>(seed), static_cast<uint32_t>(seed >> 32),
                      static_cast<uint32_t>(family), static_cast<uint32_t>(problem)};
    engine_.seed(seq);
  }
  double Uniform(double lo, double hi) {
    return lo + (hi - lo) * static_cast<double>(engine_() >> 11) * 0x1.0p-53;
  }
  // In [lo, hi]; the modulo bias is below 1e-18 for these ranges.
  int Int(int lo, int hi) {
    return lo + static_cast<int>(engine_() % static_cast<uint64_t>(hi - lo + 1));
  }
  bool Chance(double p) { return Uniform(0, 1) < p; }

 private:
  std::mt19937_64 engine_;
};

// The shortest text that reads back as x, with a decimal point as in the
// MotionBenchMaker files ("0.0", not "0").
inline std::string Number(double x) {
  std::string text = fmt::format("{}", x);
  if (text.find_first_of(".en") == std::string::npos) text += ".0";
  return text;
}

inline Status WriteFile(const std::filesystem::path& path, const std::string& text) {
  std::ofstream out(path);
  out << text;
  out.close();
  if (!out) return absl::InternalError(fmt::format("cannot write {}", path.string()));
  return absl::OkStatus();
}

}  // namespace trajopt::bench
