#pragma once
// --data-dir: the robots, scenes and (without --etcd) cells a server holds,
// one file each, so that a restart restores them. A file is written whole
// or not at all: the record goes to a temporary file in the same folder,
// which is fsynced and renamed over the old one, and the folder is fsynced
// so the rename itself survives a crash; a delete unlinks the file and
// fsyncs the folder. Put and Remove return once that is done, and the
// registries acknowledge a change only after they returned.
//
// DIR/robots/, DIR/scenes/, DIR/cells/ hold one file per item, named by
// the SHA-256 of its key ("TENANT/ID", server/registry.h) so that any id
// makes a valid file name, and "tmp-..." while being written. A record is
//
//   "TJDR"  u32 format version (1)  u32 kind (1 robot, 2 scene, 3 cell)
//   u32 tenant size  u32 id size  u64 payload size  (little-endian)
//   tenant  id  payload  SHA-256 of everything before it (32 bytes)
//
// the payload being a RegisterRobotRequest (the bytes the robot was loaded
// from), a Scene (with its id and version) or a Cell (its description with
// every committed motion). DIR/lock is flock()ed by the server using DIR.

#include <cstdint>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "engine/common/status.h"

namespace trajopt::server {

enum class RecordKind { kRobot = 1, kScene = 2, kCell = 3 };

struct DurableRecord {
  std::string file;  // its path, for the log
  std::string tenant;
  std::string id;
  std::string payload;
};

// Logs `event` (robot_not_restored, ...) for a record that verified but
// could not be rebuilt: its file, tenant, id and `why`.
void LogNotRestored(const std::string& event, const DurableRecord& record, const Status& why);

class DurableStore {
 public:
  // Creates `dir` and its folders when missing, takes its lock, checks a
  // file can be written and synced there, and removes the temporary files
  // a crash left behind. FAILED_PRECONDITION DATA_DIR_UNUSABLE naming the
  // path and why (not a folder, not writable, in use by another server).
  static StatusOr<std::unique_ptr<DurableStore>> Open(const std::string& dir);
  ~DurableStore();
  DurableStore(const DurableStore&) = delete;
  DurableStore& operator=(const DurableStore&) = delete;

  // Makes `payload` the record of (kind, tenant, id), durably. UNAVAILABLE
  // DURABLE_WRITE_FAILED (logged too) when a step fails: the change must
  // then not be acknowledged. The file holds the old record, except when
  // only the folder's fsync failed, after which a crash may leave either.
  Status Put(RecordKind kind, std::string_view tenant, std::string_view id,
             std::string_view payload);
  // Deletes the record of (kind, tenant, id), durably; one that is not on
  // disk is no error. DURABLE_WRITE_FAILED as for Put.
  Status Remove(RecordKind kind, std::string_view tenant, std::string_view id);
  // Every record of `kind` that verifies (size, format version, kind,
  // checksum, and the file named by its key), in file name order. The
  // others are logged (data_file_skipped, with the file and why) and left
  // where they are for whoever looks into it; a later Put of the same key
  // replaces them.
  std::vector<DurableRecord> Load(RecordKind kind) const;

  const std::string& dir() const { return dir_; }

 private:
  DurableStore() = default;
  int folder_fd(RecordKind kind) const;
  std::string folder(RecordKind kind) const;

  std::string dir_;
  int lock_fd_ = -1;
  int folder_fds_[3] = {-1, -1, -1};  // robots/, scenes/, cells/ (O_DIRECTORY)
};

}  // namespace trajopt::server
