#pragma once
// Starting the programs tests talk to (trajopt-server, etcd, Prometheus).

#include <sys/types.h>

#include <string>
#include <vector>

namespace trajopt::testing {

// Forks and executes args[0] (a path) with `args`, its standard output and
// error appended to `log_path`. With die_with_caller it gets SIGKILL when
// the calling thread ends (PR_SET_PDEATHSIG), so that a test that crashes
// leaves none behind; a process that must outlive the thread starting it
// passes false. Returns its pid, or -1 when fork fails; a program that
// cannot be executed exits with status 127.
pid_t StartProcess(const std::vector<std::string>& args, const std::string& log_path,
                   bool die_with_caller);

}  // namespace trajopt::testing
