#include "server/needle_service.h"

#include <fmt/format.h>
#include <google/protobuf/util/time_util.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <map>
#include <mutex>
#include <optional>
#include <random>

#include "server/call_support.h"
#include "server/convert.h"
#include "server/logging.h"
#include "server/needle_convert.h"
#include "server/status_mapping.h"

namespace trajopt::server {
namespace {

using Clock = std::chrono::steady_clock;
using google::protobuf::util::TimeUtil;

// The collision worlds of a built-in scene, built by the first plan in it
// (seconds under ASan) and shared by every later one.
StatusOr<needle::NeedleScene> PreparedBuiltin(v1::BuiltinNeedleScene name,
                                              const collision::Scene& scene) {
  static std::mutex mu;
  static auto* prepared = new std::map<v1::BuiltinNeedleScene, needle::NeedleScene>();
  std::lock_guard lock(mu);
  auto it = prepared->find(name);
  if (it == prepared->end()) {
    TRAJOPT_ASSIGN_OR_RETURN(needle::NeedleScene built, needle::PrepareScene(scene));
    it = prepared->emplace(name, std::move(built)).first;
  }
  return it->second;
}

Status AboveLimit(const std::string& field, int value, int limit) {
  return InvalidField(field, "ABOVE_SERVER_LIMIT",
                      fmt::format("{} = {}; this server takes at most {}", field, value, limit));
}

// One PlanNeedles call from admission to its answer.
class NeedleReactor final
    : public PoolCallReactor<v1::PlanNeedlesRequest, v1::PlanNeedlesResponse> {
 public:
  NeedleReactor(const ServiceContext& context, const v1::PlanNeedlesRequest* request,
                v1::PlanNeedlesResponse* response)
      : PoolCallReactor(context, "PlanNeedles", request, response) {}

 private:
  // On the gRPC thread: what can be checked without building a scene.
  Status Prepare() override {
    switch (wire_->obstacles_case()) {
      case v1::PlanNeedlesRequest::kScene: {
        TRAJOPT_ASSIGN_OR_RETURN(stored_, context_.scenes->Get(tenant_, wire_->scene().scene_id(),
                                                               wire_->scene().version(), "scene."));
        break;
      }
      case v1::PlanNeedlesRequest::kInlineScene:
        TRAJOPT_RETURN_IF_ERROR(context_.scenes->CheckInline(wire_->inline_scene()));
        break;
      case v1::PlanNeedlesRequest::kBuiltinScene: {
        TRAJOPT_ASSIGN_OR_RETURN(BuiltinNeedleObstacles builtin,
                                 BuiltinNeedleSceneOf(wire_->builtin_scene()));
        builtin_.emplace(std::move(builtin));
        break;
      }
      case v1::PlanNeedlesRequest::OBSTACLES_NOT_SET:
        break;  // no obstacles
    }
    if (wire_->targets_size() > kMaxNeedleTargets) {
      return AboveLimit("targets", wire_->targets_size(), kMaxNeedleTargets);
    }
    TRAJOPT_ASSIGN_OR_RETURN(problem_, FromProto(*wire_, builtin_ ? &builtin_->entry : nullptr));
    if (problem_.options.max_attempts > kMaxNeedleAttempts) {
      return AboveLimit("options.max_attempts", problem_.options.max_attempts, kMaxNeedleAttempts);
    }
    return absl::OkStatus();
  }

  // On a worker: the plan within the call's deadline and --max-plan-time-s.
  void Run() override {
    const auto dequeued = Clock::now();
    context_.metrics->ObserveQueueWait(std::chrono::duration<double>(dequeued - received_).count());
    if (cancelled_) return Complete(StoppedStatus(deadline_));
    // The engine takes no stop callback: the budget is shared out over the
    // optimizations it may run (attempts, times curves when sequential), so
    // that the plan ends, with its best result, before the deadline.
    std::chrono::milliseconds budget = context_.plan_limits.max_time;
    if (deadline_ != std::chrono::system_clock::time_point::max()) {
      const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(
          deadline_ - std::chrono::system_clock::now());
      const auto margin = AnswerMargin(left);
      if (left <= margin) return Complete(DeadlineExceeded());
      budget = std::min(budget, left - margin);
    }
    needle::NeedleOptions& options = problem_.options;
    const int optimizations =
        options.max_attempts * (problem_.sequential ? static_cast<int>(problem_.curves.size()) : 1);
    options.sco.time_limit =
        std::max(std::chrono::milliseconds(1),
                 std::min(options.sco.time_limit, budget / std::max(optimizations, 1)));

    auto scene = Obstacles();
    if (!scene.ok()) return Complete(scene.status());
    const auto planned = Clock::now();
    auto plan = PlanNeedles(*scene, problem_);
    if (!plan.ok()) return Complete(plan.status());
    if (cancelled_ || DeadlinePassed(deadline_)) return Complete(StoppedStatus(deadline_));
    response_->set_request_id(request_id_);
    ToProto(*plan, response_);
    v1::NeedleTimings* timings = response_->mutable_timings();
    *timings->mutable_queue_time() = TimeUtil::NanosecondsToDuration(
        std::chrono::duration_cast<std::chrono::nanoseconds>(dequeued - received_).count());
    *timings->mutable_prepare_time() = TimeUtil::NanosecondsToDuration(
        std::chrono::duration_cast<std::chrono::nanoseconds>(planned - dequeued).count());
    *timings->mutable_plan_time() = TimeUtil::NanosecondsToDuration(
        std::chrono::duration_cast<std::chrono::nanoseconds>(Clock::now() - planned).count());
    Complete(absl::OkStatus());
  }

  // On a worker: the collision worlds of the obstacles. A stored scene's
  // were built when it was stored, a built-in one's by its first plan; the
  // planner reads only those.
  StatusOr<needle::NeedleScene> Obstacles() const {
    if (stored_ != nullptr) {
      needle::NeedleScene scene;
      scene.world =
          std::shared_ptr<const collision::CollisionWorld>(stored_->world, &stored_->world->world);
      scene.validator = stored_->world->validator;
      return scene;
    }
    if (builtin_) return PreparedBuiltin(wire_->builtin_scene(), builtin_->scene);
    collision::Scene scene;
    if (wire_->has_inline_scene()) {
      TRAJOPT_ASSIGN_OR_RETURN(
          scene, context_.scenes->ToWorld(tenant_, wire_->inline_scene().frame(),
                                          wire_->inline_scene().objects(), "inline_scene."));
    }
    return needle::PrepareScene(std::move(scene));
  }

  void Describe(bool answered, RequestLog* entry) const override {
    if (!answered) return;
    entry->termination = v1::Termination_Name(response_->termination());
    entry->iterations = response_->iteration_count();
  }

  std::shared_ptr<const StoredScene> stored_;
  std::optional<BuiltinNeedleObstacles> builtin_;
  NeedleProblem problem_;
};

}  // namespace

grpc::ServerUnaryReactor* NeedlePlannerServiceImpl::PlanNeedles(
    grpc::CallbackServerContext* ctx, const v1::PlanNeedlesRequest* request,
    v1::PlanNeedlesResponse* response) {
  auto* reactor = new NeedleReactor(context_, request, response);
  reactor->Start(ctx);
  return reactor;
}

}  // namespace trajopt::server
