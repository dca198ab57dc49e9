#include "server/mesh_sandbox.h"

#include <fcntl.h>
#include <poll.h>
#include <seccomp.h>
#include <signal.h>
#include <sys/mman.h>
#include <sys/prctl.h>
#include <sys/resource.h>
#include <sys/signalfd.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <memory>
#include <new>
#include <semaphore>
#include <string>
#include <string_view>
#include <vector>

#include <fmt/format.h>

namespace trajopt::server {
namespace {

using Clock = std::chrono::steady_clock;

// The child's answer on the pipe, in host byte order (the reader is the
// writer's parent): a tag byte, then for kTriangles the vertex and triangle
// counts (uint64) and their coordinates (double) and indices (int32), for
// kError the message.
constexpr char kTriangles = 'T';
constexpr char kError = 'E';

template <typename T>
void Append(std::string* out, const T& value) {
  out->append(reinterpret_cast<const char*>(&value), sizeof(T));
}

std::string Encode(const StatusOr<TriangleMesh>& parsed) {
  std::string out;
  if (!parsed.ok()) {
    out.push_back(kError);
    const absl::string_view message = parsed.status().message();
    out.append(message.data(), message.size());
    return out;
  }
  out.push_back(kTriangles);
  Append(&out, static_cast<uint64_t>(parsed->vertices.size()));
  Append(&out, static_cast<uint64_t>(parsed->triangles.size()));
  for (const auto& v : parsed->vertices) {
    for (int i = 0; i < 3; ++i) Append(&out, v[i]);
  }
  for (const auto& t : parsed->triangles) {
    for (int i : t) Append(&out, static_cast<int32_t>(i));
  }
  return out;
}

Status ParseError(std::string_view uri, std::string_view cause) {
  return InvalidArgument("MESH_PARSE_ERROR",
                         fmt::format("{}: cannot read the mesh: {}", uri, cause));
}

// The answer is checked as untrusted input: the child ran assimp on hostile
// bytes, so its memory may be anything.
StatusOr<TriangleMesh> Decode(std::string_view in, std::string_view uri) {
  const Status malformed = ParseError(uri, "the parser's answer is malformed");
  if (in.empty()) return malformed;
  if (in[0] == kError) return InvalidArgument("MESH_PARSE_ERROR", in.substr(1));
  if (in[0] != kTriangles) return malformed;
  size_t at = 1;
  auto read = [&](auto* value) {
    if (in.size() - at < sizeof(*value)) return false;
    std::memcpy(value, in.data() + at, sizeof(*value));
    at += sizeof(*value);
    return true;
  };
  uint64_t num_vertices = 0, num_triangles = 0;
  if (!read(&num_vertices) || !read(&num_triangles)) return malformed;
  const uint64_t rest = in.size() - at;
  if (num_vertices > rest / 24 || num_triangles > rest / 12 ||
      num_vertices * 24 + num_triangles * 12 != rest) {
    return malformed;
  }
  TriangleMesh mesh;
  mesh.vertices.resize(num_vertices);
  for (auto& v : mesh.vertices) {
    for (int i = 0; i < 3; ++i) read(&v[i]);
  }
  mesh.triangles.resize(num_triangles);
  for (auto& t : mesh.triangles) {
    for (int& i : t) {
      int32_t index = 0;
      read(&index);
      if (index < 0 || static_cast<uint64_t>(index) >= num_vertices) return malformed;
      i = index;
    }
  }
  return mesh;
}

Status ParserUnavailable(std::string_view uri, int error) {
  return WithReason(absl::UnavailableError(fmt::format("{}: cannot start the mesh parser: {}", uri,
                                                       std::strerror(error))),
                    "MESH_PARSER_UNAVAILABLE");
}

// The address space mapped now, in bytes (/proc/self/statm counts pages);
// 0 when it cannot be read.
int64_t MappedBytes() {
  FILE* statm = std::fopen("/proc/self/statm", "r");
  long long pages = 0;
  if (statm != nullptr) {
    if (std::fscanf(statm, "%lld", &pages) != 1) pages = 0;
    std::fclose(statm);
  }
  return pages * sysconf(_SC_PAGESIZE);
}

// Writes `answer` to `fd` and ends the child.
[[noreturn]] void Answer(int fd, std::string_view answer) {
  for (size_t done = 0; done < answer.size();) {
    const ssize_t n = write(fd, answer.data() + done, answer.size() - done);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) _exit(3);
    done += static_cast<size_t>(n);
  }
  _exit(0);
}

// The child's answer once an allocation fails at the memory limit, composed
// before parsing starts (no memory is left to compose it then). The child
// runs one thread, so plain globals serve operator new's handler.
int g_answer_fd = -1;
std::string* g_out_of_memory_answer = nullptr;
[[noreturn]] void AnswerOutOfMemory() { Answer(g_answer_fd, *g_out_of_memory_answer); }

// System calls that name a path, make a connection, start a program or
// signal a thread. The
// child answers each with EACCES once confined; it needs none of them, since
// its input is in memory and its one output is the pipe it inherited.
constexpr int kDeniedSyscalls[] = {
    SCMP_SYS(open),       SCMP_SYS(openat),        SCMP_SYS(openat2),
    SCMP_SYS(creat),      SCMP_SYS(open_by_handle_at), SCMP_SYS(name_to_handle_at),
    SCMP_SYS(stat),       SCMP_SYS(lstat),         SCMP_SYS(newfstatat),
    SCMP_SYS(statx),      SCMP_SYS(access),        SCMP_SYS(faccessat),
    SCMP_SYS(faccessat2), SCMP_SYS(readlink),      SCMP_SYS(readlinkat),
    SCMP_SYS(statfs),     SCMP_SYS(getdents),      SCMP_SYS(getdents64),
    SCMP_SYS(chdir),      SCMP_SYS(fchdir),        SCMP_SYS(chroot),
    SCMP_SYS(mkdir),      SCMP_SYS(mkdirat),       SCMP_SYS(mknod),
    SCMP_SYS(mknodat),    SCMP_SYS(unlink),        SCMP_SYS(unlinkat),
    SCMP_SYS(rmdir),      SCMP_SYS(rename),        SCMP_SYS(renameat),
    SCMP_SYS(renameat2),  SCMP_SYS(link),          SCMP_SYS(linkat),
    SCMP_SYS(symlink),    SCMP_SYS(symlinkat),     SCMP_SYS(truncate),
    SCMP_SYS(chmod),      SCMP_SYS(fchmodat),      SCMP_SYS(chown),
    SCMP_SYS(lchown),     SCMP_SYS(fchownat),      SCMP_SYS(utimensat),
    SCMP_SYS(mount),      SCMP_SYS(umount2),       SCMP_SYS(socket),
    SCMP_SYS(socketpair), SCMP_SYS(connect),       SCMP_SYS(bind),
    SCMP_SYS(accept),     SCMP_SYS(accept4),       SCMP_SYS(sendto),
    SCMP_SYS(sendmsg),    SCMP_SYS(recvfrom),      SCMP_SYS(recvmsg),
    SCMP_SYS(execve),     SCMP_SYS(execveat),      SCMP_SYS(fork),
    SCMP_SYS(vfork),      SCMP_SYS(clone),         SCMP_SYS(clone3),
    SCMP_SYS(ptrace),     SCMP_SYS(process_vm_readv), SCMP_SYS(process_vm_writev),
    SCMP_SYS(tkill),
    SCMP_SYS(io_uring_setup), SCMP_SYS(memfd_create), SCMP_SYS(pidfd_open),
};

// Confines the child to the memory it has and the pipe `out_fd`: every
// other inherited descriptor (the server's listening and client sockets, its
// files) is closed, and a seccomp filter refuses the calls above. Seccomp
// works on every kernel this runs on and needs no privilege once
// no_new_privs is set; Landlock would cover file paths only, and a private
// mount namespace needs CAP_SYS_ADMIN. False when it could not be applied:
// the child then parses nothing.
bool Confine(int out_fd) {
  if (out_fd < 3 || close_range(3, out_fd - 1, 0) != 0 ||
      close_range(out_fd + 1, ~0U, 0) != 0) {
    return false;
  }
  if (prctl(PR_SET_NO_NEW_PRIVS, 1, 0, 0, 0) != 0) return false;
  scmp_filter_ctx filter = seccomp_init(SCMP_ACT_ALLOW);
  if (filter == nullptr) return false;
  bool ok = true;
  for (const int syscall : kDeniedSyscalls) {
    ok = ok && seccomp_rule_add(filter, SCMP_ACT_ERRNO(EACCES), syscall, 0) == 0;
  }
  // Signals only to itself (abort() raises SIGABRT with tgkill).
  const auto self = static_cast<scmp_datum_t>(getpid());
  for (const int syscall : {SCMP_SYS(kill), SCMP_SYS(tgkill)}) {
    ok = ok && seccomp_rule_add(filter, SCMP_ACT_ERRNO(EACCES), syscall, 1,
                                SCMP_A0(SCMP_CMP_NE, self)) == 0;
  }
  // x32 and 32-bit calls would bypass the rules above: each other
  // architecture kills the child.
  ok = ok && seccomp_attr_set(filter, SCMP_FLTATR_ACT_BADARCH, SCMP_ACT_KILL_PROCESS) == 0;
  ok = ok && seccomp_load(filter) == 0;
  seccomp_release(filter);
  return ok;
}

// memory_limit: the RLIMIT_AS to set, in bytes; 0 sets none.
[[noreturn]] void RunChild(int out_fd, std::string_view bytes, std::string_view uri,
                           const Eigen::Vector3d& scale, const MeshSandboxLimits& limits,
                           int64_t memory_limit, const kinematics::MeshParser& parse) {
  const rlim_t cpu = static_cast<rlim_t>(limits.max_cpu_time.count());
  const rlimit cpu_limit{cpu, cpu + 1};  // SIGXCPU at the soft limit, SIGKILL one second later
  const rlim_t as = memory_limit > 0 ? static_cast<rlim_t>(memory_limit) : RLIM_INFINITY;
  const rlimit memory{as, as};
  if (setrlimit(RLIMIT_CPU, &cpu_limit) != 0 || setrlimit(RLIMIT_AS, &memory) != 0) _exit(2);
  g_answer_fd = out_fd;
  g_out_of_memory_answer =
      new std::string(Encode(ParseError(uri, fmt::format("the parser exceeded its {} MiB of memory",
                                                         limits.max_memory_bytes >> 20))));
  std::set_new_handler(AnswerOutOfMemory);
  if (!Confine(out_fd)) _exit(5);
  Answer(out_fd, Encode(parse(bytes, uri, scale)));
}

// Reads `fd` to its end, or until `deadline`: false on timeout.
bool ReadAll(int fd, Clock::time_point deadline, std::string* out) {
  char buffer[1 << 16];
  for (;;) {
    const auto left =
        std::chrono::duration_cast<std::chrono::milliseconds>(deadline - Clock::now()).count();
    if (left <= 0) return false;
    pollfd p{fd, POLLIN, 0};
    const int ready = poll(&p, 1, static_cast<int>(std::min<long long>(left, 1000)));
    if (ready < 0 && errno != EINTR) return true;  // the answer so far is judged as it is
    if (ready <= 0) continue;
    const ssize_t n = read(fd, buffer, sizeof(buffer));
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) return true;
    out->append(buffer, static_cast<size_t>(n));
  }
}

