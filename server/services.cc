#include "server/services.h"

#include <fmt/format.h>

#include <deque>
#include <functional>
#include <mutex>
#include <optional>
#include <random>

#include "server/convert.h"
#include "server/logging.h"
#include "server/status_mapping.h"

namespace trajopt::server {
namespace {

using Clock = std::chrono::steady_clock;

std::string NewRequestId() {
  static std::atomic<uint64_t> counter{0};
  static const uint64_t prefix = std::random_device{}();
  return fmt::format("req-{:08x}-{:06d}", static_cast<uint32_t>(prefix), ++counter);
}

// The request's id, else the x-request-id metadata, else a new one. An id
// longer than collision::kMaxIdBytes is not used (Submit refuses a plan
// that names one), so that it does not reach the logs.
std::string RequestIdOf(const grpc::ServerContextBase& ctx, const std::string& from_request) {
  if (!from_request.empty() && from_request.size() <= collision::kMaxIdBytes) return from_request;
  const auto& metadata = ctx.client_metadata();
  auto it = metadata.find("x-request-id");
  if (from_request.empty() && it != metadata.end() && it->second.size() <= collision::kMaxIdBytes) {
    return std::string(it->second.data(), it->second.size());
  }
  return NewRequestId();
}

// The caller's tenant: "" on a server without --tokens, else the one its
// bearer token names (UNAUTHENTICATED otherwise).
Status Authenticate(const ServiceContext& context, const grpc::ServerContextBase& ctx,
                    std::string* tenant) {
  if (context.tokens == nullptr) return absl::OkStatus();
  TRAJOPT_ASSIGN_OR_RETURN(*tenant, context.tokens->Authenticate(ctx.client_metadata()));
  return absl::OkStatus();
}

// Logs and counts one finished call and converts its status.
grpc::Status Finish(const ServiceContext& context, const char* method,
                    const std::string& request_id, Clock::time_point start,
                    const std::string& tenant, const Status& status,
                    const std::string& robot_id = "") {
  RequestLog entry;
  entry.request_id = request_id;
  entry.method = method;
  entry.tenant = tenant;
  entry.robot_id = robot_id;
  entry.duration = Clock::now() - start;
  entry.code = CodeName(status.code());
  if (!status.ok()) entry.reason = ReasonOrDefault(status);
  LogRequest(entry);
  context.metrics->CountRequest(method, entry.code);
  return ToGrpcStatus(status);
}

Status CheckSize(const ServiceContext& context, const google::protobuf::Message& message) {
  const auto size = static_cast<int64_t>(message.ByteSizeLong());
  if (size <= context.max_message_bytes) return absl::OkStatus();
  return WithReason(
      absl::ResourceExhaustedError(fmt::format("request is {} bytes; the server accepts at most {} "
                                               "(--max-message-bytes)",
                                               size, context.max_message_bytes)),
      "MESSAGE_TOO_LARGE");
}

}  // namespace

// ------------------------------------------------------------------ robots

grpc::Status RobotServiceImpl::RegisterRobot(grpc::ServerContext* ctx,
                                             const v1::RegisterRobotRequest* request,
                                             v1::RegisterRobotResponse* response) {
  const auto start = Clock::now();
  const std::string id = RequestIdOf(*ctx, "");
  std::string tenant;
  Status status = Authenticate(context_, *ctx, &tenant);
  if (status.ok()) status = CheckSize(context_, *request);
  std::string robot_id;
  if (status.ok()) {
    status = context_.robots->CheckLimits(*request);
  }
  if (status.ok()) {
    kinematics::RobotSource source;
    source.urdf_xml = request->urdf();
    source.srdf_xml = request->srdf();
    source.name = "RegisterRobotRequest.urdf";
    source.srdf_name = "RegisterRobotRequest.srdf";
    source.read_mesh = [request](std::string_view uri) -> StatusOr<std::string> {
      auto it = request->meshes().find(std::string(uri));
      if (it == request->meshes().end()) {
        return WithField(InvalidArgument("MESH_NOT_IN_BUNDLE",
                                         fmt::format("meshes: '{}' is referenced by the URDF but "
                                                     "was not sent",
                                                     uri)),
                         "meshes");
      }
      return it->second;
    };
    auto registered = context_.robots->Register(tenant, source, request->base_joint_type(),
                                                request->allow_no_collision_geometry(),
                                                request->joint_limits_yaml());
    if (registered.ok()) {
      *response->mutable_robot() = registered->robot->info;
      response->set_already_registered(registered->already_registered);
      robot_id = registered->robot->info.robot_id();
    } else {
      // Loader errors name the URDF/SRDF/mesh at fault; point at the field.
      status = registered.status();
      const std::string reason = ReasonOf(status);
      if (reason.rfind("SRDF", 0) == 0) status = WithField(status, "srdf");
      if (reason.rfind("URDF", 0) == 0) status = WithField(status, "urdf");
      if (reason.rfind("MESH", 0) == 0 && reason != "MESH_NOT_IN_BUNDLE")
        status = WithField(status, "meshes");
    }
  }
  return Finish(context_, "RegisterRobot", id, start, tenant, status, robot_id);
}

grpc::Status RobotServiceImpl::GetRobot(grpc::ServerContext* ctx,
                                        const v1::GetRobotRequest* request, v1::Robot* response) {
  const auto start = Clock::now();
  std::string tenant;
  Status status = Authenticate(context_, *ctx, &tenant);
  if (status.ok()) {
    auto robot = context_.robots->Get(tenant, request->robot_id(), "robot_id");
    if (robot.ok()) *response = (*robot)->info;
    status = robot.status();
  }
  return Finish(context_, "GetRobot", RequestIdOf(*ctx, ""), start, tenant, status,
                request->robot_id());
}

grpc::Status RobotServiceImpl::ListRobots(grpc::ServerContext* ctx, const v1::ListRobotsRequest*,
                                          v1::ListRobotsResponse* response) {
  const auto start = Clock::now();
  std::string tenant;
  const Status status = Authenticate(context_, *ctx, &tenant);
  if (status.ok()) {
    for (const auto& robot : context_.robots->List(tenant)) *response->add_robots() = robot->info;
  }
  return Finish(context_, "ListRobots", RequestIdOf(*ctx, ""), start, tenant, status);
}

grpc::Status RobotServiceImpl::DeleteRobot(grpc::ServerContext* ctx,
                                           const v1::DeleteRobotRequest* request,
                                           v1::DeleteRobotResponse*) {
  const auto start = Clock::now();
  std::string tenant;
  Status status = Authenticate(context_, *ctx, &tenant);
  if (status.ok()) status = context_.robots->Delete(tenant, request->robot_id());
  return Finish(context_, "DeleteRobot", RequestIdOf(*ctx, ""), start, tenant, status,
                request->robot_id());
}

// ------------------------------------------------------------------ scenes

grpc::Status SceneServiceImpl::CreateScene(grpc::ServerContext* ctx,
                                           const v1::CreateSceneRequest* request,
                                           v1::Scene* response) {
  const auto start = Clock::now();
  std::string tenant;
  Status status = Authenticate(context_, *ctx, &tenant);
  if (status.ok()) status = CheckSize(context_, *request);
  if (status.ok()) {
    auto stored = context_.scenes->Create(tenant, request->scene());
    if (stored.ok()) *response = (*stored)->scene;
    status = stored.status();
  }
  return Finish(context_, "CreateScene", RequestIdOf(*ctx, ""), start, tenant, status,
                request->scene().frame().robot_id());
}

grpc::Status SceneServiceImpl::GetScene(grpc::ServerContext* ctx,
                                        const v1::GetSceneRequest* request, v1::Scene* response) {
  const auto start = Clock::now();
  std::string tenant;
  Status status = Authenticate(context_, *ctx, &tenant);
  if (status.ok()) {
    auto stored = context_.scenes->Get(tenant, request->scene_id(), 0, "");
    if (stored.ok()) *response = (*stored)->scene;
    status = stored.status();
  }
  return Finish(context_, "GetScene", RequestIdOf(*ctx, ""), start, tenant, status);
}

grpc::Status SceneServiceImpl::ListScenes(grpc::ServerContext* ctx, const v1::ListScenesRequest*,
                                          v1::ListScenesResponse* response) {
  const auto start = Clock::now();
  std::string tenant;
  const Status status = Authenticate(context_, *ctx, &tenant);
  if (status.ok()) {
    for (const auto& stored : context_.scenes->List(tenant)) {
      *response->add_scenes() = stored->scene;
    }
  }
  return Finish(context_, "ListScenes", RequestIdOf(*ctx, ""), start, tenant, status);
}

grpc::Status SceneServiceImpl::UpdateScene(grpc::ServerContext* ctx,
                                           const v1::UpdateSceneRequest* request,
                                           v1::Scene* response) {
  const auto start = Clock::now();
  std::string tenant;
  Status status = Authenticate(context_, *ctx, &tenant);
  if (status.ok()) status = CheckSize(context_, *request);
  if (status.ok()) {
    auto stored = context_.scenes->Update(tenant, *request);
    if (stored.ok()) *response = (*stored)->scene;
    status = stored.status();
  }
  return Finish(context_, "UpdateScene", RequestIdOf(*ctx, ""), start, tenant, status);
}

grpc::Status SceneServiceImpl::DeleteScene(grpc::ServerContext* ctx,
                                           const v1::DeleteSceneRequest* request,
                                           v1::DeleteSceneResponse*) {
  const auto start = Clock::now();
  std::string tenant;
  Status status = Authenticate(context_, *ctx, &tenant);
  if (status.ok() && !context_.scenes->Delete(tenant, request->scene_id())) {
    status = context_.scenes->Get(tenant, request->scene_id(), 0, "").status();
  }
  return Finish(context_, "DeleteScene", RequestIdOf(*ctx, ""), start, tenant, status);
}

// ---------------------------------------------------------------- planning

namespace {

// The server's checks of a converted plan: planning::ValidatePlanRequest and
// the --max-plan-* limits. `wire_field` names an engine field path as the
// request spells it.
Status CheckPlan(const ServiceContext& context, const kinematics::RobotModel& model,
                 const planning::PlanRequest& request,
                 const std::function<std::string(const std::string&)>& wire_field) {
  if (Status valid = planning::ValidatePlanRequest(model, request); !valid.ok()) {
    return WithField(valid, wire_field(FieldOf(valid)));
  }
  const PlanLimits& limits = context.plan_limits;
  const sco::ScoOptions& sco = request.sco;
  if (sco.time_limit > limits.max_time) {
    const std::string field = wire_field("sco.time_limit");
    return InvalidField(
        field, "ABOVE_SERVER_LIMIT",
        fmt::format("{} = {} s; this server plans for at most {} s (--max-plan-time-s)", field,
                    sco.time_limit.count() / 1e3, limits.max_time.count() / 1e3));
  }
  if (sco.max_iterations > limits.max_iterations) {
    const std::string field = wire_field("sco.max_iterations");
    return InvalidField(field, "ABOVE_SERVER_LIMIT",
                        fmt::format("{} = {}; this server runs at most {} (--max-plan-iterations)",
                                    field, sco.max_iterations, limits.max_iterations));
  }
  return absl::OkStatus();
}

Status DeadlineExceeded() {
  return WithReason(absl::DeadlineExceededError("the call's deadline passed before the plan "
                                                "finished"),
                    "DEADLINE_EXCEEDED");
}

Status ShuttingDown() {
  return WithReason(absl::UnavailableError("the server is shutting down"), "SHUTTING_DOWN");
}

// A plan through the worker pool, as Plan, PlanStream and PlanInCell run
// one: admission, the call's deadline as the solve's time limit,
// cancellation, logs and metrics. A subclass prepares and solves its
// request; its reactor delivers progress and the result. Complete() is the
// last thing done with a call: it finishes the RPC, after which gRPC may
// delete the reactor at any time.
class PlanCall {
 public:
  PlanCall(const ServiceContext& context, const char* method)
      : context_(context), method_(method) {}
  virtual ~PlanCall() = default;

