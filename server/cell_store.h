#pragma once
// The multi-robot cells a server holds. A cell's state is immutable and
// replaced whole on every commit (planning::Cell shares its robots and
// prepared scenes between revisions), so a plan keeps the revision it read
// while commits go on. Commits are compare-and-swap on the revision: the
// collision check runs outside any lock against the revision the caller
// names, and the swap takes the cell's lock only to see that revision is
// still current.
//
// The interface is what the services need and no more, so that the cells can
// move to a store replicas share (etcd): a state is rebuilt from its
// description alone (the robots with resolved starts, the objects, and
// every committed motion in full).

#include <cstdint>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <string_view>
#include <vector>

#include "engine/common/joint_timeline.h"
#include "engine/common/status.h"
#include "engine/planning/cell.h"
#include "server/registry.h"
#include "trajopt/v1/trajopt.pb.h"

namespace trajopt::server {

// One revision of a cell.
struct CellState {
  int64_t revision = 0;
  std::shared_ptr<const planning::Cell> cell;
  // What GetCell returns: id, revision, robots (each start naming every
  // joint), objects, and the motions in commit order (every joint named).
  v1::Cell description;
};

// The index of the robot called `name` in `cell`; INVALID_ARGUMENT
// UNKNOWN_CELL_ROBOT naming `field` when it has none.
StatusOr<int> FindCellRobot(const planning::Cell& cell, const std::string& name,
                            std::string_view field);

class CellStore {
 public:
  CellStore(const RobotRegistry* robots, const SceneRegistry* scenes)
      : robots_(robots), scenes_(scenes) {}

  // Builds `cell` at revision 1 (its revision and motions are ignored; an
  // empty cell_id gets a random one). Errors name CreateCellRequest fields:
  // ID_TOO_LONG, UNKNOWN_ROBOT (NOT_FOUND), the scene objects' and the
  // conversions' errors, Cell::Create's (EMPTY_CELL, INVALID_ROBOT_NAME,
  // DUPLICATE_ROBOT_NAME, OUTSIDE_JOINT_LIMITS, START_IN_COLLISION, ...),
  // CELL_EXISTS (ALREADY_EXISTS) when the id is taken.
  StatusOr<std::shared_ptr<const CellState>> Create(const v1::Cell& cell);
  // The cell's current revision when expected_revision is 0, else that
  // revision if it is the current one. NOT_FOUND UNKNOWN_CELL naming
  // "cell_id", ABORTED CELL_REVISION_STALE naming "expected_revision".
  StatusOr<std::shared_ptr<const CellState>> Get(const std::string& cell_id,
                                                 int64_t expected_revision) const;
  std::vector<v1::CellSummary> List() const;
  // NOT_FOUND UNKNOWN_CELL naming "cell_id" when there is no such cell.
  Status Delete(const std::string& cell_id);
  // Commits `motion` (absolute times, full configurations) for robot r if
  // the cell is at expected_revision (0 never is) and Cell::CheckCommit
  // accepts it; of commits racing on one revision exactly one wins, the
  // others are CELL_REVISION_STALE. Returns the new revision. CheckCommit's
  // errors come as it makes them (field "motion").
  StatusOr<std::shared_ptr<const CellState>> Commit(const std::string& cell_id,
                                                    int64_t expected_revision, int r,
                                                    const JointTimeline& motion);
  int size() const;

 private:
  struct Entry {
    mutable std::mutex mu;  // guards `state`
    std::shared_ptr<const CellState> state;
  };
  std::shared_ptr<Entry> Find(const std::string& cell_id) const;

  const RobotRegistry* robots_;
  const SceneRegistry* scenes_;
  mutable std::mutex mu_;  // guards the map, never held while a cell is built or checked
  std::map<std::string, std::shared_ptr<Entry>, std::less<>> cells_;
};

}  // namespace trajopt::server
