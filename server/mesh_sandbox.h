#pragma once
// Mesh files from clients are parsed in a child process with limits on its
// memory, CPU time and wall time, so that a hostile file costs one failed
// RegisterRobot instead of the server. assimp is not hardened against such
// files: a Collada <p> with a letter among its indices makes it allocate
// without end, which in the server's own process ended in the OOM killer.
//
// The children come from a fork server: a process forked from the server
// when the parser is made (the registry is made at start-up, while the
// server has one thread) that does nothing but fork one child per request,
// kill it at its wall time and report how it ended. Forking the threaded
// server itself would copy locks other threads hold at that instant; glibc
// resets malloc's, but a sanitizer's allocator and any library's are not,
// and a child stuck on one never answers. A parser made while other threads
// run starts no fork server and answers every parse UNAVAILABLE /
// MESH_PARSER_UNAVAILABLE, so a misordered start fails at once and always,
// never now and then. The fork server holds no socket or
// file of the server and ends when the server's end of its socket closes.
//
// A child reads its request (the bytes, passed in a memfd) and then, before
// parsing, closes every descriptor but its answer pipe and confines itself
// with a seccomp filter under which opening, stat-ing or listing a path,
// networking, starting a program and signalling fail with EACCES: whatever
// the parser is made to do, it can read only the bytes it was given
// (ParseMeshFile itself opens no file either). It dies with the fork server
// (PR_SET_PDEATHSIG). Running it as a separate executable would add a
// binary to every deployment for no added isolation that the limits below
// do not give.

#include <chrono>
#include <cstdint>

#include "engine/kinematics/mesh_loader.h"

namespace trajopt::server {

struct MeshSandboxLimits {
  // Address space the child may map beyond what it inherits (RLIMIT_AS).
  // Past it, assimp's allocations fail and the parse ends MESH_PARSE_ERROR.
  int64_t max_memory_bytes = int64_t{2} << 30;
  // CPU time of the child (RLIMIT_CPU): SIGXCPU ends it. A 68 MB OBJ of
  // 1.6 million triangles, larger than the largest request the server takes
  // by default, parses in 2.3 s (Release, this project's 2-core VM).
  std::chrono::seconds max_cpu_time{10};
  // Wall time before the server kills the child (a parse that sleeps or
  // waits on a lock would not use CPU time).
  std::chrono::seconds timeout{20};
  // Children of one parser alive at once; a parse past it waits for a turn.
  // Each child may map max_memory_bytes, so this bounds what concurrent
  // registrations can take together (4 x 2 GiB by default).
  int max_children = 4;
};

// A MeshParser with ParseMeshFile's contract whose parsing runs in a child
// as described above. A child that is killed, crashes or writes a malformed
// answer is MESH_PARSE_ERROR naming the cause ("the parser exceeded its 10 s
// of CPU time"); a failed fork is UNAVAILABLE / MESH_PARSER_UNAVAILABLE.
// `parse` is what runs confined in the child. Copies of the returned parser
// share its fork server and max_children; the last one stops the fork server.
kinematics::MeshParser SandboxedMeshParser(
    MeshSandboxLimits limits = {}, kinematics::MeshParser parse = kinematics::ParseMeshFile);

}  // namespace trajopt::server