  // Validates and queues the call, or completes it at once with the error.
  // `wire` is the request (it outlives the call).
  void Start(grpc::CallbackServerContext* ctx, const google::protobuf::Message& wire,
             const std::string& wire_request_id) {
    Status submitted = Submit(ctx, wire, wire_request_id);
    if (!submitted.ok()) Complete(submitted, nullptr);
  }

 protected:
  // On the gRPC thread, before the call is queued: checks and converts the
  // request, and sets robot_id_ for the log.
  virtual Status Prepare() = 0;
  // On a worker, before the deadline bounds the solve: what would block a
  // gRPC thread (PlanInCell's read of its cell, from etcd with --etcd).
  virtual Status Load() { return absl::OkStatus(); }
  // The prepared request, whose SCO time limit the deadline bounds.
  virtual planning::PlanRequest& engine_request() = 0;
  // On a worker: the plan.
  virtual StatusOr<planning::PlanResult> Solve(const planning::ProgressCallback& progress) = 0;
  // On a worker, once the plan goes back to the client, after every check
  // that could still make the call fail: PlanInCell commits it here, so
  // that no motion is committed for a call that then ends in an error.
  virtual Status Accept() { return absl::OkStatus(); }
  virtual void Progress(const sco::IterationSummary& summary) = 0;
  virtual void Complete(const Status& status, v1::PlanResult* result) = 0;

