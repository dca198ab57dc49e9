#include "server/durable_store.h"

#include <fcntl.h>
#include <openssl/evp.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <unistd.h>

#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <cerrno>
#include <cstring>
#include <filesystem>
#include <system_error>

#include "server/logging.h"
#include "server/registry.h"
#include "server/status_mapping.h"

namespace trajopt::server {
namespace {

namespace fs = std::filesystem;

constexpr char kMagic[4] = {'T', 'J', 'D', 'R'};
constexpr uint32_t kFormatVersion = 1;
constexpr size_t kHeaderBytes = 4 + 4 + 4 + 4 + 4 + 8;
constexpr size_t kChecksumBytes = 32;
constexpr std::string_view kTempPrefix = "tmp-";
constexpr std::string_view kRecordSuffix = ".rec";

using Digest = std::array<unsigned char, kChecksumBytes>;

Digest Sha256(std::string_view bytes) {
  Digest digest{};
  unsigned int length = 0;
  EVP_Digest(bytes.data(), bytes.size(), digest.data(), &length, EVP_sha256(), nullptr);
  return digest;
}

std::string Hex(const Digest& digest) {
  std::string hex;
  for (const unsigned char byte : digest) hex += fmt::format("{:02x}", byte);
  return hex;
}

std::string FileName(std::string_view tenant, std::string_view id) {
  return fmt::format("{}{}", Hex(Sha256(ScopedKey(tenant, id))), kRecordSuffix);
}

std::string_view KindName(RecordKind kind) {
  switch (kind) {
    case RecordKind::kRobot:
      return "robot";
    case RecordKind::kScene:
      return "scene";
    case RecordKind::kCell:
      return "cell";
  }
  return "record";
}

std::string FolderName(RecordKind kind) { return fmt::format("{}s", KindName(kind)); }

constexpr RecordKind kKinds[] = {RecordKind::kRobot, RecordKind::kScene, RecordKind::kCell};

std::string ErrnoText() { return std::error_code(errno, std::generic_category()).message(); }

void PutU32(std::string* out, uint32_t value) {
  for (int i = 0; i < 4; ++i) out->push_back(static_cast<char>((value >> (8 * i)) & 0xff));
}
void PutU64(std::string* out, uint64_t value) {
  for (int i = 0; i < 8; ++i) out->push_back(static_cast<char>((value >> (8 * i)) & 0xff));
}
uint64_t GetLittleEndian(std::string_view bytes, size_t offset, int size) {
  uint64_t value = 0;
  for (int i = 0; i < size; ++i) {
    value |= uint64_t{static_cast<unsigned char>(bytes[offset + i])} << (8 * i);
  }
  return value;
}

std::string Encode(RecordKind kind, std::string_view tenant, std::string_view id,
                   std::string_view payload) {
  std::string out(kMagic, sizeof(kMagic));
  PutU32(&out, kFormatVersion);
  PutU32(&out, static_cast<uint32_t>(kind));
  PutU32(&out, static_cast<uint32_t>(tenant.size()));
  PutU32(&out, static_cast<uint32_t>(id.size()));
  PutU64(&out, payload.size());
  out.append(tenant).append(id).append(payload);
  const Digest checksum = Sha256(out);
  out.append(reinterpret_cast<const char*>(checksum.data()), checksum.size());
  return out;
}

// The record `bytes` holds, read from the file `name` of the folder of
// `kind`; else why it is not one.
StatusOr<DurableRecord> Decode(RecordKind kind, const std::string& name, std::string_view bytes) {
  const auto bad = [](std::string why) { return absl::DataLossError(std::move(why)); };
  if (bytes.size() < kHeaderBytes + kChecksumBytes) {
    return bad(fmt::format("truncated: {} bytes, a record has at least {}", bytes.size(),
                           kHeaderBytes + kChecksumBytes));
  }
  if (bytes.substr(0, sizeof(kMagic)) != std::string_view(kMagic, sizeof(kMagic))) {
    return bad("not a trajopt data record (no TJDR magic)");
  }
  const uint64_t version = GetLittleEndian(bytes, 4, 4);
  if (version != kFormatVersion) {
    return bad(
        fmt::format("format version {}; this server reads version {}", version, kFormatVersion));
  }
  const uint64_t stored_kind = GetLittleEndian(bytes, 8, 4);
  if (stored_kind != static_cast<uint64_t>(kind)) {
    return bad(fmt::format("a record of kind {} in the {} folder", stored_kind, FolderName(kind)));
  }
  const uint64_t tenant_size = GetLittleEndian(bytes, 12, 4);
  const uint64_t id_size = GetLittleEndian(bytes, 16, 4);
  const uint64_t payload_size = GetLittleEndian(bytes, 20, 8);
  const uint64_t body = bytes.size() - kHeaderBytes - kChecksumBytes;
  // Each size is checked against what the file has before they are added.
  if (tenant_size > body || id_size > body || payload_size > body ||
      tenant_size + id_size + payload_size != body) {
    return bad(
        fmt::format("truncated or padded: the header describes {} + {} + {} bytes of "
                    "tenant, id and payload, the file has {}",
                    tenant_size, id_size, payload_size, body));
  }
  const std::string_view signed_part = bytes.substr(0, bytes.size() - kChecksumBytes);
  const Digest checksum = Sha256(signed_part);
  if (std::memcmp(checksum.data(), bytes.data() + signed_part.size(), kChecksumBytes) != 0) {
    return bad("checksum mismatch: the file was changed or damaged after it was written");
  }
  DurableRecord record;
  record.tenant = std::string(bytes.substr(kHeaderBytes, tenant_size));
  record.id = std::string(bytes.substr(kHeaderBytes + tenant_size, id_size));
  record.payload = std::string(bytes.substr(kHeaderBytes + tenant_size + id_size, payload_size));
  if (FileName(record.tenant, record.id) != name) {
    return bad(fmt::format("holds tenant '{}' id '{}', which belong in {}", record.tenant,
                           record.id, FileName(record.tenant, record.id)));
  }
  return record;
}

// Creates `name` in the folder `dir_fd` (it must not exist), writes `bytes`
// and fsyncs it; "" when done, else what failed.
std::string WriteSynced(int dir_fd, const std::string& name, std::string_view bytes) {
  const int fd = openat(dir_fd, name.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0600);
  if (fd < 0) return "create: " + ErrnoText();
  std::string why;
  size_t written = 0;
  while (written < bytes.size() && why.empty()) {
    const ssize_t n = write(fd, bytes.data() + written, bytes.size() - written);
    if (n < 0 && errno != EINTR) why = "write: " + ErrnoText();
    if (n > 0) written += static_cast<size_t>(n);
  }
  if (why.empty() && fsync(fd) != 0) why = "fsync: " + ErrnoText();
  if (close(fd) != 0 && why.empty()) why = "close: " + ErrnoText();
  if (!why.empty()) unlinkat(dir_fd, name.c_str(), 0);
  return why;
}

std::string TempName(std::string_view name) {
  static std::atomic<uint64_t> counter{0};
  return fmt::format("{}{}-{}", kTempPrefix, ++counter, name);
}

// A Put or Remove that could not be done, logged.
Status WriteFailed(const std::string& file, RecordKind kind, std::string_view id,
                   const std::string& why, std::string_view change) {
  LogWarn("data_write_failed", {{"file", file}, {"id", std::string(id)}, {"why", why}});
  return WithReason(absl::UnavailableError(fmt::format(
                        "the {} '{}' could not be {} on disk ({}: {}); nothing was changed",
                        KindName(kind), id, change, file, why)),
                    "DURABLE_WRITE_FAILED");
}

Status Unusable(const std::string& dir, const std::string& why) {
  return FailedPrecondition("DATA_DIR_UNUSABLE", fmt::format("--data-dir '{}' {}", dir, why));
}

// The whole file, or why it cannot be read.
StatusOr<std::string> ReadFile(const std::string& path) {
  const int fd = open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) return absl::DataLossError("cannot be opened: " + ErrnoText());
  std::string bytes;
  char buffer[1 << 16];
  for (;;) {
    const ssize_t n = read(fd, buffer, sizeof(buffer));
    if (n == 0) break;
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) {
      const std::string why = "cannot be read: " + ErrnoText();
      close(fd);
      return absl::DataLossError(why);
    }
    bytes.append(buffer, static_cast<size_t>(n));
  }
  close(fd);
  return bytes;
}

}  // namespace

