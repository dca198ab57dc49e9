#pragma once
// The multi-robot cells a server holds: in its memory (one replica), or in
// etcd, shared by every replica started with the same --etcd. A cell's state
// is immutable and replaced whole on every commit (planning::Cell shares its
// robots and prepared scenes between revisions), so a plan keeps the
// revision it read while commits go on. Commits are compare-and-swap on the
// revision: the collision check runs outside any lock against the revision
// the caller names, and the swap only sees that revision is still current
// (in process: under the cell's lock; with etcd: a transaction conditioned
// on the key's mod_revision, so of two replicas racing exactly one wins).
//
// A state is rebuilt from its description alone (the robots with resolved
// starts, the objects, and every committed motion in full): with etcd that
// description is the value of the key <prefix><tenant>/<cell_id>, and a
// commit appends its motion to it. Every Get (the snapshot that plans and commits
// start from) is a linearizable etcd read; the cell built here is reused when
// the key's mod_revision is the one it was built from, and otherwise extended
// by the motions it lacks or built anew. A watch on the prefix builds the
// cells other replicas change before they are asked for; it only saves time,
// the read is what makes a snapshot current. While etcd cannot be reached
// every call but size() is UNAVAILABLE ETCD_UNAVAILABLE: nothing is served
// from what this replica built earlier.
//
// In process, with --data-dir (Restore), every create, commit and delete is
// written to a DurableStore, as that same description, before it returns,
// and a restart rebuilds the cells from it as a replica does from etcd.

#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <string_view>
#include <thread>
#include <vector>

#include "engine/common/joint_timeline.h"
#include "engine/common/status.h"
#include "engine/planning/cell.h"
#include "server/etcd_client.h"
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

// Where cells live when replicas share them (ServerOptions::etcd).
struct EtcdCellOptions {
  std::string endpoints;  // --etcd: comma-separated http://host:port; empty: in process
  // --etcd-prefix: a cell is the key prefix + "TENANT/CELL_ID" (TENANT empty
  // without --tokens). Replicas that share cells name the same one.
  std::string prefix = "/trajopt/cells/";
  // Bounds every etcd call (connecting included): while etcd is down, how
  // long a cell call waits before it answers UNAVAILABLE.
  std::chrono::milliseconds timeout{1000};
};

class CellStore {
 public:
  // Cells in this process only.
  CellStore(const RobotRegistry* robots, const SceneRegistry* scenes)
      : robots_(robots), scenes_(scenes) {}
  // Cells in etcd. Connects, builds every stored cell whose robots are
  // registered here (register them first: the others are built when asked
  // for) and starts the watch. UNAVAILABLE ETCD_UNAVAILABLE when etcd does
  // not answer within options.timeout, INVALID_ARGUMENT ETCD_BAD_ENDPOINT.
  static StatusOr<std::unique_ptr<CellStore>> Connect(const RobotRegistry* robots,
                                                      const SceneRegistry* scenes,
                                                      const EtcdCellOptions& options);
  ~CellStore();
  CellStore(const CellStore&) = delete;
  CellStore& operator=(const CellStore&) = delete;

  // Every call below is for one tenant's cells ("" without --tokens;
  // server/registry.h), and may, with etcd, also fail with etcd's errors
  // (server/etcd_client.h): UNAVAILABLE ETCD_UNAVAILABLE while it cannot be
  // reached (for Create, Delete and Commit the write may then have been
  // applied: read the cell to find out). A stored cell naming a robot not
  // registered on this replica is FAILED_PRECONDITION
  // CELL_ROBOT_NOT_REGISTERED; one this replica cannot read is INTERNAL
  // STORED_CELL_INVALID.

  // Builds `cell` at revision 1 (its revision and motions are ignored; an
  // empty cell_id gets a random one). Errors name CreateCellRequest fields:
  // ID_TOO_LONG, UNKNOWN_ROBOT (NOT_FOUND), the scene objects' and the
  // conversions' errors, Cell::Create's (EMPTY_CELL, INVALID_ROBOT_NAME,
  // DUPLICATE_ROBOT_NAME, OUTSIDE_JOINT_LIMITS, START_IN_COLLISION, ...),
  // CELL_EXISTS (ALREADY_EXISTS) when the id is taken.
  StatusOr<std::shared_ptr<const CellState>> Create(std::string_view tenant, const v1::Cell& cell);
  // The cell's current revision when expected_revision is 0, else that
  // revision if it is the current one. NOT_FOUND UNKNOWN_CELL naming
  // "cell_id", ABORTED CELL_REVISION_STALE naming "expected_revision".
  StatusOr<std::shared_ptr<const CellState>> Get(std::string_view tenant,
                                                 const std::string& cell_id,
                                                 int64_t expected_revision) const;
  // The tenant's cells, in cell_id order.
  StatusOr<std::vector<v1::CellSummary>> List(std::string_view tenant) const;
  // NOT_FOUND UNKNOWN_CELL naming "cell_id" when there is no such cell.
  Status Delete(std::string_view tenant, const std::string& cell_id);
  // Commits `motion` (absolute times, full configurations) for robot r if
  // the cell is at expected_revision (0 never is) and Cell::CheckCommit
  // accepts it; of commits racing on one revision exactly one wins, the
  // others are CELL_REVISION_STALE. Returns the new revision. CheckCommit's
  // errors come as it makes them (field "motion"). With etcd the motion is
  // checked and kept as the description holds it (times to the nanosecond),
  // so that every replica holds the same cell; RESOURCE_EXHAUSTED
  // CELL_TOO_LARGE when etcd refuses the description for its size
  // (--max-request-bytes).
  StatusOr<std::shared_ptr<const CellState>> Commit(std::string_view tenant,
                                                    const std::string& cell_id,
                                                    int64_t expected_revision, int r,
                                                    const JointTimeline& motion);
  // The cells built in this process (with etcd: those cached here).
  int size() const;

