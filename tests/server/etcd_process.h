#pragma once
// A real single-member etcd (Debian's /usr/bin/etcd) on free loopback ports
// with a temporary data directory, for the tests of the etcd client and of
// replicas sharing cells. Restarts reuse the ports and the data directory.
// Election timeout 100 ms: it becomes leader quickly and its minimum lease
// TTL is 1 s (1.5 election timeouts, rounded up).

#include <sys/types.h>

#include <chrono>
#include <string>

namespace trajopt::testing {

inline constexpr char kEtcdBinary[] = "/usr/bin/etcd";

class EtcdProcess {
 public:
  EtcdProcess();
  ~EtcdProcess();  // SIGKILL if running; removes the data directory
  EtcdProcess(const EtcdProcess&) = delete;
  EtcdProcess& operator=(const EtcdProcess&) = delete;

  // Starts etcd and waits (bounded) until it answers a read.
  bool Start(std::chrono::milliseconds timeout = std::chrono::seconds(20));
  void Kill();
  // Sends `signal`; for SIGSTOP and SIGCONT, returns once etcd has stopped
  // or runs again.
  void Signal(int signal);

  std::string address() const;   // 127.0.0.1:PORT
  std::string endpoint() const;  // http://127.0.0.1:PORT
  std::string logs() const;

 private:
  std::string log_path() const { return dir_ + "/etcd.log"; }

  int client_port_;
  int peer_port_;
  std::string dir_;
  pid_t pid_ = -1;
};

}  // namespace trajopt::testing