// What the fork server says about one child once it has ended, on the
// request's report pipe (host byte order: the reader forked the writer).
struct ChildReport {
  int32_t fork_error = 0;  // errno of a failed fork; then nothing else is set
  int32_t wait_status = 0;
  int32_t timed_out = 0;  // killed at MeshSandboxLimits::timeout
};

// One request to the fork server: the header below in the message, the
// mesh bytes followed by the uri in the memfd that comes with it, and the
// write ends of the answer and report pipes.
struct RequestHeader {
  double scale[3];
  uint64_t bytes_size;
  uint64_t uri_size;
};
constexpr int kRequestFds = 3;  // memfd, answer pipe, report pipe

void WriteReport(int fd, const ChildReport& report) {
  while (write(fd, &report, sizeof(report)) < 0 && errno == EINTR) {
  }
  close(fd);
}

// The child of the fork server: reads its request from the memfd before
// anything hostile has run, then parses confined (RunChild).
[[noreturn]] void RunRequest(const RequestHeader& header, int memfd, int answer_fd,
                             const MeshSandboxLimits& limits, const kinematics::MeshParser& parse) {
  // The fork server is single-threaded, so this is the death of that process.
  if (prctl(PR_SET_PDEATHSIG, SIGKILL) != 0) _exit(4);
  sigset_t all;
  sigemptyset(&all);
  sigprocmask(SIG_SETMASK, &all, nullptr);
  const int64_t mapped = MappedBytes();
  std::string request(header.bytes_size + header.uri_size, '\0');
  for (size_t done = 0; done < request.size();) {
    const ssize_t n = pread(memfd, request.data() + done, request.size() - done,
                            static_cast<off_t>(done));
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) _exit(6);
    done += static_cast<size_t>(n);
  }
  close(memfd);
  const std::string_view bytes(request.data(), header.bytes_size);
  const std::string_view uri(request.data() + header.bytes_size, header.uri_size);
  // Without /proc the address space goes unlimited; CPU and wall time still hold.
  const int64_t memory_limit = mapped > 0 ? mapped + limits.max_memory_bytes : 0;
  RunChild(answer_fd, bytes, uri, Eigen::Vector3d(header.scale[0], header.scale[1], header.scale[2]),
           limits, memory_limit, parse);
}

