#pragma once
// The memory governor (--memory-budget-mb). Before a plan is queued its peak
// memory is estimated from its request (EstimatePlanBytes), and the plan is
// admitted only while the estimates of every plan admitted and not yet
// answered, its own included, fit the server's budget; otherwise it is
// RESOURCE_EXHAUSTED / MEMORY_BUDGET_EXCEEDED naming the estimate and the
// budget. A plan gives its share back when it ends. The model and the peaks
// it was calibrated against are in server/README.md ("Memory governor").

#include <chrono>
#include <cstdint>
#include <mutex>

#include "engine/common/status.h"
#include "engine/kinematics/robot_model.h"
#include "engine/planning/planner.h"
#include "trajopt/v1/trajopt.pb.h"

namespace trajopt::server {

// The estimated peak, in bytes, of planning `request` for `model` among
// `obstacles` scene objects (a stored scene's, or an inline one's), plus
// the building of `inline_scene` when the plan carries one (else null).
int64_t EstimatePlanBytes(const kinematics::RobotModel& model,
                          const planning::PlanRequest& request, int64_t obstacles,
                          const v1::Scene* inline_scene);

// Half of the memory this process may use: the machine's, or its cgroup's
// memory.max when lower (a container's limit).
int64_t DefaultMemoryBudgetBytes();

class MemoryGovernor {
 public:
  explicit MemoryGovernor(int64_t budget_bytes) : budget_(budget_bytes) {}

  // One admitted plan's estimate, held until destroyed.
  class Slot {
   public:
    Slot(Slot&& other) noexcept : governor_(other.governor_), bytes_(other.bytes_) {
      other.governor_ = nullptr;
    }
    Slot& operator=(Slot&&) = delete;
    ~Slot();

   private:
    friend class MemoryGovernor;
    Slot(MemoryGovernor* governor, int64_t bytes) : governor_(governor), bytes_(bytes) {}

    MemoryGovernor* governor_;
    int64_t bytes_;
  };

  // A slot of `bytes`, or RESOURCE_EXHAUSTED MEMORY_BUDGET_EXCEEDED when
  // they and the plans admitted exceed the budget: with `retry_delay` when
  // the plan would fit once others end, without when it alone exceeds it.
  StatusOr<Slot> Admit(int64_t bytes, std::chrono::milliseconds retry_delay);

  int64_t budget() const { return budget_; }
  int64_t admitted() const;

 private:
  const int64_t budget_;
  mutable std::mutex mu_;
  int64_t admitted_ = 0;  // the estimates of the slots alive
  int plans_ = 0;         // and their number
};

}  // namespace trajopt::server
