// The service's mesh parser: assimp in a forked, resource-limited child.

#include "server/mesh_sandbox.h"

#include <fcntl.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <chrono>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include <gmock/gmock.h>
#include <fmt/format.h>
#include <gtest/gtest.h>

#include "tests/support/mesh_files.h"

namespace trajopt::server {
namespace {

using ::testing::HasSubstr;

void ExpectSameTriangles(const TriangleMesh& a, const TriangleMesh& b) {
  ASSERT_EQ(a.vertices.size(), b.vertices.size());
  for (size_t i = 0; i < a.vertices.size(); ++i) EXPECT_EQ(a.vertices[i], b.vertices[i]) << i;
  EXPECT_EQ(a.triangles, b.triangles);
}

TEST(SandboxedMeshParser, GivesExactlyWhatParsingInProcessGives) {
  const kinematics::MeshParser sandboxed = SandboxedMeshParser();
  const Eigen::Vector3d scale(2, 1, 0.5);
  for (const auto& [bytes, uri] : {std::pair{testing::CubeObj(0.1, 0.2, 0.3), "cube.obj"},
                                   std::pair{testing::CubeStl(), "cube.stl"},
                                   std::pair{testing::TetrahedronDae(), "tet.dae"}}) {
    SCOPED_TRACE(uri);
    auto in_process = kinematics::ParseMeshFile(bytes, uri, scale);
    auto in_child = sandboxed(bytes, uri, scale);
    ASSERT_TRUE(in_process.ok()) << in_process.status();
    ASSERT_TRUE(in_child.ok()) << in_child.status();
    ExpectSameTriangles(*in_child, *in_process);
  }
}

TEST(SandboxedMeshParser, PassesTheParsersErrorOn) {
  auto parsed =
      SandboxedMeshParser()("solid x\nfacet\n", "package://r/broken.stl", Eigen::Vector3d::Ones());
  ASSERT_FALSE(parsed.ok());
  EXPECT_EQ(ReasonOf(parsed.status()), "MESH_PARSE_ERROR");
  EXPECT_EQ(parsed.status().message(),
            kinematics::ParseMeshFile("solid x\nfacet\n", "package://r/broken.stl",
                                      Eigen::Vector3d::Ones())
                .status()
                .message());
}

// In this process the file below allocates until the OOM killer ends the
// process; in the child it ends at a limit.
TEST(SandboxedMeshParser, AFileThatExhaustsMemoryFailsAloneAtTheLimits) {
  MeshSandboxLimits limits;
  limits.max_memory_bytes = int64_t{256} << 20;
  limits.max_cpu_time = std::chrono::seconds(3);
  const auto start = std::chrono::steady_clock::now();
  auto parsed = SandboxedMeshParser(limits)(testing::HostileDae(), "package://r/tet.dae",
                                            Eigen::Vector3d::Ones());
  ASSERT_FALSE(parsed.ok());
  EXPECT_EQ(ReasonOf(parsed.status()), "MESH_PARSE_ERROR");
#ifdef __SANITIZE_ADDRESS__
  // AddressSanitizer's allocator ends the process at the limit instead of
  // failing the allocation.
  EXPECT_EQ(parsed.status().message(),
            "package://r/tet.dae: cannot read the mesh: the parser failed (exit status 1)");
#else
  EXPECT_EQ(parsed.status().message(),
            "package://r/tet.dae: cannot read the mesh: the parser exceeded its 256 MiB of memory");
#endif
  EXPECT_LT(std::chrono::steady_clock::now() - start, std::chrono::seconds(10));
}

TEST(SandboxedMeshParser, StopsAParserThatOutlivesItsWallTime) {
  MeshSandboxLimits limits;
  limits.max_memory_bytes = int64_t{8} << 30;  // about 1 GiB is reached in the second it has
  limits.max_cpu_time = std::chrono::seconds(30);
  limits.timeout = std::chrono::seconds(1);
  auto parsed =
      SandboxedMeshParser(limits)(testing::HostileDae(), "tet.dae", Eigen::Vector3d::Ones());
  ASSERT_FALSE(parsed.ok());
  EXPECT_THAT(std::string(parsed.status().message()),
              HasSubstr("the parser took longer than 1 s and was stopped"));
}

// Whatever the parser in the child is made to do (assimp has had its share of
// memory-safety bugs), it can read nothing but the bytes it was given.
TEST(SandboxedMeshParser, TheChildCanOpenNoFileAndReachNoSocket) {
  const std::string path = ::testing::TempDir() + "sandbox_secret.txt";
  std::ofstream(path) << "secret";
  ASSERT_EQ(access(path.c_str(), R_OK), 0);  // this process can read it
  const kinematics::MeshParser attempts = [&](std::string_view, std::string_view uri,
                                              const Eigen::Vector3d&) -> StatusOr<TriangleMesh> {
    std::string report;
    auto outcome = [&](const char* what, bool failed) {
      report += fmt::format("{}: {}; ", what, failed ? std::strerror(errno) : "allowed");
    };
    outcome("open", open(path.c_str(), O_RDONLY) < 0);
    outcome("openat", openat(AT_FDCWD, "/etc/hostname", O_RDONLY) < 0);
    struct stat info;
    outcome("stat", stat(path.c_str(), &info) != 0);
    outcome("socket", socket(AF_INET, SOCK_STREAM, 0) < 0);
    outcome("fork", fork() < 0);
    return InvalidArgument("MESH_PARSE_ERROR", fmt::format("{}: {}", uri, report));
  };
  auto parsed = SandboxedMeshParser({}, attempts)("", "probe.stl", Eigen::Vector3d::Ones());
  ASSERT_FALSE(parsed.ok());
  EXPECT_EQ(parsed.status().message(),
            "probe.stl: open: Permission denied; openat: Permission denied; stat: Permission "
            "denied; socket: Permission denied; fork: Permission denied; ");
}

// A glTF whose buffer is a file of the server's: without the confinement and
// the parser's own refusal, its bytes came back as the mesh's vertices.
TEST(SandboxedMeshParser, AGltfBufferNamingAServerFileIsNotRead) {
  const std::string path = ::testing::TempDir() + "sandbox_buffer.bin";
  std::ofstream(path, std::ios::binary) << testing::TetrahedronGltfBuffer();
  auto parsed = SandboxedMeshParser()(testing::TetrahedronGltf(path), "package://r/tet.gltf",
                                      Eigen::Vector3d::Ones());
  ASSERT_FALSE(parsed.ok());
  EXPECT_EQ(ReasonOf(parsed.status()), "MESH_PARSE_ERROR");
  auto embedded = SandboxedMeshParser()(testing::EmbeddedTetrahedronGltf(), "package://r/tet.gltf",
                                        Eigen::Vector3d::Ones());
  ASSERT_TRUE(embedded.ok()) << embedded.status();
  EXPECT_EQ(embedded->triangles.size(), 4u);
}

// Forked from a threaded process, the children could inherit a lock another
// thread holds and never answer: such a parser refuses every parse instead.
TEST(SandboxedMeshParser, RefusesToStartBesideOtherThreads) {
  std::atomic<bool> done{false};
  std::thread busy([&] {
    while (!done) std::this_thread::sleep_for(std::chrono::milliseconds(1));
  });
  const kinematics::MeshParser parser = SandboxedMeshParser();
  done = true;
  busy.join();
  auto parsed = parser(testing::CubeStl(), "cube.stl", Eigen::Vector3d::Ones());
  ASSERT_FALSE(parsed.ok());
  EXPECT_EQ(ReasonOf(parsed.status()), "MESH_PARSER_UNAVAILABLE");
  EXPECT_EQ(parsed.status().code(), absl::StatusCode::kUnavailable);
}

// The parsing children alive now: the children of this process's children
// (its fork servers), from /proc/*/stat.
int LiveParsers() {
  std::vector<std::pair<int, int>> parents;  // (pid, ppid) of live processes
  for (const auto& entry : std::filesystem::directory_iterator("/proc")) {
    std::ifstream stat(entry.path() / "stat");
    std::string line;
    if (!std::getline(stat, line)) continue;
    // pid (comm) state ppid ...: comm may hold spaces, so read after ')'.
    const auto close = line.rfind(')');
    if (close == std::string::npos) continue;
    std::istringstream rest(line.substr(close + 1));
    char state = 0;
    int ppid = 0;
    if ((rest >> state >> ppid) && state != 'Z') {
      parents.emplace_back(std::atoi(line.c_str()), ppid);
    }
  }
  int count = 0;
  for (const auto& [pid, ppid] : parents) {
    const int parent = ppid;
    count += std::any_of(parents.begin(), parents.end(), [parent](const auto& p) {
      return p.first == parent && p.second == getpid();
    });
  }
  return count;
}

// Concurrent registrations share the parser's children: no more than
// max_children run at once, and the others wait their turn.
TEST(SandboxedMeshParser, RunsAtMostMaxChildrenAtOnce) {
  MeshSandboxLimits limits;
  limits.max_children = 2;
  const kinematics::MeshParser napping = [](std::string_view, std::string_view,
                                            const Eigen::Vector3d&) -> StatusOr<TriangleMesh> {
    std::this_thread::sleep_for(std::chrono::milliseconds(300));
    return TriangleMesh{};
  };
  const kinematics::MeshParser parser = SandboxedMeshParser(limits, napping);
  std::atomic<bool> done{false};
  int most = 0;
  std::thread watcher([&] {
    while (!done) {
      most = std::max(most, LiveParsers());
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
  });
  const auto start = std::chrono::steady_clock::now();
  std::vector<std::thread> registrations;
  std::atomic<int> parsed{0};
  for (int i = 0; i < 6; ++i) {
    registrations.emplace_back([&] {
      if (parser("", "nap.stl", Eigen::Vector3d::Ones()).ok()) ++parsed;
    });
  }
  for (auto& t : registrations) t.join();
  const auto elapsed = std::chrono::steady_clock::now() - start;
  done = true;
  watcher.join();
  EXPECT_EQ(parsed, 6);
  EXPECT_GE(most, 1);
  EXPECT_LE(most, 2);
  EXPECT_GE(elapsed, std::chrono::milliseconds(900));  // three turns of two
}

}  // namespace
}  // namespace trajopt::server