// The fork server's loop: one child per request, each killed at its wall
// time, each reported on its report pipe once reaped. Ends, killing its
// children, when the server's end of `requests` closes.
[[noreturn]] void ServeForks(int requests, const MeshSandboxLimits& limits,
                             const kinematics::MeshParser& parse) {
  struct Child {
    pid_t pid;
    int report_fd;
    Clock::time_point deadline;
    bool killed;
  };
  std::vector<Child> children;
  sigset_t child_ended;
  sigemptyset(&child_ended);
  sigaddset(&child_ended, SIGCHLD);
  sigprocmask(SIG_BLOCK, &child_ended, nullptr);
  signal(SIGPIPE, SIG_IGN);  // a server thread that gave up has closed its pipes
  const int reaper = signalfd(-1, &child_ended, SFD_CLOEXEC);
  if (reaper < 0) _exit(7);
  auto stop = [&] {
    for (const Child& child : children) kill(child.pid, SIGKILL);
    _exit(0);
  };
  for (;;) {
    int wait_ms = -1;
    for (const Child& child : children) {
      if (child.killed) continue;
      const auto left = std::chrono::ceil<std::chrono::milliseconds>(child.deadline - Clock::now());
      wait_ms = std::clamp<int>(static_cast<int>(left.count()), 0, wait_ms < 0 ? INT32_MAX : wait_ms);
    }
    pollfd ready[2] = {{requests, POLLIN, 0}, {reaper, POLLIN, 0}};
    if (poll(ready, 2, wait_ms) < 0 && errno != EINTR) stop();
    for (Child& child : children) {
      if (!child.killed && Clock::now() >= child.deadline) {
        kill(child.pid, SIGKILL);
        child.killed = true;
      }
    }
    if (ready[1].revents != 0) {
      signalfd_siginfo info;
      while (read(reaper, &info, sizeof(info)) < 0 && errno == EINTR) {
      }
      int status = 0;
      for (pid_t pid; (pid = waitpid(-1, &status, WNOHANG)) > 0;) {
        const auto ended = std::find_if(children.begin(), children.end(),
                                        [pid](const Child& c) { return c.pid == pid; });
        if (ended == children.end()) continue;
        WriteReport(ended->report_fd, {.wait_status = status, .timed_out = ended->killed});
        children.erase(ended);
      }
    }
    if (ready[0].revents == 0) continue;
    RequestHeader header;
    iovec io{&header, sizeof(header)};
    alignas(cmsghdr) char control[CMSG_SPACE(sizeof(int) * kRequestFds)];
    msghdr message{};
    message.msg_iov = &io;
    message.msg_iovlen = 1;
    message.msg_control = control;
    message.msg_controllen = sizeof(control);
    const ssize_t got = recvmsg(requests, &message, MSG_CMSG_CLOEXEC);
    if (got == 0 || (got < 0 && errno != EINTR)) stop();  // the server is gone
    if (got < 0) continue;
    const cmsghdr* fds = CMSG_FIRSTHDR(&message);
    if (fds == nullptr || fds->cmsg_type != SCM_RIGHTS ||
        fds->cmsg_len != CMSG_LEN(sizeof(int) * kRequestFds)) {
      continue;  // only the server writes here, and it always sends three
    }
    int fd[kRequestFds];
    std::memcpy(fd, CMSG_DATA(fds), sizeof(fd));
    if (got != static_cast<ssize_t>(sizeof(header)) || (message.msg_flags & MSG_CTRUNC) != 0) {
      for (const int f : fd) close(f);
      continue;
    }
    const pid_t pid = fork();
    if (pid == 0) RunRequest(header, fd[0], fd[1], limits, parse);
    close(fd[0]);
    close(fd[1]);  // the child's answer pipe ends with the child
    if (pid < 0) {
      WriteReport(fd[2], {.fork_error = errno});
      continue;
    }
    children.push_back({pid, fd[2], Clock::now() + limits.timeout, false});
  }
}

