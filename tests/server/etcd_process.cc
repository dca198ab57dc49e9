#include "tests/server/etcd_process.h"

#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <thread>
#include <vector>

#include "server/etcd_client.h"
#include "tests/support/child_process.h"
#include "tests/support/free_port.h"

namespace trajopt::testing {

using namespace std::chrono_literals;

EtcdProcess::EtcdProcess() : client_port_(FreePort()), peer_port_(FreePort()) {
  while (peer_port_ == client_port_) peer_port_ = FreePort();
  char dir_template[] = "/tmp/etcd-test-XXXXXX";
  dir_ = mkdtemp(dir_template);
}

EtcdProcess::~EtcdProcess() {
  Kill();
  std::filesystem::remove_all(dir_);
}

bool EtcdProcess::Start(std::chrono::milliseconds timeout) {
  const std::string peer = "http://127.0.0.1:" + std::to_string(peer_port_);
  std::vector<std::string> args = {kEtcdBinary,
                                   "--name=test",
                                   "--data-dir=" + dir_ + "/data",
                                   "--listen-client-urls=" + endpoint(),
                                   "--advertise-client-urls=" + endpoint(),
                                   "--listen-peer-urls=" + peer,
                                   "--initial-advertise-peer-urls=" + peer,
                                   "--initial-cluster=test=" + peer,
                                   "--heartbeat-interval=10",
                                   "--election-timeout=100",
                                   "--logger=zap",
                                   "--log-level=warn"};
  pid_ = StartProcess(args, log_path(), /*die_with_caller=*/true);
  const auto give_up = std::chrono::steady_clock::now() + timeout;
  while (std::chrono::steady_clock::now() < give_up) {
    auto client = etcd::Client::Connect(endpoint(), 200ms);
    if (client.ok() && (*client)->Get("ready-probe").ok()) return true;
    std::this_thread::sleep_for(50ms);
  }
  return false;
}

void EtcdProcess::Kill() {
  if (pid_ <= 0) return;
  kill(pid_, SIGKILL);
  waitpid(pid_, nullptr, 0);
  pid_ = -1;
}

void EtcdProcess::Signal(int signal) {
  kill(pid_, signal);
  // A stop or continue takes effect a moment after kill() returns: a request
  // sent at once could still be answered by a stopping etcd.
  if (signal == SIGSTOP) waitpid(pid_, nullptr, WUNTRACED);
  if (signal == SIGCONT) waitpid(pid_, nullptr, WCONTINUED);
}

std::string EtcdProcess::address() const { return "127.0.0.1:" + std::to_string(client_port_); }

std::string EtcdProcess::endpoint() const { return "http://" + address(); }

std::string EtcdProcess::logs() const {
  std::ifstream file(log_path());
  std::stringstream text;
  text << file.rdbuf();
  return text.str();
}

}  // namespace trajopt::testing
