#include "tests/support/child_process.h"

#include <fcntl.h>
#include <signal.h>
#include <sys/prctl.h>
#include <unistd.h>

namespace trajopt::testing {

pid_t StartProcess(const std::vector<std::string>& args, const std::string& log_path,
                   bool die_with_caller) {
  // Everything the child needs is made before fork: between fork and exec
  // only async-signal-safe calls are allowed in a threaded test.
  std::vector<char*> argv;
  for (const std::string& arg : args) argv.push_back(const_cast<char*>(arg.c_str()));
  argv.push_back(nullptr);
  const int log_fd = open(log_path.c_str(), O_WRONLY | O_CREAT | O_APPEND | O_CLOEXEC, 0644);
  const pid_t pid = fork();
  if (pid == 0) {
    if (die_with_caller) prctl(PR_SET_PDEATHSIG, SIGKILL);
    if (log_fd >= 0) {
      dup2(log_fd, STDOUT_FILENO);
      dup2(log_fd, STDERR_FILENO);
    }
    execv(argv[0], argv.data());
    _exit(127);
  }
  if (log_fd >= 0) close(log_fd);
  return pid;
}

}  // namespace trajopt::testing
