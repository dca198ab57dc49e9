#include "server/services.h"

#include <fmt/format.h>

#include <algorithm>
#include <deque>
#include <functional>
#include <mutex>
#include <optional>
#include <random>

#include "absl/strings/escaping.h"
#include "server/call_support.h"
#include "server/convert.h"
#include "server/logging.h"
#include "server/status_mapping.h"
#include "server/viewer.h"

namespace trajopt::server {
namespace {

using Clock = std::chrono::steady_clock;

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

double Seconds(Clock::duration d) { return std::chrono::duration<double>(d).count(); }

// AIP-158 paging of a list ordered by id. A page token is the last id of
// the page before, with the list and view it belongs to, in web-safe
// base64: opaque to clients, and checked when it comes back.
constexpr int kDefaultPageSize = 50;
constexpr int kMaxPageSize = 1000;

std::string PageToken(std::string_view list, v1::ListView view, std::string_view last_id) {
  return absl::WebSafeBase64Escape(fmt::format("{}/{}/{}", list, static_cast<int>(view), last_id));
}

// The items in ascending id_of order on the page `page_token` names, at
// most `page_size` of them, and the token of the next page ("" after the
// last). INVALID_VIEW, INVALID_PAGE_SIZE, INVALID_PAGE_TOKEN.
template <typename T, typename IdOf>
StatusOr<std::vector<T>> Page(std::string_view list, std::vector<T> items, const IdOf& id_of,
                              int page_size, const std::string& page_token,
                              v1::ListView requested_view, std::string* next_page_token) {
  if (!v1::ListView_IsValid(requested_view)) {
    return InvalidField(
        "view", "INVALID_VIEW",
        fmt::format("view = {} is not a ListView", static_cast<int>(requested_view)));
  }
  const v1::ListView view =
      requested_view == v1::LIST_VIEW_FULL ? v1::LIST_VIEW_FULL : v1::LIST_VIEW_SUMMARY;
  if (page_size < 0) {
    return InvalidField(
        "page_size", "INVALID_PAGE_SIZE",
        fmt::format("page_size = {}; must be >= 0 (0: {})", page_size, kDefaultPageSize));
  }
  const size_t size = page_size == 0 ? kDefaultPageSize : std::min(page_size, kMaxPageSize);
  std::sort(items.begin(), items.end(),
            [&](const T& a, const T& b) { return id_of(a) < id_of(b); });
  const std::vector<T>& sorted = items;
  auto first = sorted.begin();
  if (!page_token.empty()) {
    std::string decoded;
    const std::string prefix = fmt::format("{}/{}/", list, static_cast<int>(view));
    if (!absl::WebSafeBase64Unescape(page_token, &decoded) || decoded.rfind(prefix, 0) != 0) {
      return InvalidField(
          "page_token", "INVALID_PAGE_TOKEN",
          fmt::format("page_token is not a next_page_token of {} with this view", list));
    }
    const std::string after = decoded.substr(prefix.size());
    first =
        std::upper_bound(sorted.begin(), sorted.end(), after,
                         [&](const std::string& id, const T& item) { return id < id_of(item); });
  }
  const auto last = sorted.end() - first > static_cast<std::ptrdiff_t>(size)
                        ? first + static_cast<std::ptrdiff_t>(size)
                        : sorted.end();
  next_page_token->clear();
  if (last != sorted.end()) *next_page_token = PageToken(list, view, id_of(*(last - 1)));
  return std::vector<T>(first, last);
}

// What GetScene, CreateScene, UpdateScene and full lists return.
v1::Scene SceneReply(const StoredScene& stored) {
  v1::Scene scene = stored.scene;
  scene.set_object_count(scene.objects_size());
  return scene;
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
    auto registered = context_.robots->Register(tenant, RobotSourceOf(*request),
                                                request->base_joint_type(),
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

grpc::Status RobotServiceImpl::ListRobots(grpc::ServerContext* ctx,
                                          const v1::ListRobotsRequest* request,
                                          v1::ListRobotsResponse* response) {
  const auto start = Clock::now();
  std::string tenant;
  Status status = Authenticate(context_, *ctx, &tenant);
  if (status.ok()) {
    using Robot = std::shared_ptr<const RegisteredRobot>;
    const auto id_of = [](const Robot& robot) -> const std::string& {
      return robot->info.robot_id();
    };
    auto page = Page("robots", context_.robots->List(tenant), id_of, request->page_size(),
                     request->page_token(), request->view(), response->mutable_next_page_token());
    if (page.ok()) {
      for (const Robot& robot : *page) {
        v1::Robot* out = response->add_robots();
        *out = robot->info;
        if (request->view() != v1::LIST_VIEW_FULL) {
          out->clear_joints();
          out->clear_groups();
          out->clear_link_names();
        }
      }
    }
    status = page.status();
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
    const auto prepare_start = Clock::now();
    auto stored = context_.scenes->Create(tenant, request->scene());
    if (stored.ok()) {
      context_.metrics->ObserveScenePreparation(Metrics::SceneKind::kStored,
                                                Seconds(Clock::now() - prepare_start));
      *response = SceneReply(**stored);
    }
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
    if (stored.ok()) *response = SceneReply(**stored);
    status = stored.status();
  }
  return Finish(context_, "GetScene", RequestIdOf(*ctx, ""), start, tenant, status);
}

grpc::Status SceneServiceImpl::ListScenes(grpc::ServerContext* ctx,
                                          const v1::ListScenesRequest* request,
                                          v1::ListScenesResponse* response) {
  const auto start = Clock::now();
  std::string tenant;
  Status status = Authenticate(context_, *ctx, &tenant);
  if (status.ok()) {
    using Stored = std::shared_ptr<const StoredScene>;
    const auto id_of = [](const Stored& stored) -> const std::string& {
      return stored->scene.scene_id();
    };
    auto page = Page("scenes", context_.scenes->List(tenant), id_of, request->page_size(),
                     request->page_token(), request->view(), response->mutable_next_page_token());
    if (page.ok()) {
      for (const Stored& stored : *page) {
        v1::Scene* out = response->add_scenes();
        if (request->view() == v1::LIST_VIEW_FULL) {
          *out = SceneReply(*stored);
        } else {
          out->set_scene_id(stored->scene.scene_id());
          out->set_version(stored->scene.version());
          *out->mutable_frame() = stored->scene.frame();
          out->set_object_count(stored->scene.objects_size());
        }
      }
    }
    status = page.status();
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
    const auto prepare_start = Clock::now();
    auto stored = context_.scenes->Update(tenant, *request);
    if (stored.ok()) {
      context_.metrics->ObserveScenePreparation(Metrics::SceneKind::kStored,
                                                Seconds(Clock::now() - prepare_start));
      *response = SceneReply(**stored);
    }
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
  if (status.ok()) status = context_.scenes->Remove(tenant, request->scene_id());
  return Finish(context_, "DeleteScene", RequestIdOf(*ctx, ""), start, tenant, status);
}

// ---------------------------------------------------------------- planning

namespace {

// The server's checks of a converted plan: planning::ValidatePlanRequest and
// the --max-plan-* limits. A time limit the request leaves unset becomes the
// engine's default or --max-plan-time-s, whichever is smaller (the plan then
// answers TIME_LIMIT with its best result when the cap stops it); one it
// sets above the cap is refused. `wire_field` names an engine field path as
// the request spells it.
Status CheckPlan(const ServiceContext& context, const kinematics::RobotModel& model,
                 const v1::ScoOptions& wire_sco, planning::PlanRequest& request,
                 const std::function<std::string(const std::string&)>& wire_field) {
  if (!wire_sco.has_time_limit()) {
    request.sco.time_limit = std::min(request.sco.time_limit, context.plan_limits.max_time);
  }
  if (Status valid = planning::ValidatePlanRequest(model, request); !valid.ok()) {
    return WithField(valid, wire_field(FieldOf(valid)));
  }
  return CheckPlanLimits(context.plan_limits, request.sco, wire_field);
}

// A plan through the worker pool, as Plan, PlanStream and PlanInCell run
// one: admission, the call's deadline as the solve's time limit,
// cancellation, logs and metrics. A subclass prepares and solves its
// request; its reactor delivers progress and the result. Complete() is the
// last thing done with a call: it finishes the RPC, after which gRPC may
// delete the reactor at any time.
class PlanCall {
 public:
  // `in_flight`: where CancelPlan finds the call; null: not cancellable that way.
  PlanCall(const ServiceContext& context, const char* method, InFlightPlans* in_flight = nullptr)
      : context_(context), method_(method), in_flight_(in_flight) {}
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
  // What the result says about the call beyond the engine's result.
  virtual void Describe(v1::PlanResult*) const {}
  virtual void Progress(const sco::IterationSummary& summary) = 0;
  virtual void Complete(const Status& status, v1::PlanResult* result) = 0;

  // Logs and counts the call and returns its gRPC status.
  grpc::Status Record(const Status& status, const v1::PlanResult* result) {
    // Given back before the answer leaves, so that a client that sends its
    // next plan on seeing it finds its place free.
    tenant_plan_.reset();
    memory_.reset();
    if (cancellable_) in_flight_->Remove(tenant_, request_id_, &stop_requested_);
    if (tap_ != nullptr) tap_->Finish(robot_id_, status, result);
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
                                    result->narrowphase_call_count(), entry.termination,
                                    result->success());
    }
    LogRequest(entry);
    context_.metrics->CountRequest(method_, entry.code);
    return ToGrpcStatus(status);
  }

  const ServiceContext& context_;
  std::string request_id_;
  std::string tenant_;  // "" without --tokens
  std::string robot_id_;
  // The client is gone: it cancelled, the deadline passed, or the stream broke.
  std::atomic<bool> cancelled_{false};
  // Holds `peak_bytes` of the memory budget until Record, or is
  // MEMORY_BUDGET_EXCEEDED (memory_governor.h).
  Status AdmitMemory(int64_t peak_bytes) {
    if (context_.memory == nullptr) return absl::OkStatus();
    TRAJOPT_ASSIGN_OR_RETURN(MemoryGovernor::Slot slot,
                             context_.memory->Admit(peak_bytes, context_.metrics->RetryDelay()));
    memory_.emplace(std::move(slot));
    return absl::OkStatus();
  }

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
    TRAJOPT_RETURN_IF_ERROR(AcquireTenantPlan(context_, tenant_, &tenant_plan_));
    if (context_.plan_tap != nullptr) {
      tap_ = context_.plan_tap->Begin(tenant_, request_id_, method_, wire);
    }
    if (in_flight_ != nullptr) {
      in_flight_->Add(tenant_, request_id_, &stop_requested_);
      cancellable_ = true;
    }
    return SubmitToPool(context_, [this](bool run) {
      if (run) return Run();
      Complete(ShuttingDown(), nullptr);
    });
  }

  // On a worker: plan and complete the call.
  void Run() {
    const auto dequeued = Clock::now();
    context_.metrics->ObserveQueueWait(Seconds(dequeued - received_));
    if (cancelled_) return Complete(StoppedStatus(deadline_), nullptr);
    if (stop_requested_) {
      return Complete(WithReason(absl::CancelledError("CancelPlan stopped the plan before a "
                                                      "worker took it up"),
                                 "PLAN_CANCELLED"),
                      nullptr);
    }
    if (Status loaded = Load(); !loaded.ok()) return Complete(loaded, nullptr);
    // The call's deadline bounds the solve, less the time the answer
    // needs: the solve stops early enough that its best result so far
    // (TIME_LIMIT) reaches the client in time.
    std::chrono::milliseconds& time_limit = engine_request().sco.time_limit;
    if (deadline_ != std::chrono::system_clock::time_point::max()) {
      const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(
          deadline_ - std::chrono::system_clock::now());
      const auto margin = AnswerMargin(left);
      if (left <= margin) return Complete(DeadlineExceeded(), nullptr);
      time_limit = std::min(time_limit, left - margin);
    }
    // CancelPlan stops the solve as the client's own cancel does, but the
    // client is still there to take the best result so far.
    const planning::ProgressCallback progress = [this](const sco::IterationSummary& s) {
      if (cancelled_ || stop_requested_) return false;
      if (tap_ != nullptr) tap_->Progress(s);
      Progress(s);
      return true;
    };
    auto result = Solve(progress);
    if (!result.ok()) return Complete(result.status(), nullptr);
    // Nobody reads an answer once the client cancelled or its deadline
    // passed (a solve can overrun its time limit by one QP solve).
    if (cancelled_ || DeadlinePassed(deadline_)) {
      return Complete(StoppedStatus(deadline_), nullptr);
    }
    if (Status accepted = Accept(); !accepted.ok()) return Complete(accepted, nullptr);
    v1::PlanResult wire;
    ToProto(*result, &wire);
    Describe(&wire);
    auto* queue_time = wire.mutable_timings()->mutable_queue_time();
    const auto queued_ns =
        std::chrono::duration_cast<std::chrono::nanoseconds>(dequeued - received_).count();
    queue_time->set_seconds(queued_ns / 1'000'000'000);
    queue_time->set_nanos(static_cast<int>(queued_ns % 1'000'000'000));
    Complete(absl::OkStatus(), &wire);
  }

  const char* method_;
  Clock::time_point received_;
  std::chrono::system_clock::time_point deadline_;
  // Held from admission until Record (--tenant-max-plans).
  std::optional<TenantPlanLimit::Slot> tenant_plan_;
  std::optional<MemoryGovernor::Slot> memory_;  // from admission until Record
  InFlightPlans* in_flight_;
  bool cancellable_ = false;                 // in in_flight_ from admission until Record
  std::atomic<bool> stop_requested_{false};  // set by CancelPlan
  std::shared_ptr<PlanTap::Plan> tap_;       // the viewer's record of the call, from admission
};

// Plan and PlanStream: one robot in a stored scene, an inline one, or none.
class ScenePlan : public PlanCall {
 public:
  ScenePlan(const ServiceContext& context, const char* method, const v1::PlanRequest* wire,
            InFlightPlans* in_flight)
      : PlanCall(context, method, in_flight), wire_(wire) {}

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
    TRAJOPT_RETURN_IF_ERROR(
        CheckPlan(context_, model, wire_->sco(), request_,
                  [this](const std::string& field) { return WireField(field, *wire_); }));
    const bool inline_scene = wire_->has_inline_scene();
    return AdmitMemory(EstimatePlanBytes(
        model, request_,
        inline_scene ? wire_->inline_scene().objects_size()
                     : (stored_scene_ != nullptr ? stored_scene_->scene.objects_size() : 0),
        inline_scene ? &wire_->inline_scene() : nullptr));
  }
  planning::PlanRequest& engine_request() override { return request_; }
  StatusOr<planning::PlanResult> Solve(const planning::ProgressCallback& progress) override {
    const planning::Planner planner(robot_->geometry);
    if (stored_scene_ != nullptr) return planner.Plan(*stored_scene_->world, request_, progress);
    // An inline scene is converted here, by the worker (its convex hulls
    // can take seconds), under the queue's admission and after the deadline
    // check.
    const auto prepare_start = Clock::now();
    collision::Scene scene;
    if (wire_->has_inline_scene()) {
      TRAJOPT_ASSIGN_OR_RETURN(
          scene, context_.scenes->ToWorld(tenant_, wire_->inline_scene().frame(),
                                          wire_->inline_scene().objects(), "inline_scene."));
    }
    TRAJOPT_ASSIGN_OR_RETURN(std::shared_ptr<const planning::PreparedScene> prepared,
                             planning::PreparedScene::Build(scene));
    const Clock::duration prepare_time = Clock::now() - prepare_start;
    if (wire_->has_inline_scene()) {
      context_.metrics->ObserveScenePreparation(Metrics::SceneKind::kInline, Seconds(prepare_time));
    }
    TRAJOPT_ASSIGN_OR_RETURN(planning::PlanResult result,
                             planner.Plan(*prepared, request_, progress));
    result.total_time += prepare_time;  // as Planner::Plan(scene) counts it
    return result;
  }
  void Describe(v1::PlanResult* result) const override {
    v1::PlannedScene* scene = result->mutable_scene();
    switch (wire_->scene_source_case()) {
      case v1::PlanRequest::kScene:
        scene->set_source(v1::SCENE_SOURCE_STORED);
        scene->set_scene_id(stored_scene_->scene.scene_id());
        scene->set_version(stored_scene_->scene.version());
        break;
      case v1::PlanRequest::kInlineScene:
        scene->set_source(v1::SCENE_SOURCE_INLINE);
        break;
      case v1::PlanRequest::SCENE_SOURCE_NOT_SET:
        scene->set_source(v1::SCENE_SOURCE_NONE);
        break;
    }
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
                   v1::PlanResponse* response, InFlightPlans* in_flight)
      : ScenePlan(context, "Plan", request, in_flight), response_(response) {}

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
  StreamPlanReactor(const ServiceContext& context, const v1::PlanRequest* request,
                    InFlightPlans* in_flight)
      : ScenePlan(context, "PlanStream", request, in_flight) {}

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
    const kinematics::RobotModel& model = *cell.robots()[robot_].geometry->model;
    TRAJOPT_RETURN_IF_ERROR(
        CheckPlan(context_, model, wire_->plan().sco(), task_.request,
                  [this](const std::string& field) { return WireField(field, *wire_); }));
    // Read on the worker, so admitted here: the other robots' links are
    // obstacles too.
    int64_t obstacles = snapshot_->description.objects_size();
    for (const auto& other : cell.robots()) obstacles += other.geometry->model->links().size();
    return AdmitMemory(EstimatePlanBytes(model, task_.request,
                                         obstacles - static_cast<int64_t>(model.links().size()),
                                         nullptr));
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
  auto* reactor = new UnaryPlanReactor(context_, request, response, &in_flight_);
  reactor->Start(ctx, *request, request->request_id());
  return reactor;
}

grpc::ServerWriteReactor<v1::PlanEvent>* PlannerServiceImpl::PlanStream(
    grpc::CallbackServerContext* ctx, const v1::PlanRequest* request) {
  auto* reactor = new StreamPlanReactor(context_, request, &in_flight_);
  reactor->Start(ctx, *request, request->request_id());
  return reactor;
}

grpc::ServerUnaryReactor* PlannerServiceImpl::CancelPlan(grpc::CallbackServerContext* ctx,
                                                         const v1::CancelPlanRequest* request,
                                                         v1::CancelPlanResponse* response) {
  const auto start = Clock::now();
  std::string tenant;
  const auto cancel = [&]() -> Status {
    TRAJOPT_RETURN_IF_ERROR(Authenticate(context_, *ctx, &tenant));
    if (request->request_id().empty()) {
      return InvalidField("request_id", "MISSING_REQUEST_ID",
                          "request_id: the id of the plan to stop (each PlanEvent carries it)");
    }
    TRAJOPT_RETURN_IF_ERROR(CheckIdLength(request->request_id(), "request_id"));
    const int stopped = in_flight_.Stop(tenant, request->request_id());
    if (stopped == 0) {
      return WithField(
          NotFound("UNKNOWN_PLAN", fmt::format("request_id: no plan '{}' is in flight (it may have "
                                               "finished)",
                                               request->request_id())),
          "request_id");
    }
    response->set_stopped_count(stopped);
    return absl::OkStatus();
  };
  const Status status = cancel();
  grpc::ServerUnaryReactor* reactor = ctx->DefaultReactor();
  reactor->Finish(Finish(context_, "CancelPlan", RequestIdOf(*ctx, ""), start, tenant, status));
  return reactor;
}

void InFlightPlans::Add(const std::string& tenant, const std::string& request_id,
                        std::atomic<bool>* stop) {
  std::lock_guard lock(mu_);
  plans_.emplace(std::make_pair(tenant, request_id), stop);
}

void InFlightPlans::Remove(const std::string& tenant, const std::string& request_id,
                           std::atomic<bool>* stop) {
  std::lock_guard lock(mu_);
  auto [first, last] = plans_.equal_range(std::make_pair(tenant, request_id));
  for (auto it = first; it != last; ++it) {
    if (it->second == stop) {
      plans_.erase(it);
      return;
    }
  }
}

int InFlightPlans::Stop(const std::string& tenant, const std::string& request_id) {
  std::lock_guard lock(mu_);
  auto [first, last] = plans_.equal_range(std::make_pair(tenant, request_id));
  int stopped = 0;
  for (auto it = first; it != last; ++it, ++stopped) *it->second = true;
  return stopped;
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