// The threads of this process (/proc/self/task); 1 when it cannot be read.
int ThreadsRunning() {
  std::error_code error;
  int threads = 0;
  for (std::filesystem::directory_iterator it("/proc/self/task", error), end; !error && it != end;
       it.increment(error)) {
    ++threads;
  }
  return error || threads == 0 ? 1 : threads;
}

// The server's handle on its fork server: started once, while the process
// has one thread (see the header), and stopped with the last parser copy.
// Started from a threaded process it would copy locks other threads hold;
// then every parse is MESH_PARSER_UNAVAILABLE (EDEADLK) instead.
class ForkServer {
 public:
  ForkServer(const MeshSandboxLimits& limits, const kinematics::MeshParser& parse)
      : limits_(limits), turns_(std::max(limits.max_children, 1)) {
    if (ThreadsRunning() > 1) {
      start_error_ = EDEADLK;  // the children would inherit the other threads' locks
      return;
    }
    int sockets[2];
    if (socketpair(AF_UNIX, SOCK_SEQPACKET | SOCK_CLOEXEC, 0, sockets) != 0) {
      start_error_ = errno;
      return;
    }
    pid_ = fork();
    if (pid_ == 0) {
      // Keep only the request socket (and stdio): not the server's
      // listening sockets, files or another fork server's socket.
      if (dup2(sockets[1], 3) != 3 || close_range(4, ~0U, 0) != 0) _exit(8);
      ServeForks(3, limits, parse);
    }
    start_error_ = pid_ < 0 ? errno : 0;
    close(sockets[1]);
    socket_ = pid_ < 0 ? -1 : sockets[0];
    if (pid_ < 0) close(sockets[0]);
  }
  ~ForkServer() {
    if (pid_ <= 0) return;
    close(socket_);  // the fork server kills its children and exits
    while (waitpid(pid_, nullptr, 0) < 0 && errno == EINTR) {
    }
  }
  ForkServer(const ForkServer&) = delete;
  ForkServer& operator=(const ForkServer&) = delete;

