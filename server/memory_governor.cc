#include "server/memory_governor.h"

#include <fmt/format.h>
#include <unistd.h>

#include <algorithm>
#include <fstream>
#include <string>

#include "server/status_mapping.h"

namespace trajopt::server {
namespace {

// The model (server/README.md, "Memory governor"), calibrated on Release
// servers against the peak RSS growth of one plan.
//
// What every plan holds: workspaces, the SCO problem's costs, results. A
// Panda plan in a Motion Bench Maker scene grew the server by 3.4 MiB.
constexpr int64_t kPlanBaseBytes = 4 << 20;
// Collision rows: the broadphase linearizes the pairs within the check
// distance, at most this many per link with geometry and per step.
constexpr int64_t kContactsPerLinkStep = 4;
// One coefficient of a constraint row: its value, its index and the
// Jacobian it was read from (999-, 499- and 299-joint chains at 20 steps:
// 1.76 GB, 0.58 GB and 0.25 GB).
constexpr int64_t kBytesPerRowCoefficient = 12;
// One term of the interior point's KKT assembly: a QP of 20.1M terms peaked
// at 302 MB (bench/README.md). Its count is capped by
// qp::QpSettings::max_kkt_terms.
constexpr int64_t kBytesPerKktTerm = 15;
// Building an inline scene's collision worlds, beyond its request bytes: a
// 200,000-triangle mesh grew the server by 47 MiB.
constexpr int64_t kBytesPerSceneTriangle = 250;
constexpr int64_t kBytesPerSceneObject = 2'500;

int64_t InlineSceneBytes(const v1::Scene& scene) {
  int64_t bytes = static_cast<int64_t>(scene.ByteSizeLong());
  for (const v1::SceneObject& object : scene.objects()) {
    bytes += kBytesPerSceneObject +
             kBytesPerSceneTriangle * (object.triangle_mesh().triangle_vertex_indices_size() / 3 +
                                       object.convex_mesh().vertices_m_size() / 3);
  }
  return bytes;
}

}  // namespace

int64_t EstimatePlanBytes(const kinematics::RobotModel& model,
                          const planning::PlanRequest& request, int64_t obstacles,
                          const v1::Scene* inline_scene) {
  const int64_t joints = request.start.size();
  const int64_t steps = request.num_steps;
  const planning::CollisionOptions& collision = request.collision;
  int64_t links = 0;
  for (const kinematics::Link& link : model.links()) links += link.collision.empty() ? 0 : 1;
  // Rows and their coefficients: the collision rows (a swept one reads the
  // Jacobians of two steps) and one row per path constraint and step.
  int64_t contacts = 0;
  if (collision.enabled) {
    const int64_t partners = (collision.self_collision ? links - 1 : 0) + obstacles;
    contacts = steps * links * std::clamp<int64_t>(partners, 0, kContactsPerLinkStep);
  }
  const int64_t collision_width = (collision.continuous ? 2 : 1) * joints;
  const int64_t path_rows = steps * static_cast<int64_t>(request.orientation_constraints.size() +
                                                         request.cartesian_velocity_limits.size());
  const int64_t coefficients = contacts * collision_width + path_rows * joints;
  const int64_t kkt_terms =
      std::min(contacts * (collision_width * (collision_width + 1) / 2) +
                   path_rows * (joints * (joints + 1) / 2),
               request.sco.qp.max_kkt_terms);
  // The inits of a multi-init plan run one after another unless it has threads.
  const int64_t solve = kBytesPerRowCoefficient * coefficients + kBytesPerKktTerm * kkt_terms;
  return kPlanBaseBytes + std::max(1, request.threads) * solve +
         (inline_scene != nullptr ? InlineSceneBytes(*inline_scene) : 0);
}

int64_t DefaultMemoryBudgetBytes() {
  int64_t memory = static_cast<int64_t>(sysconf(_SC_PHYS_PAGES)) * sysconf(_SC_PAGESIZE);
  std::ifstream cgroup("/sys/fs/cgroup/memory.max");
  std::string limit;
  if (cgroup >> limit && limit != "max") {
    try {
      memory = std::min<int64_t>(memory, std::stoll(limit));
    } catch (const std::exception&) {
      // Unreadable: the machine's memory.
    }
  }
  return memory / 2;
}

MemoryGovernor::Slot::~Slot() {
  if (governor_ == nullptr) return;
  std::lock_guard lock(governor_->mu_);
  governor_->admitted_ -= bytes_;
  --governor_->plans_;
}

StatusOr<MemoryGovernor::Slot> MemoryGovernor::Admit(int64_t bytes,
                                                     std::chrono::milliseconds retry_delay) {
  constexpr double kMiB = 1 << 20;
  std::lock_guard lock(mu_);
  if (bytes > budget_) {
    return WithReason(
        absl::ResourceExhaustedError(fmt::format(
            "this plan is estimated to need {:.0f} MiB at its peak, more than the server's "
            "memory budget of {:.0f} MiB (--memory-budget-mb): plan fewer steps or joints, "
            "or in fewer collision links",
            bytes / kMiB, budget_ / kMiB)),
        "MEMORY_BUDGET_EXCEEDED");
  }
  if (admitted_ + bytes > budget_) {
    return ResourceExhausted(
        "MEMORY_BUDGET_EXCEEDED",
        fmt::format("this plan is estimated to need {:.0f} MiB at its peak, and the {} plans "
                    "admitted hold {:.0f} MiB of the server's memory budget of {:.0f} MiB "
                    "(--memory-budget-mb): retry later",
                    bytes / kMiB, plans_, admitted_ / kMiB, budget_ / kMiB),
        retry_delay);
  }
  admitted_ += bytes;
  ++plans_;
  return Slot(this, bytes);
}

int64_t MemoryGovernor::admitted() const {
  std::lock_guard lock(mu_);
  return admitted_;
}

}  // namespace trajopt::server
