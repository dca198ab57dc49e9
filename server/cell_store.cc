#include "server/cell_store.h"

#include <fmt/format.h>

#include <optional>
#include <set>
#include <utility>

#include "server/convert.h"
#include "server/logging.h"
#include "server/status_mapping.h"

namespace trajopt::server {
namespace {

Status UnknownCell(std::string_view cell_id) {
  return WithField(NotFound("UNKNOWN_CELL", fmt::format("cell_id: no cell '{}'", cell_id)),
                   "cell_id");
}

Status Stale(std::string_view cell_id, int64_t expected, int64_t current) {
  return WithField(Aborted("CELL_REVISION_STALE",
                           fmt::format("expected_revision = {}; cell '{}' is at revision {}: read "
                                       "it again and retry",
                                       expected, cell_id, current)),
                   "expected_revision");
}

// Stale, found only once the commit had been checked: another commit won.
Status LostRace(std::string_view cell_id, int64_t expected, int64_t current) {
  return WithField(Aborted("CELL_REVISION_STALE",
                           fmt::format("expected_revision = {}; cell '{}' moved on to revision {} "
                                       "while this commit was checked: read it again and retry",
                                       expected, cell_id, current)),
                   "expected_revision");
}

Status CellExists(std::string_view cell_id) {
  return WithField(
      AlreadyExists("CELL_EXISTS", fmt::format("cell.cell_id: cell '{}' exists", cell_id)),
      "cell.cell_id");
}

Status StoredCellInvalid(std::string_view cell_id, std::string_view why) {
  return WithReason(
      absl::InternalError(fmt::format("cell '{}' as stored cannot be read here: {}", cell_id, why)),
      "STORED_CELL_INVALID");
}

// etcd's errors as the cell calls answer them: with the etcd client's
// reasons (ETCD_UNAVAILABLE above all), but for a cell that has outgrown what
// etcd takes in one request.
Status FromEtcd(const Status& status, std::string_view cell_id) {
  if (ReasonOf(status) == etcd::kRequestFailedReason &&
      status.code() == absl::StatusCode::kInvalidArgument &&
      std::string(status.message()).find("too large") != std::string::npos) {
    return WithReason(absl::ResourceExhaustedError(fmt::format(
                          "cell '{}' would be larger than etcd accepts in one request (its "
                          "--max-request-bytes, 1.5 MiB by default): {}",
                          cell_id, std::string(status.message()))),
                      "CELL_TOO_LARGE");
  }
  if (status.code() == absl::StatusCode::kUnavailable) {
    return WithReason(absl::UnavailableError(fmt::format(
                          "the cells are kept in etcd, which cannot be reached; retry later ({})",
                          std::string(status.message()))),
                      ReasonOf(status));
  }
  return status;
}

// Cell::Create names the robot at fault ("robots[1]"); the wire names what
// of it where that is clear.
std::string CreateCellField(const Status& status) {
  const std::string field = FieldOf(status);
  if (field.empty()) return "cell";
  const std::string reason = ReasonOf(status);
  if (reason == "INVALID_ROBOT_NAME" || reason == "DUPLICATE_ROBOT_NAME") {
    return fmt::format("cell.{}.name", field);
  }
  if (reason == "OUTSIDE_JOINT_LIMITS") return fmt::format("cell.{}.start", field);
  return "cell." + field;
}

}  // namespace

StatusOr<int> FindCellRobot(const planning::Cell& cell, const std::string& name,
                            std::string_view field) {
  if (const std::optional<int> r = cell.FindRobot(name)) return *r;
  return InvalidField(field, "UNKNOWN_CELL_ROBOT",
                      fmt::format("{} = '{}': the cell has no robot of that name", field, name));
}

StatusOr<std::unique_ptr<CellStore>> CellStore::Connect(const RobotRegistry* robots,
                                                        const SceneRegistry* scenes,
                                                        const EtcdCellOptions& options) {
  auto store = std::make_unique<CellStore>(robots, scenes);
  store->etcd_options_ = options;
  TRAJOPT_ASSIGN_OR_RETURN(store->etcd_, etcd::Client::Connect(options.endpoints, options.timeout));
  TRAJOPT_RETURN_IF_ERROR(store->Sync());
  store->resync_thread_ = std::thread([store = store.get()] { store->Resync(); });
  return store;
}

CellStore::~CellStore() {
  if (resync_thread_.joinable()) {
    {
      std::lock_guard lock(resync_mu_);
      stopping_ = true;
    }
    resync_wake_.notify_all();
    resync_thread_.join();
  }
  // Before the members its callbacks use.
  watch_.reset();
}

StatusOr<std::shared_ptr<CellState>> CellStore::Build(std::string_view tenant, const v1::Cell& wire,
                                                      const std::string& cell_id) const {
  auto state = std::make_shared<CellState>();
  state->revision = 1;
  v1::Cell& description = state->description;
  description.set_cell_id(cell_id);
  description.set_revision(state->revision);
  std::vector<planning::CellRobot> robots;
  for (int i = 0; i < wire.robots_size(); ++i) {
    const v1::CellRobot& robot = wire.robots(i);
    const std::string field = fmt::format("cell.robots[{}]", i);
    TRAJOPT_ASSIGN_OR_RETURN(std::shared_ptr<const RegisteredRobot> registered,
                             robots_->Get(tenant, robot.robot_id(), field + ".robot_id"));
    TRAJOPT_ASSIGN_OR_RETURN(planning::CellRobot placed,
                             FromProto(robot, registered->geometry, field));
    v1::CellRobot* described = description.add_robots();
    *described = robot;
    described->clear_start();
    ToProto(*placed.geometry->model, placed.start, described->mutable_start());
    robots.push_back(std::move(placed));
  }
  TRAJOPT_ASSIGN_OR_RETURN(collision::Scene scene,
                           scenes_->ToWorld(tenant, v1::SceneFrame(), wire.objects(), "cell."));
  *description.mutable_objects() = wire.objects();
  auto cell = planning::Cell::Create(std::move(robots), scene);
  if (!cell.ok()) return WithField(cell.status(), CreateCellField(cell.status()));
  state->cell = *std::move(cell);
  return state;
}

StatusOr<std::shared_ptr<const CellState>> CellStore::Rebuild(
    std::string_view tenant, const std::string& cell_id, const std::string& value,
    std::shared_ptr<const CellState> base) const {
  v1::Cell description;
  if (!description.ParseFromString(value)) {
    return StoredCellInvalid(cell_id, "the value is not a trajopt.v1.Cell");
  }
  std::shared_ptr<const planning::Cell> cell;
  int motions_built = 0;
  // Only commits change a cell, and they append motions: `base` is this
  // description's first motions.
  if (base != nullptr && base->description.motions_size() <= description.motions_size()) {
    cell = base->cell;
    motions_built = base->description.motions_size();
  } else {
    for (const v1::CellRobot& robot : description.robots()) {
      if (robots_->Get(tenant, robot.robot_id(), "").status().code() ==
          absl::StatusCode::kNotFound) {
        return FailedPrecondition(
            "CELL_ROBOT_NOT_REGISTERED",
            fmt::format("cell '{}' places robot '{}' as robot_id '{}', which is not registered "
                        "on this replica: register it here too (RegisterRobot, or --model-dir "
                        "at start)",
                        cell_id, robot.name(), robot.robot_id()));
      }
    }
    auto built = Build(tenant, description, cell_id);
    if (!built.ok()) return StoredCellInvalid(cell_id, std::string(built.status().message()));
    cell = (*built)->cell;
  }
  for (int m = motions_built; m < description.motions_size(); ++m) {
    const v1::TimedMotion& wire = description.motions(m);
    const std::optional<int> r = cell->FindRobot(wire.robot());
    if (!r) {
      return StoredCellInvalid(
          cell_id, fmt::format("motions[{}] moves robot '{}', which the cell does not have", m,
                               wire.robot()));
    }
    auto motion =
        FromProto(wire, cell->robots()[*r], cell->timeline(*r), fmt::format("motions[{}]", m));
    if (!motion.ok()) return StoredCellInvalid(cell_id, std::string(motion.status().message()));
    cell = cell->WithMotion(*r, *motion);
  }
  auto state = std::make_shared<CellState>();
  state->revision = description.revision();
  state->cell = std::move(cell);
  state->description = std::move(description);
  return state;
}

StatusOr<std::shared_ptr<const CellState>> CellStore::Next(const std::string& cell_id,
                                                           const CellState& seen, int r,
                                                           const JointTimeline& motion) const {
  const planning::Cell& cell = *seen.cell;
  // The caller found r in an earlier read, possibly of a cell since deleted
  // and created again under the same id.
  if (r < 0 || r >= static_cast<int>(cell.robots().size())) {
    return InvalidArgument("UNKNOWN_CELL_ROBOT",
                           fmt::format("cell '{}' has no robot #{}", cell_id, r));
  }
  v1::TimedMotion described;
  ToProto(motion, cell.robots()[r], &described);
  // With etcd the other replicas build the cell from the description: this
  // one checks and holds the motion as it reads back (times to the
  // nanosecond) too, so that they all agree on the commits that follow.
  // So does a restart from --data-dir.
  std::optional<JointTimeline> read_back;
  if (etcd_ != nullptr || store_ != nullptr) {
    TRAJOPT_ASSIGN_OR_RETURN(read_back,
                             FromProto(described, cell.robots()[r], cell.timeline(r), "motion"));
  }
  const JointTimeline& kept = read_back ? *read_back : motion;
  TRAJOPT_RETURN_IF_ERROR(cell.CheckCommit(r, kept));
  auto next = std::make_shared<CellState>();
  next->revision = seen.revision + 1;
  next->cell = cell.WithMotion(r, kept);
  next->description = seen.description;
  next->description.set_revision(next->revision);
  *next->description.add_motions() = std::move(described);
  return next;
}

StatusOr<std::shared_ptr<const CellState>> CellStore::Create(std::string_view tenant,
                                                             const v1::Cell& wire) {
  TRAJOPT_RETURN_IF_ERROR(CheckIdLength(wire.cell_id(), "cell.cell_id"));
  const std::string cell_id = wire.cell_id().empty() ? RandomId("cell") : wire.cell_id();
  TRAJOPT_ASSIGN_OR_RETURN(std::shared_ptr<const CellState> state, Build(tenant, wire, cell_id));
  const std::string scoped = ScopedKey(tenant, cell_id);
  if (etcd_ != nullptr) {
    const std::string key = etcd_options_.prefix + scoped;
    auto written = etcd_->PutIf(key, 0, {{key, state->description.SerializeAsString()}});
    if (!written.ok()) {
      if (ReasonOf(written.status()) == etcd::kRevisionConflictReason) return CellExists(cell_id);
      return FromEtcd(written.status(), cell_id);
    }
    Remember(scoped, {state, *written, *written});
    return state;
  }
  auto entry = std::make_shared<Entry>();
  entry->state = state;
  std::lock_guard write(write_mu_);
  if (Find(scoped) != nullptr) return CellExists(cell_id);
  if (store_ != nullptr) {
    TRAJOPT_RETURN_IF_ERROR(
        store_->Put(RecordKind::kCell, tenant, cell_id, state->description.SerializeAsString()));
  }
  std::lock_guard lock(mu_);
  cells_.emplace(scoped, std::move(entry));
  return state;
}

std::shared_ptr<CellStore::Entry> CellStore::Find(const std::string& scoped) const {
  std::lock_guard lock(mu_);
  auto it = cells_.find(scoped);
  return it == cells_.end() ? nullptr : it->second;
}

StatusOr<std::shared_ptr<const CellState>> CellStore::Get(std::string_view tenant,
                                                          const std::string& cell_id,
                                                          int64_t expected_revision) const {
  std::shared_ptr<const CellState> state;
  if (etcd_ != nullptr) {
    TRAJOPT_ASSIGN_OR_RETURN(Snapshot snapshot, Read(tenant, cell_id));
    state = std::move(snapshot.state);
  } else {
    const std::shared_ptr<Entry> entry = Find(ScopedKey(tenant, cell_id));
    if (entry == nullptr) return UnknownCell(cell_id);
    std::lock_guard lock(entry->mu);
    state = entry->state;
  }
  if (expected_revision != 0 && expected_revision != state->revision) {
    return Stale(cell_id, expected_revision, state->revision);
  }
  return state;
}

StatusOr<std::vector<v1::CellSummary>> CellStore::List(std::string_view tenant) const {
  std::vector<v1::CellSummary> out;
  const auto summarize = [&out](const v1::Cell& description) {
    v1::CellSummary& summary = out.emplace_back();
    summary.set_cell_id(description.cell_id());
    summary.set_revision(description.revision());
    for (const v1::CellRobot& robot : description.robots()) summary.add_robots(robot.name());
    summary.set_motion_count(description.motions_size());
  };
  const std::string scope = ScopedKey(tenant, "");
  if (etcd_ == nullptr) {
    std::lock_guard lock(mu_);
    for (auto it = cells_.lower_bound(scope); it != cells_.end() && it->first.starts_with(scope);
         ++it) {
      std::shared_ptr<const CellState> state;
      {
        std::lock_guard entry_lock(it->second->mu);
        state = it->second->state;
      }
      summarize(state->description);
    }
    return out;
  }
  auto kvs = etcd_->Get(etcd_options_.prefix + scope, /*prefix=*/true);
  if (!kvs.ok()) return FromEtcd(kvs.status(), "");
  for (const etcd::KeyValue& kv : *kvs) {
    v1::Cell description;
    if (!description.ParseFromString(kv.value)) {
      LogWarn("stored_cell_invalid", {{"key", kv.key}});
      continue;
    }
    summarize(description);
  }
  return out;
}

Status CellStore::Delete(std::string_view tenant, const std::string& cell_id) {
  const std::string scoped = ScopedKey(tenant, cell_id);
  if (etcd_ != nullptr) {
    auto deleted = etcd_->Delete(etcd_options_.prefix + scoped);
    if (!deleted.ok()) return FromEtcd(deleted.status(), cell_id);
    {
      std::lock_guard lock(mu_);
      cells_.erase(scoped);
    }
    return *deleted ? absl::OkStatus() : UnknownCell(cell_id);
  }
  std::lock_guard write(write_mu_);
  if (Find(scoped) == nullptr) return UnknownCell(cell_id);
  if (store_ != nullptr) {
    TRAJOPT_RETURN_IF_ERROR(store_->Remove(RecordKind::kCell, tenant, cell_id));
  }
  std::lock_guard lock(mu_);
  cells_.erase(scoped);
  return absl::OkStatus();
}

StatusOr<std::shared_ptr<const CellState>> CellStore::Commit(std::string_view tenant,
                                                             const std::string& cell_id,
                                                             int64_t expected_revision, int r,
                                                             const JointTimeline& motion) {
  const std::string scoped = ScopedKey(tenant, cell_id);
  if (etcd_ != nullptr) {
    TRAJOPT_ASSIGN_OR_RETURN(const Snapshot seen, Read(tenant, cell_id));
    if (expected_revision != seen.state->revision) {
      return Stale(cell_id, expected_revision, seen.state->revision);
    }
    // The check takes milliseconds, between the read and the conditional
    // write.
    TRAJOPT_ASSIGN_OR_RETURN(std::shared_ptr<const CellState> next,
                             Next(cell_id, *seen.state, r, motion));
    const std::string key = etcd_options_.prefix + scoped;
    auto written =
        etcd_->PutIf(key, seen.mod_revision, {{key, next->description.SerializeAsString()}});
    if (!written.ok()) {
      if (ReasonOf(written.status()) != etcd::kRevisionConflictReason) {
        return FromEtcd(written.status(), cell_id);
      }
      // Another commit, or a delete, came first: say which.
      TRAJOPT_ASSIGN_OR_RETURN(const Snapshot now, Read(tenant, cell_id));
      return LostRace(cell_id, expected_revision, now.state->revision);
    }
    Remember(scoped, {next, seen.create_revision, *written});
    return next;
  }
  const std::shared_ptr<Entry> entry = Find(scoped);
  if (entry == nullptr) return UnknownCell(cell_id);
  std::shared_ptr<const CellState> seen;
  {
    std::lock_guard lock(entry->mu);
    seen = entry->state;
  }
  if (expected_revision != seen->revision) return Stale(cell_id, expected_revision, seen->revision);
  // The check takes milliseconds: against `seen`, without the lock.
  TRAJOPT_ASSIGN_OR_RETURN(std::shared_ptr<const CellState> next, Next(cell_id, *seen, r, motion));
  // Changes hold write_mu_: what is checked here holds until entry->state
  // is swapped, while GetCell and plans go on reading the cell.
  std::lock_guard write(write_mu_);
  {
    std::lock_guard lock(entry->mu);
    // The check holds for `seen` only: another commit since then may be in
    // the way of this one.
    if (entry->state != seen) return LostRace(cell_id, expected_revision, entry->state->revision);
  }
  // Deleted (and perhaps created again) since it was read: a commit to it
  // would bring it back.
  if (const std::shared_ptr<Entry> now = Find(scoped); now != entry) {
    if (now == nullptr) return UnknownCell(cell_id);
    std::lock_guard lock(now->mu);
    return LostRace(cell_id, expected_revision, now->state->revision);
  }
  if (store_ != nullptr) {
    TRAJOPT_RETURN_IF_ERROR(
        store_->Put(RecordKind::kCell, tenant, cell_id, next->description.SerializeAsString()));
  }
  std::lock_guard lock(entry->mu);
  entry->state = next;
  return next;
}

int CellStore::size() const {
  std::lock_guard lock(mu_);
  return static_cast<int>(cells_.size());
}

int CellStore::Restore(DurableStore* store) {
  int restored = 0;
  for (const DurableRecord& record : store->Load(RecordKind::kCell)) {
    auto state = Rebuild(record.tenant, record.id, record.payload, nullptr);
    if (!state.ok()) {
      LogNotRestored("cell_not_restored", record, state.status());
      continue;
    }
    auto entry = std::make_shared<Entry>();
    entry->state = *std::move(state);
    std::lock_guard lock(mu_);
    cells_.emplace(ScopedKey(record.tenant, record.id), std::move(entry));
    ++restored;
  }
  std::lock_guard write(write_mu_);
  store_ = store;
  return restored;
}

// ------------------------------------------------------------------- etcd

StatusOr<CellStore::Snapshot> CellStore::Read(std::string_view tenant,
                                              const std::string& cell_id) const {
  const std::string scoped = ScopedKey(tenant, cell_id);
  auto kvs = etcd_->Get(etcd_options_.prefix + scoped);
  if (!kvs.ok()) return FromEtcd(kvs.status(), cell_id);
  if (kvs->empty()) {
    std::lock_guard lock(mu_);
    cells_.erase(scoped);
    return UnknownCell(cell_id);
  }
  return Load(tenant, cell_id, kvs->front());
}

StatusOr<CellStore::Snapshot> CellStore::Load(std::string_view tenant, const std::string& cell_id,
                                              const etcd::KeyValue& kv) const {
  const std::string scoped = ScopedKey(tenant, cell_id);
  std::shared_ptr<const CellState> base;
  if (const std::shared_ptr<Entry> entry = Find(scoped)) {
    std::lock_guard lock(entry->mu);
    if (entry->create_revision == kv.create_revision) {
      // A revision at least as late as the one read (the watch may have
      // brought a later one since) is as current as the read.
      if (entry->mod_revision >= kv.mod_revision) {
        return Snapshot{entry->state, entry->create_revision, entry->mod_revision};
      }
      base = entry->state;
    }
  }
  TRAJOPT_ASSIGN_OR_RETURN(std::shared_ptr<const CellState> state,
                           Rebuild(tenant, cell_id, kv.value, std::move(base)));
  Snapshot snapshot{std::move(state), kv.create_revision, kv.mod_revision};
  Remember(scoped, snapshot);
  return snapshot;
}

void CellStore::Remember(const std::string& scoped, const Snapshot& snapshot) const {
  std::lock_guard lock(mu_);
  std::shared_ptr<Entry>& entry = cells_[scoped];
  if (entry == nullptr) entry = std::make_shared<Entry>();
  std::lock_guard entry_lock(entry->mu);
  // etcd's revisions only grow, across a delete and a new create too.
  if (snapshot.mod_revision <= entry->mod_revision) return;
  entry->state = snapshot.state;
  entry->create_revision = snapshot.create_revision;
  entry->mod_revision = snapshot.mod_revision;
}

Status CellStore::Sync() {
  int64_t revision = 0;
  auto kvs = etcd_->Get(etcd_options_.prefix, /*prefix=*/true, &revision);
  if (!kvs.ok()) return kvs.status();
  std::set<std::string, std::less<>> stored;
  for (const etcd::KeyValue& kv : *kvs) {
    OnEvent(kv, /*deleted=*/false);
    stored.insert(kv.key.substr(etcd_options_.prefix.size()));
  }
  {
    std::lock_guard lock(mu_);
    std::erase_if(cells_, [&](const auto& item) {
      std::lock_guard entry_lock(item.second->mu);
      return !stored.contains(item.first) && item.second->mod_revision <= revision;
    });
  }
  watch_ = etcd_->WatchPrefix(
      etcd_options_.prefix, revision + 1,
      [this](const etcd::KeyValue& kv, bool deleted) { OnEvent(kv, deleted); },
      [this](const Status& why) {
        LogWarn("cell_watch_ended", {{"error", std::string(why.message())}});
        {
          std::lock_guard lock(resync_mu_);
          watch_ended_ = true;
        }
        resync_wake_.notify_all();
      });
  return absl::OkStatus();
}

void CellStore::OnEvent(const etcd::KeyValue& kv, bool deleted) const {
  const std::string scoped = kv.key.substr(etcd_options_.prefix.size());
  if (deleted) {
    std::lock_guard lock(mu_);
    auto it = cells_.find(scoped);
    if (it == cells_.end()) return;
    const std::shared_ptr<Entry> entry = it->second;
    std::lock_guard entry_lock(entry->mu);
    if (entry->mod_revision < kv.mod_revision) cells_.erase(it);
    return;
  }
  const size_t slash = scoped.find('/');
  if (slash == std::string::npos) {
    LogWarn("stored_cell_invalid", {{"key", kv.key}});
    return;
  }
  const std::string_view tenant = std::string_view(scoped).substr(0, slash);
  const std::string cell_id = scoped.substr(slash + 1);
  if (auto loaded = Load(tenant, cell_id, kv); !loaded.ok()) {
    LogWarn("cell_not_built", {{"key", kv.key}, {"error", std::string(loaded.status().message())}});
  }
}

void CellStore::Resync() {
  std::unique_lock lock(resync_mu_);
  for (;;) {
    resync_wake_.wait(lock, [this] { return stopping_ || watch_ended_; });
    if (stopping_) return;
    watch_ended_ = false;
    lock.unlock();
    watch_.reset();
    const Status synced = Sync();
    lock.lock();
    if (!synced.ok()) {
      LogWarn("cell_resync_failed", {{"error", std::string(synced.message())}});
      watch_ended_ = true;
      resync_wake_.wait_for(lock, std::chrono::seconds(1), [this] { return stopping_; });
    }
  }
}

}  // namespace trajopt::server