void LogNotRestored(const std::string& event, const DurableRecord& record, const Status& why) {
  LogWarn(event, {{"file", record.file},
                  {"tenant", record.tenant},
                  {"id", record.id},
                  {"reason", ReasonOrDefault(why)},
                  {"error", std::string(why.message())}});
}

StatusOr<std::unique_ptr<DurableStore>> DurableStore::Open(const std::string& dir) {
  if (dir.empty()) return Unusable(dir, "is empty");
  std::error_code error;
  if (fs::exists(dir, error) && !fs::is_directory(dir, error)) {
    return Unusable(dir, "is not a folder");
  }
  fs::create_directories(dir, error);
  if (error) return Unusable(dir, "cannot be created: " + error.message());
  std::unique_ptr<DurableStore> store(new DurableStore());
  store->dir_ = dir;
  const std::string lock = (fs::path(dir) / "lock").string();
  store->lock_fd_ = open(lock.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0600);
  if (store->lock_fd_ < 0) {
    return Unusable(dir, fmt::format("is not writable: {}: {}", lock, ErrnoText()));
  }
  if (flock(store->lock_fd_, LOCK_EX | LOCK_NB) != 0) {
    return Unusable(dir, errno == EWOULDBLOCK
                             ? "is in use by another trajopt-server (its lock file is held)"
                             : fmt::format("cannot be locked: {}", ErrnoText()));
  }
  for (const RecordKind kind : kKinds) {
    const std::string folder = store->folder(kind);
    fs::create_directories(folder, error);
    if (error) return Unusable(dir, fmt::format("cannot hold {}: {}", folder, error.message()));
    const int fd = open(folder.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
    if (fd < 0) return Unusable(dir, fmt::format("cannot open {}: {}", folder, ErrnoText()));
    store->folder_fds_[static_cast<int>(kind) - 1] = fd;
    for (const auto& entry : fs::directory_iterator(folder, error)) {
      const std::string name = entry.path().filename().string();
      if (!name.starts_with(kTempPrefix)) continue;
      // Written by a server that died before the rename: never acknowledged.
      unlinkat(fd, name.c_str(), 0);
      LogInfo("data_temp_file_removed", {{"file", entry.path().string()}});
    }
    if (error) return Unusable(dir, fmt::format("cannot list {}: {}", folder, error.message()));
    const std::string probe = TempName("probe");
    std::string why = WriteSynced(fd, probe, "probe");
    if (why.empty() && unlinkat(fd, probe.c_str(), 0) != 0) why = "unlink: " + ErrnoText();
    if (why.empty() && fsync(fd) != 0) why = "fsync: " + ErrnoText();
    if (!why.empty()) {
      return Unusable(dir, fmt::format("is not writable: {} in {}", why, folder));
    }
  }
  return store;
}

DurableStore::~DurableStore() {
  for (const int fd : folder_fds_) {
    if (fd >= 0) close(fd);
  }
  if (lock_fd_ >= 0) close(lock_fd_);  // releases the flock
}

int DurableStore::folder_fd(RecordKind kind) const {
  return folder_fds_[static_cast<int>(kind) - 1];
}

std::string DurableStore::folder(RecordKind kind) const {
  return (fs::path(dir_) / FolderName(kind)).string();
}

Status DurableStore::Put(RecordKind kind, std::string_view tenant, std::string_view id,
                         std::string_view payload) {
  const std::string name = FileName(tenant, id);
  const std::string temp = TempName(name);
  const int fd = folder_fd(kind);
  std::string why = WriteSynced(fd, temp, Encode(kind, tenant, id, payload));
  if (why.empty() && renameat(fd, temp.c_str(), fd, name.c_str()) != 0) {
    why = "rename: " + ErrnoText();
    unlinkat(fd, temp.c_str(), 0);
  }
  if (why.empty() && fsync(fd) != 0) why = "fsync of the folder: " + ErrnoText();
  if (why.empty()) return absl::OkStatus();
  return WriteFailed((fs::path(folder(kind)) / name).string(), kind, id, why, "written");
}

Status DurableStore::Remove(RecordKind kind, std::string_view tenant, std::string_view id) {
  const std::string name = FileName(tenant, id);
  const int fd = folder_fd(kind);
  std::string why;
  if (unlinkat(fd, name.c_str(), 0) != 0 && errno != ENOENT) why = "unlink: " + ErrnoText();
  if (why.empty() && fsync(fd) != 0) why = "fsync of the folder: " + ErrnoText();
  if (why.empty()) return absl::OkStatus();
  return WriteFailed((fs::path(folder(kind)) / name).string(), kind, id, why, "deleted");
}

std::vector<DurableRecord> DurableStore::Load(RecordKind kind) const {
  const std::string dir = folder(kind);
  std::vector<fs::path> files;
  std::error_code error;
  for (const auto& entry : fs::directory_iterator(dir, error)) files.push_back(entry.path());
  if (error) LogWarn("data_folder_unreadable", {{"folder", dir}, {"why", error.message()}});
  std::sort(files.begin(), files.end());
  std::vector<DurableRecord> records;
  for (const fs::path& path : files) {
    const std::string name = path.filename().string();
    const auto skip = [&path](const std::string& why) {
      LogWarn("data_file_skipped", {{"file", path.string()}, {"why", why}});
    };
    if (!name.ends_with(kRecordSuffix) ||
        name.size() != 2 * kChecksumBytes + kRecordSuffix.size()) {
      skip("not a record file name (64 hex digits, then .rec)");
      continue;
    }
    StatusOr<std::string> bytes = ReadFile(path.string());
    if (!bytes.ok()) {
      skip(std::string(bytes.status().message()));
      continue;
    }
    StatusOr<DurableRecord> record = Decode(kind, name, *bytes);
    if (!record.ok()) {
      skip(std::string(record.status().message()));
      continue;
    }
    record->file = path.string();
    records.push_back(*std::move(record));
  }
  return records;
}

}  // namespace trajopt::server