  // Logs and counts the call and returns its gRPC status.
  grpc::Status Record(const Status& status, const v1::PlanResult* result) {
    // Given back before the answer leaves, so that a client that sends its
    // next plan on seeing it finds its place free.
    tenant_plan_.reset();
    RequestLog entry;
    entry.request_id = request_id_;
    entry.method = method_;
    entry.tenant = tenant_;
    entry.robot_id = robot_id_;
    entry.duration = Clock::now() - received_;
    entry.code = CodeName(status.code());
    if (!status.ok()) entry.reason = ReasonOrDefault(status);
    if (result != nullptr) {
      entry.termination = v1::Termination_Name(result->termination());
      entry.iterations = result->iteration_count();
      context_.metrics->ObservePlan(entry.duration.count(), result->iteration_count(),
                                    result->narrowphase_call_count(), entry.termination);
    }
    LogRequest(entry);
    context_.metrics->CountRequest(method_, entry.code);
    return ToGrpcStatus(status);
  }

  const ServiceContext& context_;
  std::string request_id_;
  std::string tenant_;  // "" without --tokens
  std::string robot_id_;
  std::atomic<bool> cancelled_{false};

 private:
  Status Submit(grpc::CallbackServerContext* ctx, const google::protobuf::Message& wire,
                const std::string& wire_request_id) {
    received_ = Clock::now();
    request_id_ = RequestIdOf(*ctx, wire_request_id);
    deadline_ = ctx->deadline();
    TRAJOPT_RETURN_IF_ERROR(Authenticate(context_, *ctx, &tenant_));
    TRAJOPT_RETURN_IF_ERROR(CheckIdLength(wire_request_id, "request_id"));
    TRAJOPT_RETURN_IF_ERROR(CheckSize(context_, wire));
    TRAJOPT_RETURN_IF_ERROR(Prepare());
    if (context_.tenant_plans != nullptr) {
      TRAJOPT_ASSIGN_OR_RETURN(
          TenantPlanLimit::Slot slot,
          context_.tenant_plans->Acquire(tenant_, context_.metrics->RetryDelay()));
      tenant_plan_.emplace(std::move(slot));
    }
    switch (context_.pool->Submit([this](bool run) {
      if (run) return Run();
      Complete(ShuttingDown(), nullptr);
    })) {
      case WorkerPool::SubmitResult::kAccepted:
        return absl::OkStatus();
      case WorkerPool::SubmitResult::kQueueFull:
        return ResourceExhausted(
            "QUEUE_FULL",
            fmt::format("all {} workers are busy and {} requests are queued; retry later",
                        context_.pool->workers(), context_.pool->queue_capacity()),
            context_.metrics->RetryDelay());
      case WorkerPool::SubmitResult::kStopped:
        break;
    }
    return ShuttingDown();
  }