  StatusOr<TriangleMesh> Parse(std::string_view bytes, std::string_view uri,
                               const Eigen::Vector3d& scale) {
    turns_.acquire();
    auto parsed = ParseInChild(bytes, uri, scale);
    turns_.release();
    return parsed;
  }

 private:
  StatusOr<TriangleMesh> ParseInChild(std::string_view bytes, std::string_view uri,
                                      const Eigen::Vector3d& scale) {
    if (socket_ < 0) return ParserUnavailable(uri, start_error_);
    const int memfd = memfd_create("trajopt-mesh", MFD_CLOEXEC);
    if (memfd < 0) return ParserUnavailable(uri, errno);
    int answer[2] = {-1, -1}, report[2] = {-1, -1};
    auto close_all = [&] {
      for (const int fd : {memfd, answer[0], answer[1], report[0], report[1]}) {
        if (fd >= 0) close(fd);
      }
    };
    bool sent = WriteAll(memfd, bytes) && WriteAll(memfd, uri) && pipe2(answer, O_CLOEXEC) == 0 &&
                pipe2(report, O_CLOEXEC) == 0;
    if (sent) {
      RequestHeader header{{scale.x(), scale.y(), scale.z()}, bytes.size(), uri.size()};
      iovec io{&header, sizeof(header)};
      alignas(cmsghdr) char control[CMSG_SPACE(sizeof(int) * kRequestFds)] = {};
      msghdr message{};
      message.msg_iov = &io;
      message.msg_iovlen = 1;
      message.msg_control = control;
      message.msg_controllen = sizeof(control);
      cmsghdr* fds = CMSG_FIRSTHDR(&message);
      fds->cmsg_level = SOL_SOCKET;
      fds->cmsg_type = SCM_RIGHTS;
      fds->cmsg_len = CMSG_LEN(sizeof(int) * kRequestFds);
      const int passed[kRequestFds] = {memfd, answer[1], report[1]};
      std::memcpy(CMSG_DATA(fds), passed, sizeof(passed));
      ssize_t n;
      while ((n = sendmsg(socket_, &message, MSG_NOSIGNAL)) < 0 && errno == EINTR) {
      }
      sent = n == static_cast<ssize_t>(sizeof(header));
    }
    if (!sent) {
      const int error = errno;
      close_all();
      return ParserUnavailable(uri, error);
    }
    close(answer[1]);
    close(report[1]);
    answer[1] = report[1] = -1;
    // The fork server kills the child at the timeout; the margin covers a
    // fork server that is itself gone or stuck.
    const auto deadline = Clock::now() + limits_.timeout + std::chrono::seconds(5);
    std::string answer_bytes, report_bytes;
    const bool in_time =
        ReadAll(answer[0], deadline, &answer_bytes) && ReadAll(report[0], deadline, &report_bytes);
    close_all();
    ChildReport child;
    if (!in_time || report_bytes.size() != sizeof(child)) {
      return ParseError(uri, "the parser's fork server did not answer");
    }
    std::memcpy(&child, report_bytes.data(), sizeof(child));
    if (child.fork_error != 0) return ParserUnavailable(uri, child.fork_error);
    return Judge(child, answer_bytes, uri);
  }

