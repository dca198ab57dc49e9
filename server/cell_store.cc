#include "server/cell_store.h"

#include <fmt/format.h>

#include <optional>
#include <utility>

#include "server/convert.h"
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

StatusOr<std::shared_ptr<const CellState>> CellStore::Create(const v1::Cell& wire) {
  TRAJOPT_RETURN_IF_ERROR(CheckIdLength(wire.cell_id(), "cell.cell_id"));
  auto state = std::make_shared<CellState>();
  state->revision = 1;
  v1::Cell& description = state->description;
  description.set_cell_id(wire.cell_id().empty() ? RandomId("cell") : wire.cell_id());
  description.set_revision(state->revision);
  std::vector<planning::CellRobot> robots;
  for (int i = 0; i < wire.robots_size(); ++i) {
    const v1::CellRobot& robot = wire.robots(i);
    const std::string field = fmt::format("cell.robots[{}]", i);
    TRAJOPT_ASSIGN_OR_RETURN(std::shared_ptr<const RegisteredRobot> registered,
                             robots_->Get(robot.robot_id(), field + ".robot_id"));
    TRAJOPT_ASSIGN_OR_RETURN(planning::CellRobot placed,
                             FromProto(robot, registered->geometry, field));
    v1::CellRobot* described = description.add_robots();
    *described = robot;
    described->clear_start();
    ToProto(*placed.geometry->model, placed.start, described->mutable_start());
    robots.push_back(std::move(placed));
  }
  TRAJOPT_ASSIGN_OR_RETURN(collision::Scene scene,
                           scenes_->ToWorld(v1::SceneFrame(), wire.objects(), "cell."));
  *description.mutable_objects() = wire.objects();
  auto cell = planning::Cell::Create(std::move(robots), scene);
  if (!cell.ok()) return WithField(cell.status(), CreateCellField(cell.status()));
  state->cell = *std::move(cell);

  auto entry = std::make_shared<Entry>();
  entry->state = state;
  std::lock_guard lock(mu_);
  if (!cells_.try_emplace(description.cell_id(), std::move(entry)).second) {
    return WithField(AlreadyExists("CELL_EXISTS", fmt::format("cell.cell_id: cell '{}' exists",
                                                              description.cell_id())),
                     "cell.cell_id");
  }
  return state;
}

std::shared_ptr<CellStore::Entry> CellStore::Find(const std::string& cell_id) const {
  std::lock_guard lock(mu_);
  auto it = cells_.find(cell_id);
  return it == cells_.end() ? nullptr : it->second;
}

StatusOr<std::shared_ptr<const CellState>> CellStore::Get(const std::string& cell_id,
                                                          int64_t expected_revision) const {
  const std::shared_ptr<Entry> entry = Find(cell_id);
  if (entry == nullptr) return UnknownCell(cell_id);
  std::shared_ptr<const CellState> state;
  {
    std::lock_guard lock(entry->mu);
    state = entry->state;
  }
  if (expected_revision != 0 && expected_revision != state->revision) {
    return Stale(cell_id, expected_revision, state->revision);
  }
  return state;
}

std::vector<v1::CellSummary> CellStore::List() const {
  std::vector<v1::CellSummary> out;
  std::lock_guard lock(mu_);
  for (const auto& [id, entry] : cells_) {
    std::shared_ptr<const CellState> state;
    {
      std::lock_guard entry_lock(entry->mu);
      state = entry->state;
    }
    v1::CellSummary& summary = out.emplace_back();
    summary.set_cell_id(id);
    summary.set_revision(state->revision);
    for (const v1::CellRobot& robot : state->description.robots()) summary.add_robots(robot.name());
    summary.set_motion_count(state->description.motions_size());
  }
  return out;
}

Status CellStore::Delete(const std::string& cell_id) {
  std::lock_guard lock(mu_);
  if (cells_.erase(cell_id) == 0) return UnknownCell(cell_id);
  return absl::OkStatus();
}

StatusOr<std::shared_ptr<const CellState>> CellStore::Commit(const std::string& cell_id,
                                                             int64_t expected_revision, int r,
                                                             const JointTimeline& motion) {
  const std::shared_ptr<Entry> entry = Find(cell_id);
  if (entry == nullptr) return UnknownCell(cell_id);
  std::shared_ptr<const CellState> seen;
  {
    std::lock_guard lock(entry->mu);
    seen = entry->state;
  }
  if (expected_revision != seen->revision) return Stale(cell_id, expected_revision, seen->revision);
  const planning::Cell& cell = *seen->cell;
  // The caller found r in an earlier read, possibly of a cell since deleted
  // and created again under the same id.
  if (r < 0 || r >= static_cast<int>(cell.robots().size())) {
    return InvalidArgument("UNKNOWN_CELL_ROBOT",
                           fmt::format("cell '{}' has no robot #{}", cell_id, r));
  }
  // The check takes milliseconds: against `seen`, without the lock.
  TRAJOPT_RETURN_IF_ERROR(cell.CheckCommit(r, motion));
  auto next = std::make_shared<CellState>();
  next->revision = seen->revision + 1;
  next->cell = cell.WithMotion(r, motion);
  next->description = seen->description;
  next->description.set_revision(next->revision);
  ToProto(motion, cell.robots()[r], next->description.add_motions());
  std::lock_guard lock(entry->mu);
  // The check holds for `seen` only: another commit since then may be in
  // the way of this one.
  if (entry->state != seen) return Stale(cell_id, expected_revision, entry->state->revision);
  entry->state = next;
  return next;
}

int CellStore::size() const {
  std::lock_guard lock(mu_);
  return static_cast<int>(cells_.size());
}

}  // namespace trajopt::server