  // On a worker: plan and complete the call.
  void Run() {
    const auto dequeued = Clock::now();
    if (cancelled_) return Complete(StoppedStatus(), nullptr);
    if (Status loaded = Load(); !loaded.ok()) return Complete(loaded, nullptr);
    // The call's deadline bounds the solve: the time left becomes the SCO
    // time limit when it is the smaller one.
    bool deadline_bound = false;
    std::chrono::milliseconds& time_limit = engine_request().sco.time_limit;
    if (deadline_ != std::chrono::system_clock::time_point::max()) {
      const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(
          deadline_ - std::chrono::system_clock::now());
      if (left.count() <= 0) return Complete(StoppedStatus(), nullptr);
      if (left < time_limit) {
        time_limit = left;
        deadline_bound = true;
      }
    }
    const planning::ProgressCallback progress = [this](const sco::IterationSummary& s) {
      if (cancelled_) return false;
      Progress(s);
      return true;
    };
    auto result = Solve(progress);
    if (!result.ok()) return Complete(result.status(), nullptr);
    if (result->termination == sco::Termination::kCancelled) {
      return Complete(StoppedStatus(), nullptr);
    }
    // The deadline ends the plan when it is what stopped the solve (which
    // may stop up to a millisecond early), and when it passed meanwhile:
    // a multi-init plan that ran out of time returns its best attempt, whose
    // own termination can be anything, and the client has stopped waiting.
    if (deadline_bound &&
        (result->termination == sco::Termination::kTimeLimit || DeadlinePassed())) {
      return Complete(DeadlineExceeded(), nullptr);
    }
    if (Status accepted = Accept(); !accepted.ok()) return Complete(accepted, nullptr);
    v1::PlanResult wire;
    ToProto(*result, &wire);
    auto* queue_time = wire.mutable_timings()->mutable_queue_time();
    const auto queued_ns =
        std::chrono::duration_cast<std::chrono::nanoseconds>(dequeued - received_).count();
    queue_time->set_seconds(queued_ns / 1'000'000'000);
    queue_time->set_nanos(static_cast<int>(queued_ns % 1'000'000'000));
    Complete(absl::OkStatus(), &wire);
  }

  // gRPC keeps deadlines to the millisecond: its deadline cancel (OnCancel)
  // came up to 0.6 ms before ctx->deadline() here, and the client, whose own
  // timer had not fired yet, took the server's CANCELLED for the answer. A
  // stop within a millisecond of the deadline is the deadline's.
  bool DeadlinePassed() const {
    return std::chrono::system_clock::now() + std::chrono::milliseconds(1) >= deadline_;
  }

  // Why a plan that stopped early stopped: the deadline, or the client.
  Status StoppedStatus() const {
    if (DeadlinePassed()) return DeadlineExceeded();
    return WithReason(absl::CancelledError("the client cancelled the call"), "CANCELLED");
  }

  const char* method_;
  Clock::time_point received_;
  std::chrono::system_clock::time_point deadline_;
  // Held from admission until Record (--tenant-max-plans).
  std::optional<TenantPlanLimit::Slot> tenant_plan_;
};

// Plan and PlanStream: one robot in a stored scene, an inline one, or none.
class ScenePlan : public PlanCall {
 public:
  ScenePlan(const ServiceContext& context, const char* method, const v1::PlanRequest* wire)
      : PlanCall(context, method), wire_(wire) {}

 protected:
  Status Prepare() override {
    TRAJOPT_ASSIGN_OR_RETURN(robot_, context_.robots->Get(tenant_, wire_->robot_id(), "robot_id"));
    robot_id_ = robot_->info.robot_id();
    switch (wire_->scene_source_case()) {
      case v1::PlanRequest::kScene: {
        TRAJOPT_ASSIGN_OR_RETURN(stored_scene_,
                                 context_.scenes->Get(tenant_, wire_->scene().scene_id(),
                                                      wire_->scene().version(), "scene."));
        break;
      }
      case v1::PlanRequest::kInlineScene: {
        TRAJOPT_RETURN_IF_ERROR(context_.scenes->CheckInline(wire_->inline_scene()));
        break;
      }
      case v1::PlanRequest::SCENE_SOURCE_NOT_SET:
        break;  // no obstacles
    }
    const kinematics::RobotModel& model = *robot_->geometry->model;
    TRAJOPT_ASSIGN_OR_RETURN(request_, FromProto(*wire_, model, robot_->max_acceleration));
    return CheckPlan(context_, model, request_,
                     [this](const std::string& field) { return WireField(field, *wire_); });
  }
  planning::PlanRequest& engine_request() override { return request_; }
  StatusOr<planning::PlanResult> Solve(const planning::ProgressCallback& progress) override {
    const planning::Planner planner(robot_->geometry);
    if (stored_scene_ != nullptr) return planner.Plan(*stored_scene_->world, request_, progress);
    // An inline scene is converted here, by the worker (its convex hulls
    // can take seconds), under the queue's admission and after the deadline
    // check.
    collision::Scene scene;
    if (wire_->has_inline_scene()) {
      TRAJOPT_ASSIGN_OR_RETURN(
          scene, context_.scenes->ToWorld(tenant_, wire_->inline_scene().frame(),
                                          wire_->inline_scene().objects(), "inline_scene."));
    }
    return planner.Plan(scene, request_, progress);
  }

 private:
  const v1::PlanRequest* wire_;
  std::shared_ptr<const RegisteredRobot> robot_;
  std::shared_ptr<const StoredScene> stored_scene_;  // null for inline scenes
  planning::PlanRequest request_;
};

class UnaryPlanReactor final : public grpc::ServerUnaryReactor, public ScenePlan {
 public:
  UnaryPlanReactor(const ServiceContext& context, const v1::PlanRequest* request,
                   v1::PlanResponse* response)
      : ScenePlan(context, "Plan", request), response_(response) {}

  void OnCancel() override { cancelled_ = true; }
  void OnDone() override { delete this; }

 private:
  void Progress(const sco::IterationSummary&) override {}
  void Complete(const Status& status, v1::PlanResult* result) override {
    if (result != nullptr) {
      response_->set_request_id(request_id_);
      response_->mutable_result()->Swap(result);
    }
    Finish(Record(status, result != nullptr ? &response_->result() : nullptr));
  }

  v1::PlanResponse* response_;
};

class StreamPlanReactor final : public grpc::ServerWriteReactor<v1::PlanEvent>, public ScenePlan {
 public:
  StreamPlanReactor(const ServiceContext& context, const v1::PlanRequest* request)
      : ScenePlan(context, "PlanStream", request) {}

  void OnWriteDone(bool ok) override {
    std::unique_lock lock(mu_);
    writing_ = false;
    if (!ok) {  // the stream is broken: the client is gone
      cancelled_ = true;
      pending_.clear();
    }
    Pump(lock);
  }
  void OnCancel() override { cancelled_ = true; }
  void OnDone() override { delete this; }

 private:
  void Progress(const sco::IterationSummary& summary) override {
    v1::PlanEvent event;
    event.set_request_id(request_id_);
    ToProto(summary, event.mutable_progress());
    std::unique_lock lock(mu_);
    pending_.push_back(std::move(event));
    Pump(lock);
  }

  void Complete(const Status& status, v1::PlanResult* result) override {
    const grpc::Status grpc_status = Record(status, result);
    std::unique_lock lock(mu_);
    if (result != nullptr) {
      v1::PlanEvent event;
      event.set_request_id(request_id_);
      event.mutable_result()->Swap(result);
      pending_.push_back(std::move(event));
    }
    final_status_ = grpc_status;
    finish_requested_ = true;
    Pump(lock);
  }

  // Starts the next write, or finishes once the worker is done and every
  // event is written. gRPC calls happen after unlocking: Finish may delete
  // this reactor on another thread.
  void Pump(std::unique_lock<std::mutex>& lock) {
    if (writing_ || finished_) return;
    if (!pending_.empty()) {
      in_flight_ = std::move(pending_.front());
      pending_.pop_front();
      writing_ = true;
      lock.unlock();
      StartWrite(&in_flight_);
      return;
    }
    if (!finish_requested_) return;
    finished_ = true;
    const grpc::Status status = final_status_;
    lock.unlock();
    Finish(status);
  }

  std::mutex mu_;
  std::deque<v1::PlanEvent> pending_;
  v1::PlanEvent in_flight_;
  bool writing_ = false;
  bool finish_requested_ = false;
  bool finished_ = false;
  grpc::Status final_status_;
};

// PlanInCell: one robot's task among the other robots' committed motions, in
// the revision it read when a worker took it up, and committed conditioned
// on that revision when asked.
class CellPlanReactor final : public grpc::ServerUnaryReactor, public PlanCall {
 public:
  CellPlanReactor(const ServiceContext& context, const v1::PlanInCellRequest* request,
                  v1::PlanInCellResponse* response)
      : PlanCall(context, "PlanInCell"), wire_(request), response_(response) {}

  void OnCancel() override { cancelled_ = true; }
  void OnDone() override { delete this; }

 private:
  // Every check needs the cell.
  Status Prepare() override { return absl::OkStatus(); }
  Status Load() override {
    TRAJOPT_ASSIGN_OR_RETURN(
        snapshot_, context_.cells->Get(tenant_, wire_->cell_id(), wire_->expected_revision()));
    const planning::Cell& cell = *snapshot_->cell;
    TRAJOPT_ASSIGN_OR_RETURN(robot_, FindCellRobot(cell, wire_->robot(), "robot"));
    robot_id_ = snapshot_->description.robots(robot_).robot_id();
    TRAJOPT_ASSIGN_OR_RETURN(task_, FromProto(*wire_, cell, robot_));
    return CheckPlan(context_, *cell.robots()[robot_].geometry->model, task_.request,
                     [this](const std::string& field) { return WireField(field, *wire_); });
  }
  planning::PlanRequest& engine_request() override { return task_.request; }
  StatusOr<planning::PlanResult> Solve(const planning::ProgressCallback& progress) override {
    auto planned = planning::PlanCellTask(*snapshot_->cell, task_, progress);
    if (!planned.ok()) {
      return WithField(planned.status(), WireField(FieldOf(planned.status()), *wire_));
    }
    motion_ = std::move(planned->motion);
    return std::move(planned->plan);
  }
  Status Accept() override {
    if (!wire_->commit() || !motion_) return absl::OkStatus();
    auto committed =
        context_.cells->Commit(tenant_, wire_->cell_id(), snapshot_->revision, robot_, *motion_);
    if (!committed.ok()) {
      Status status = committed.status();
      // The motion is the server's, not a request field: only a stale or
      // deleted cell is the request's to fix.
      const std::string reason = ReasonOf(status);
      if (reason != "CELL_REVISION_STALE" && reason != "UNKNOWN_CELL") {
        status.ErasePayload(kFieldPayloadUrl);
      }
      return status;
    }
    committed_revision_ = (*committed)->revision;
    return absl::OkStatus();
  }
  void Progress(const sco::IterationSummary&) override {}
  void Complete(const Status& status, v1::PlanResult* result) override {
    if (result != nullptr) {
      response_->set_request_id(request_id_);
      response_->mutable_result()->Swap(result);
      response_->set_revision(snapshot_->revision);
      response_->set_committed_revision(committed_revision_);
      *response_->mutable_start_time() = wire_->start_time();
    }
    Finish(Record(status, result != nullptr ? &response_->result() : nullptr));
  }

  const v1::PlanInCellRequest* wire_;
  v1::PlanInCellResponse* response_;
  std::shared_ptr<const CellState> snapshot_;  // the revision planned against
  int robot_ = -1;
  planning::CellTask task_;
  std::optional<JointTimeline> motion_;  // set when the plan succeeded
  int64_t committed_revision_ = 0;
};

}  // namespace

grpc::ServerUnaryReactor* PlannerServiceImpl::Plan(grpc::CallbackServerContext* ctx,
                                                   const v1::PlanRequest* request,
                                                   v1::PlanResponse* response) {
  auto* reactor = new UnaryPlanReactor(context_, request, response);
  reactor->Start(ctx, *request, request->request_id());
  return reactor;
}

grpc::ServerWriteReactor<v1::PlanEvent>* PlannerServiceImpl::PlanStream(
    grpc::CallbackServerContext* ctx, const v1::PlanRequest* request) {
  auto* reactor = new StreamPlanReactor(context_, request);
  reactor->Start(ctx, *request, request->request_id());
  return reactor;
}

// ------------------------------------------------------------------- cells

grpc::Status CellServiceImpl::CreateCell(grpc::ServerContext* ctx,
                                         const v1::CreateCellRequest* request, v1::Cell* response) {
  const auto start = Clock::now();
  std::string tenant;
  Status status = Authenticate(context_, *ctx, &tenant);
  if (status.ok()) status = CheckSize(context_, *request);
  if (status.ok()) {
    auto created = context_.cells->Create(tenant, request->cell());
    if (created.ok()) *response = (*created)->description;
    status = created.status();
  }
  return Finish(context_, "CreateCell", RequestIdOf(*ctx, ""), start, tenant, status);
}

grpc::Status CellServiceImpl::GetCell(grpc::ServerContext* ctx, const v1::GetCellRequest* request,
                                      v1::Cell* response) {
  const auto start = Clock::now();
  std::string tenant;
  Status status = Authenticate(context_, *ctx, &tenant);
  if (status.ok()) {
    auto state = context_.cells->Get(tenant, request->cell_id(), 0);
    if (state.ok()) *response = (*state)->description;
    status = state.status();
  }
  return Finish(context_, "GetCell", RequestIdOf(*ctx, ""), start, tenant, status);
}

grpc::Status CellServiceImpl::ListCells(grpc::ServerContext* ctx, const v1::ListCellsRequest*,
                                        v1::ListCellsResponse* response) {
  const auto start = Clock::now();
  std::string tenant;
  Status status = Authenticate(context_, *ctx, &tenant);
  if (status.ok()) {
    auto listed = context_.cells->List(tenant);
    if (listed.ok()) {
      for (v1::CellSummary& summary : *listed) *response->add_cells() = std::move(summary);
    }
    status = listed.status();
  }
  return Finish(context_, "ListCells", RequestIdOf(*ctx, ""), start, tenant, status);
}

grpc::Status CellServiceImpl::DeleteCell(grpc::ServerContext* ctx,
                                         const v1::DeleteCellRequest* request,
                                         v1::DeleteCellResponse*) {
  const auto start = Clock::now();
  std::string tenant;
  Status status = Authenticate(context_, *ctx, &tenant);
  if (status.ok()) status = context_.cells->Delete(tenant, request->cell_id());
  return Finish(context_, "DeleteCell", RequestIdOf(*ctx, ""), start, tenant, status);
}

grpc::Status CellServiceImpl::CommitMotion(grpc::ServerContext* ctx,
                                           const v1::CommitMotionRequest* request,
                                           v1::CommitMotionResponse* response) {
  const auto start = Clock::now();
  std::string tenant;
  std::string robot_id;
  const auto commit = [&]() -> Status {
    TRAJOPT_RETURN_IF_ERROR(Authenticate(context_, *ctx, &tenant));
    TRAJOPT_RETURN_IF_ERROR(CheckSize(context_, *request));
    // Joints the motion does not name stay where the robot is in the
    // revision the request names, which Commit then holds it to.
    TRAJOPT_ASSIGN_OR_RETURN(
        std::shared_ptr<const CellState> state,
        context_.cells->Get(tenant, request->cell_id(), request->expected_revision()));
    const planning::Cell& cell = *state->cell;
    TRAJOPT_ASSIGN_OR_RETURN(const int r,
                             FindCellRobot(cell, request->motion().robot(), "motion.robot"));
    robot_id = state->description.robots(r).robot_id();
    TRAJOPT_ASSIGN_OR_RETURN(JointTimeline motion, FromProto(request->motion(), cell.robots()[r],
                                                             cell.timeline(r), "motion"));
    auto committed =
        context_.cells->Commit(tenant, request->cell_id(), request->expected_revision(), r, motion);
    if (!committed.ok()) {
      return WithField(committed.status(), CommitWireField(committed.status()));
    }
    response->set_revision((*committed)->revision);
    return absl::OkStatus();
  };
  const Status status = commit();
  return Finish(context_, "CommitMotion", RequestIdOf(*ctx, ""), start, tenant, status, robot_id);
}

grpc::ServerUnaryReactor* CellServiceImpl::PlanInCell(grpc::CallbackServerContext* ctx,
                                                      const v1::PlanInCellRequest* request,
                                                      v1::PlanInCellResponse* response) {
  auto* reactor = new CellPlanReactor(context_, request, response);
  reactor->Start(ctx, *request, request->request_id());
  return reactor;
}

}  // namespace trajopt::server