  // In process only. Builds the cells `store` holds, each under its tenant
  // from its description as a replica builds one from etcd (one that fails,
  // e.g. placing a robot that is gone, is logged, cell_not_restored, and
  // skipped), and from then on writes every create, commit and delete to
  // `store` before it returns. Call once, before serving, after the robots'
  // and scenes' Restore. Returns the cells restored.
  int Restore(DurableStore* store);

 private:
  struct Entry {
    mutable std::mutex mu;  // guards the fields below
    std::shared_ptr<const CellState> state;
    // With etcd, the key's revisions `state` was built from (0 in process):
    // its create_revision tells it from a cell deleted and created again
    // under the same id, its mod_revision from the cell's later revisions.
    int64_t create_revision = 0;
    int64_t mod_revision = 0;
  };
  // A cell as etcd has it now.
  struct Snapshot {
    std::shared_ptr<const CellState> state;
    int64_t create_revision = 0;
    int64_t mod_revision = 0;
  };

  // By ScopedKey(tenant, cell_id), "TENANT/CELL_ID" (tenant names have no
  // '/'); in etcd the prefix and then that.
  std::shared_ptr<Entry> Find(const std::string& scoped) const;
  // The validation and conversion of Create: the cell `wire` describes,
  // without its motions, at revision 1.
  StatusOr<std::shared_ptr<CellState>> Build(std::string_view tenant, const v1::Cell& wire,
                                             const std::string& cell_id) const;
  // The state a stored description describes, extending `base` (the same
  // cell at an earlier revision, or null) by the motions it lacks.
  StatusOr<std::shared_ptr<const CellState>> Rebuild(std::string_view tenant,
                                                     const std::string& cell_id,
                                                     const std::string& value,
                                                     std::shared_ptr<const CellState> base) const;
  // `seen` with `motion` committed for robot r, if CheckCommit accepts it.
  StatusOr<std::shared_ptr<const CellState>> Next(const std::string& cell_id, const CellState& seen,
                                                  int r, const JointTimeline& motion) const;

  // With etcd only. The linearizable read every snapshot comes from.
  StatusOr<Snapshot> Read(std::string_view tenant, const std::string& cell_id) const;
  // The state of `kv`, reusing or extending what this replica built.
  StatusOr<Snapshot> Load(std::string_view tenant, const std::string& cell_id,
                          const etcd::KeyValue& kv) const;
  // Keeps `snapshot` unless a later revision of the cell is kept already.
  void Remember(const std::string& scoped, const Snapshot& snapshot) const;
  // Builds every stored cell, drops those gone, and watches from there on.
  Status Sync();
  // The cell a key under the prefix holds: Load's, or forgetting it.
  void OnEvent(const etcd::KeyValue& kv, bool deleted) const;
  // Restarts the watch after etcd ended it (e.g. its revision was compacted).
  void Resync();

  const RobotRegistry* robots_;
  const SceneRegistry* scenes_;
  // In process, --data-dir; null: memory only. Every change holds write_mu_
  // across its write, so that files and cells change in the same order.
  DurableStore* store_ = nullptr;
  std::mutex write_mu_;
  mutable std::mutex mu_;  // guards the map, never held while a cell is built or checked
  // In process, the cells; with etcd, the cells built here; by ScopedKey.
  mutable std::map<std::string, std::shared_ptr<Entry>, std::less<>> cells_;

  EtcdCellOptions etcd_options_;
  std::unique_ptr<etcd::Client> etcd_;
  std::unique_ptr<etcd::Watch> watch_;  // Sync's, on one thread at a time
  std::mutex resync_mu_;                // guards the two flags below
  std::condition_variable resync_wake_;
  bool watch_ended_ = false;
  bool stopping_ = false;
  std::thread resync_thread_;
};

}  // namespace trajopt::server
