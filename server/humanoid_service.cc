#include "server/humanoid_service.h"

#include <fmt/format.h>
#include <google/protobuf/util/time_util.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <optional>

#include "server/call_support.h"
#include "server/convert.h"
#include "server/humanoid_convert.h"
#include "server/logging.h"
#include "server/memory_governor.h"
#include "server/status_mapping.h"

namespace trajopt::server {
namespace {

using Clock = std::chrono::steady_clock;
using google::protobuf::util::TimeUtil;

google::protobuf::Duration Elapsed(Clock::time_point from, Clock::time_point to) {
  return TimeUtil::NanosecondsToDuration(
      std::chrono::duration_cast<std::chrono::nanoseconds>(to - from).count());
}

// One PlanWalk call from admission to its answer.
class WalkReactor final : public PoolCallReactor<v1::PlanWalkRequest, v1::PlanWalkResponse> {
 public:
  WalkReactor(const ServiceContext& context, const v1::PlanWalkRequest* request,
              v1::PlanWalkResponse* response)
      : PoolCallReactor(context, "PlanWalk", request, response) {}

 private:
  // On the gRPC thread: the robot, the scene's source, the walk converted
  // and validated, and its memory admitted.
  Status Prepare() override {
    TRAJOPT_ASSIGN_OR_RETURN(robot_, context_.robots->Get(tenant_, wire_->robot_id(), "robot_id"));
    int64_t obstacles = 0;
    switch (wire_->scene_source_case()) {
      case v1::PlanWalkRequest::kScene: {
        TRAJOPT_ASSIGN_OR_RETURN(stored_, context_.scenes->Get(tenant_, wire_->scene().scene_id(),
                                                               wire_->scene().version(), "scene."));
        obstacles = stored_->scene.objects_size();
        break;
      }
      case v1::PlanWalkRequest::kInlineScene:
        TRAJOPT_RETURN_IF_ERROR(context_.scenes->CheckInline(wire_->inline_scene()));
        obstacles = wire_->inline_scene().objects_size();
        break;
      case v1::PlanWalkRequest::SCENE_SOURCE_NOT_SET:
        break;  // no obstacles
    }
    const kinematics::RobotModel& model = *robot_->geometry->model;
    TRAJOPT_ASSIGN_OR_RETURN(walk_, FromProto(*wire_, model, robot_->max_acceleration));
    TRAJOPT_RETURN_IF_ERROR(ValidateWalk(model, walk_, *wire_));
    // Past --max-plan-time-s the progress callback stops the walk (Run);
    // a phase may not ask for more on its own.
    TRAJOPT_RETURN_IF_ERROR(CheckPlanLimits(context_.plan_limits, walk_.plan.sco,
                                            [](const std::string& field) { return field; }));
    // The phases are planned one at a time: the peak is one phase's plan.
    if (context_.memory != nullptr) {
      TRAJOPT_ASSIGN_OR_RETURN(
          MemoryGovernor::Slot slot,
          context_.memory->Admit(
              EstimatePlanBytes(model, walk_.plan, obstacles,
                                wire_->has_inline_scene() ? &wire_->inline_scene() : nullptr),
              context_.metrics->RetryDelay()));
      memory_.emplace(std::move(slot));
    }
    return absl::OkStatus();
  }

  // On a worker: the walk within the call's deadline and --max-plan-time-s.
  void Run() override {
    const auto dequeued = Clock::now();
    context_.metrics->ObserveQueueWait(std::chrono::duration<double>(dequeued - received_).count());
    if (cancelled_) return Complete(StoppedStatus(deadline_));
    // The engine calls back every SCO iteration: a false stops the phase
    // (CANCELLED) and the walk after it, early enough to answer in time.
    Clock::time_point stop_at = dequeued + context_.plan_limits.max_time;
    if (deadline_ != std::chrono::system_clock::time_point::max()) {
      const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(
          deadline_ - std::chrono::system_clock::now());
      const auto margin = AnswerMargin(left);
      if (left <= margin) return Complete(DeadlineExceeded());
      stop_at = std::min(stop_at, Clock::now() + (left - margin));
    }
    bool out_of_time = false;
    const planning::ProgressCallback progress = [&](const sco::IterationSummary&) {
      if (cancelled_) return false;
      out_of_time = Clock::now() >= stop_at;
      return !out_of_time;
    };

    auto scene = Obstacles();
    if (!scene.ok()) return Complete(scene.status());
    auto walk = planning::PlanHumanoid(*robot_->geometry, **scene, walk_, progress);
    if (!walk.ok()) return Complete(walk.status());
    if (cancelled_ || DeadlinePassed(deadline_)) return Complete(StoppedStatus(deadline_));
    if (out_of_time && !walk->phases.empty()) {
      planning::HumanoidPhaseResult& last = walk->phases.back();
      last.termination = sco::Termination::kTimeLimit;
      last.message = "stopped at the call's deadline or --max-plan-time-s; " + last.message;
    }
    response_->set_request_id(request_id_);
    ToProto(*walk, response_);
    *response_->mutable_timings()->mutable_queue_time() = Elapsed(received_, dequeued);
    Complete(absl::OkStatus());
  }

  // On a worker: a stored scene's collision worlds were built when it was
  // stored; an inline scene's (or none's) are built here.
  StatusOr<std::shared_ptr<const planning::PreparedScene>> Obstacles() const {
    if (stored_ != nullptr) return stored_->world;
    collision::Scene scene;
    if (wire_->has_inline_scene()) {
      TRAJOPT_ASSIGN_OR_RETURN(
          scene, context_.scenes->ToWorld(tenant_, wire_->inline_scene().frame(),
                                          wire_->inline_scene().objects(), "inline_scene."));
    }
    return planning::PreparedScene::Build(scene);
  }

  void Describe(bool answered, RequestLog* entry) const override {
    entry->robot_id = wire_->robot_id();
    if (!answered || response_->phases_size() == 0) return;
    const v1::WalkPhaseResult& last = response_->phases(response_->phases_size() - 1);
    entry->termination = v1::Termination_Name(last.termination());
    entry->iterations = 0;
    for (const v1::WalkPhaseResult& phase : response_->phases()) {
      entry->iterations += phase.iteration_count();
    }
  }
  void Release() override { memory_.reset(); }

  std::optional<MemoryGovernor::Slot> memory_;
  std::shared_ptr<const RegisteredRobot> robot_;
  std::shared_ptr<const StoredScene> stored_;
  planning::HumanoidRequest walk_;
};

}  // namespace

grpc::ServerUnaryReactor* HumanoidPlannerServiceImpl::PlanWalk(grpc::CallbackServerContext* ctx,
                                                               const v1::PlanWalkRequest* request,
                                                               v1::PlanWalkResponse* response) {
  auto* reactor = new WalkReactor(context_, request, response);
  reactor->Start(ctx);
  return reactor;
}

}  // namespace trajopt::server