  StatusOr<TriangleMesh> Judge(const ChildReport& child, std::string_view answer,
                               std::string_view uri) const {
    if (child.timed_out != 0) {
      return ParseError(uri, fmt::format("the parser took longer than {} s and was stopped",
                                         limits_.timeout.count()));
    }
    const int wait_status = child.wait_status;
    if (WIFSIGNALED(wait_status)) {
      const int signal = WTERMSIG(wait_status);
      if (signal == SIGXCPU || signal == SIGKILL) {
        return ParseError(uri, fmt::format("the parser exceeded its {} s of CPU time",
                                           limits_.max_cpu_time.count()));
      }
      return ParseError(uri, fmt::format("the parser crashed ({})", strsignal(signal)));
    }
    if (!WIFEXITED(wait_status) || WEXITSTATUS(wait_status) != 0) {
      return ParseError(uri, fmt::format("the parser failed (exit status {})",
                                         WIFEXITED(wait_status) ? WEXITSTATUS(wait_status) : -1));
    }
    return Decode(answer, uri);
  }

  static bool WriteAll(int fd, std::string_view data) {
    for (size_t done = 0; done < data.size();) {
      const ssize_t n = write(fd, data.data() + done, data.size() - done);
      if (n < 0 && errno == EINTR) continue;
      if (n <= 0) return false;
      done += static_cast<size_t>(n);
    }
    return true;
  }

  MeshSandboxLimits limits_;
  std::counting_semaphore<> turns_;
  pid_t pid_ = -1;
  int socket_ = -1;
  int start_error_ = 0;
};

}  // namespace

kinematics::MeshParser SandboxedMeshParser(MeshSandboxLimits limits,
                                           kinematics::MeshParser parse) {
  auto server = std::make_shared<ForkServer>(limits, parse);
  return [server](std::string_view bytes, std::string_view uri, const Eigen::Vector3d& scale) {
    return server->Parse(bytes, uri, scale);
  };
}

}  // namespace trajopt::server
