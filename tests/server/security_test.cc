// TLS, mutual TLS, bearer tokens per tenant, tenant scoping, per-tenant
// quotas and reflection: real trajopt-server processes over loopback, with a
// CA, server and client certificates made for the test by the `openssl`
// command; and, in process, the tokens file and the loopback check.

#include <unistd.h>

#include <atomic>
#include <filesystem>
#include <fstream>
#include <future>
#include <thread>

#include <fmt/format.h>
#include <gmock/gmock.h>
#include <grpcpp/generic/generic_stub.h>
#include <grpcpp/grpcpp.h>
#include <gtest/gtest.h>

#include "client/client.h"
#include "server/server.h"
#include "server/tenants.h"
#include "tests/server/server_process.h"
#include "tests/support/shared_data.h"

namespace trajopt::testing {
namespace {

namespace fs = std::filesystem;
namespace v1 = ::trajopt::v1;
using ::testing::HasSubstr;

constexpr auto kUnauthenticated = absl::StatusCode::kUnauthenticated;
constexpr auto kNotFound = absl::StatusCode::kNotFound;

std::pair<absl::StatusCode, std::string> CodeAndReason(const Status& status) {
  return {status.code(), ReasonOf(status)};
}

// A directory of its own under the test's temp dir, removed at the end.
class TempDir {
 public:
  TempDir() {
    std::string pattern = ::testing::TempDir() + "/trajopt-security-XXXXXX";
    path_ = mkdtemp(pattern.data());
  }
  ~TempDir() { fs::remove_all(path_); }
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;
  std::string operator/(const std::string& name) const { return (path_ / name).string(); }

 private:
  fs::path path_;
};

void WriteFile(const std::string& path, const std::string& text) { std::ofstream(path) << text; }

// A throwaway PKI: a CA, a server certificate for 127.0.0.1 and localhost and
// a client certificate, both signed by it; and a second, unrelated CA with a
// client certificate of its own. EC P-256 keys, valid for two days.
class Pki {
 public:
  Pki() {
    auto [code, version] = RunCommand("openssl version");
    if (code != 0) {
      error_ =
          "the openssl command is missing (Debian: openssl; deploy/install-deps.sh): " + version;
      return;
    }
    WriteFile(dir_ / "openssl.cnf", R"([req]
distinguished_name = dn
prompt = no
[dn]
CN = unused
[ca]
basicConstraints = critical, CA:TRUE
keyUsage = critical, keyCertSign, cRLSign
subjectKeyIdentifier = hash
[server]
basicConstraints = CA:FALSE
subjectAltName = IP:127.0.0.1, DNS:localhost
extendedKeyUsage = serverAuth
[client]
basicConstraints = CA:FALSE
extendedKeyUsage = clientAuth
)");
    for (const char* ca : {"ca", "rogue-ca"}) {
      Run(
          fmt::format("req -x509 -config {0} -extensions ca {1} -keyout {2}.key -out {2}.crt "
                      "-days 2 -subj /CN={3}",
                      dir_ / "openssl.cnf", kNewKey, dir_ / ca, ca));
    }
    Sign("server", "ca", "server", 1);
    Sign("client", "ca", "client", 2);
    Sign("rogue-client", "rogue-ca", "client", 3);
  }

  // Empty when every file was made.
  const std::string& error() const { return error_; }
  std::string operator[](const std::string& file) const { return dir_ / file; }

  // Client options that trust this CA, with `cert` (e.g. "client") as the
  // client certificate when not empty.
  client::ClientOptions Client(const std::string& cert = "", const std::string& token = "") const {
    client::ClientOptions options;
    options.tls_ca_file = dir_ / "ca.crt";
    if (!cert.empty()) {
      options.tls_cert_file = dir_ / (cert + ".crt");
      options.tls_key_file = dir_ / (cert + ".key");
    }
    options.token = token;
    return options;
  }

  std::vector<std::string> ServerFlags(bool mutual = false) const {
    std::vector<std::string> flags = {"--tls-cert=" + dir_ / "server.crt",
                                      "--tls-key=" + dir_ / "server.key"};
    if (mutual) flags.push_back("--tls-client-ca=" + dir_ / "ca.crt");
    return flags;
  }

 private:
  static constexpr const char* kNewKey = "-newkey ec -pkeyopt ec_paramgen_curve:prime256v1 -nodes";

  void Run(const std::string& arguments) {
    if (!error_.empty()) return;
    auto [code, output] = RunCommand("openssl " + arguments);
    if (code != 0) error_ = "openssl " + arguments + ": " + output;
  }
  void Sign(const std::string& name, const std::string& ca, const std::string& extensions,
            int serial) {
    const std::string key = dir_ / name;
    Run(fmt::format("req -new -config {} {} -keyout {}.key -out {}.csr -subj /CN={}",
                    dir_ / "openssl.cnf", kNewKey, key, key, name));
    Run(
        fmt::format("x509 -req -in {0}.csr -CA {1}.crt -CAkey {1}.key -set_serial {2} -days 2 "
                    "-extfile {3} -extensions {4} -out {0}.crt",
                    key, dir_ / ca, serial, dir_ / "openssl.cnf", extensions));
  }

  TempDir dir_;
  std::string error_;
};

// A --tokens file: one line per (tenant, token), hashed as the README says
// (`printf %s TOKEN | sha256sum`).
std::string TokensFile(const TempDir& dir,
                       const std::vector<std::pair<std::string, std::string>>& tokens) {
  std::string text = "# tenant sha256(token)\n\n";
  for (const auto& [tenant, token] : tokens) {
    auto [code, output] = RunCommand(fmt::format("printf %s '{}' | sha256sum", token));
    EXPECT_EQ(code, 0) << output;
    text += tenant + " " + output.substr(0, 64) + "\n";
  }
  const std::string path = dir / "tokens";
  WriteFile(path, text);
  return path;
}

// trajopt-server with `flags`, expected to refuse to start: its exit status
// and what it printed.
std::pair<int, std::string> FailedStart(const std::vector<std::string>& flags) {
  std::string command = BinDir() + "/trajopt-server --listen=127.0.0.1:0 --metrics-listen=off";
  for (const std::string& flag : flags) command += " '" + flag + "'";
  return RunCommand(command);
}

// grpc.reflection.v1alpha's ServerReflectionInfo, called with one
// list_services request (field 7, an empty string), as a unary call.
grpc::StatusCode ReflectionStatus(const std::string& address,
                                  const std::shared_ptr<grpc::ChannelCredentials>& credentials) {
  grpc::GenericStub stub(grpc::CreateChannel(address, credentials));
  grpc::ClientContext context;
  context.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(20));
  grpc::Slice slice(std::string("\x3a\x00", 2));
  grpc::ByteBuffer request(&slice, 1);
  grpc::ByteBuffer response;
  std::promise<grpc::Status> done;
  stub.UnaryCall(&context, "/grpc.reflection.v1alpha.ServerReflection/ServerReflectionInfo",
                 grpc::StubOptions(), &request, &response,
                 [&done](grpc::Status status) { done.set_value(std::move(status)); });
  return done.get_future().get().error_code();
}

std::shared_ptr<grpc::ChannelCredentials> TrustingCa(const Pki& pki) {
  grpc::SslCredentialsOptions options;
  std::ifstream file(pki["ca.crt"]);
  options.pem_root_certs.assign(std::istreambuf_iterator<char>(file), {});
  return grpc::SslCredentials(options);
}

// A cell of one demo arm, resting at its default configuration.
v1::Cell OneArm(const std::string& cell_id, const std::string& robot_id) {
  v1::Cell cell;
  cell.set_cell_id(cell_id);
  v1::CellRobot* arm = cell.add_robots();
  arm->set_name("arm");
  arm->set_robot_id(robot_id);
  return cell;
}

v1::PlanInCellRequest ArmTask(const std::string& cell_id) {
  v1::PlanInCellRequest request;
  request.set_cell_id(cell_id);
  request.set_robot("arm");
  request.mutable_plan()->set_group("arm");
  v1::JointState* goal = request.mutable_plan()->mutable_goal()->mutable_joint()->mutable_state();
  for (int k = 1; k <= 7; ++k) {
    goal->add_joint_names(fmt::format("joint_{}", k));
    goal->add_positions(k == 1 ? 0.5 : 0.0);
  }
  return request;
}

class SecurityTest : public ::testing::Test {
 protected:
  void SetUp() override { ASSERT_EQ(pki_.error(), "") << pki_.error(); }
  void TearDown() override {
    if (HasFailure() && server_ != nullptr) std::cerr << "server log:\n" << server_->logs();
  }
  void Start(std::vector<std::string> flags, client::ClientOptions client = {},
             const std::string& listen_host = "127.0.0.1") {
    server_ = std::make_unique<ServerProcess>(std::move(flags), std::move(client), listen_host);
    ASSERT_TRUE(server_->ready()) << server_->logs();
  }
  std::unique_ptr<client::Client> Connect(
      client::ClientOptions options,
      std::chrono::milliseconds timeout = std::chrono::seconds(60)) const {
    options.addresses = {server_->address()};
    options.timeout = timeout;
    auto connected = client::Client::Connect(options);
    EXPECT_TRUE(connected.ok()) << connected.status();
    return connected.ok() ? *std::move(connected) : nullptr;
  }
  // Alice and Bob on a loopback server without TLS (allowed there),
  // --model-dir an empty folder unless `preloaded`.
  void StartTenants(std::vector<std::string> flags = {}, bool preloaded = false) {
    flags.push_back("--tokens=" + TokensFile(dir_, {{"alice", kAlice}, {"bob", kBob}}));
    if (!preloaded) flags.push_back("--model-dir=" + (dir_ / "no-models"));
    fs::create_directories(dir_ / "no-models");
    Start(flags);
    alice_ = Connect(Token(kAlice));
    bob_ = Connect(Token(kBob));
  }
  static client::ClientOptions Token(const std::string& token) {
    client::ClientOptions options;
    options.token = token;
    return options;
  }

  static constexpr const char* kAlice = "alice-3f5d0c7e9b2a41d8";
  static constexpr const char* kBob = "bob-8e1a6b4c2d9f7053";
  Pki pki_;
  TempDir dir_;
  std::unique_ptr<ServerProcess> server_;
  std::unique_ptr<client::Client> alice_, bob_;
};

// ---------------------------------------------------------------------- TLS

TEST_F(SecurityTest, TlsCallsWorkAndPlaintextOrUntrustingClientsDoNotConnect) {
  Start(pki_.ServerFlags(), pki_.Client());
  auto client = Connect(pki_.Client());
  Problem problem = RegisterDemo(*client);
  auto planned = client->Plan(problem.request);
  ASSERT_TRUE(planned.ok()) << planned.status();
  EXPECT_TRUE(planned->result().success());

  auto plaintext = Connect({}, std::chrono::seconds(5));
  EXPECT_EQ(plaintext->Health().status().code(), absl::StatusCode::kUnavailable);
  client::ClientOptions other_ca;
  other_ca.tls_ca_file = pki_["rogue-ca.crt"];
  EXPECT_EQ(Connect(other_ca, std::chrono::seconds(5))->Health().status().code(),
            absl::StatusCode::kUnavailable);
  EXPECT_THAT(server_->logs(), HasSubstr("tls=on"));
}

TEST_F(SecurityTest, MutualTlsAcceptsOnlyClientsWithACertificateTheClientCaSigned) {
  Start(pki_.ServerFlags(/*mutual=*/true), pki_.Client("client"));
  auto signed_client = Connect(pki_.Client("client"));
  auto robots =
      signed_client->RegisterRobot(*client::RobotRequestFromFiles(Demo().urdf, Demo().srdf));
  EXPECT_TRUE(robots.ok()) << robots.status();

  for (const std::string cert : {"", "rogue-client"}) {
    auto refused = Connect(pki_.Client(cert), std::chrono::seconds(5))->Health();
    EXPECT_EQ(refused.status().code(), absl::StatusCode::kUnavailable) << "client cert: " << cert;
  }
  EXPECT_THAT(server_->logs(), HasSubstr("tls=mutual"));
}

TEST_F(SecurityTest, BadTlsFilesStopTheStartNamingTheFlagAndFile) {
  WriteFile(dir_ / "garbage.pem", "-----BEGIN CERTIFICATE-----\nnot base64\n");
  const std::string cert = "--tls-cert=" + pki_["server.crt"];
  const std::string key = "--tls-key=" + pki_["server.key"];
  const struct {
    std::vector<std::string> flags;
    std::string reason, names;
  } cases[] = {
      {{"--tls-cert=" + (dir_ / "missing.crt"), key}, "TLS_FILE_UNREADABLE", dir_ / "missing.crt"},
      {{cert, "--tls-key=" + (dir_ / "missing.key")}, "TLS_FILE_UNREADABLE", "--tls-key"},
      {{"--tls-cert=" + (dir_ / "garbage.pem"), key}, "TLS_INVALID_PEM", "--tls-cert"},
      {{cert, "--tls-key=" + pki_["server.crt"]}, "TLS_INVALID_PEM", "private key"},
      {{cert, "--tls-key=" + pki_["client.key"]}, "TLS_KEY_MISMATCH", pki_["client.key"]},
      {{cert}, "INVALID_FLAG", "--tls-key"},
      {{"--tls-client-ca=" + pki_["ca.crt"]}, "INVALID_FLAG", "--tls-cert"},
      {{cert, key, "--tls-client-ca=" + (dir_ / "garbage.pem")},
       "TLS_INVALID_PEM",
       "--tls-client-ca"},
  };
  for (const auto& c : cases) {
    auto [code, output] = FailedStart(c.flags);
    EXPECT_EQ(code, 1) << output;
    EXPECT_THAT(output, HasSubstr("[" + c.reason + "]"));
    EXPECT_THAT(output, HasSubstr(c.names));
    EXPECT_THAT(output, ::testing::Not(HasSubstr("listening")));
  }
}

TEST_F(SecurityTest, TheCliTalksTlsWithAClientCertificateAndAToken) {
  std::vector<std::string> flags = pki_.ServerFlags(/*mutual=*/true);
  flags.push_back("--tokens=" + TokensFile(dir_, {{"alice", kAlice}}));
  Start(flags, pki_.Client("client"));
  const std::string cli =
      fmt::format("{}/trajopt --server {} --tls-ca {} --tls-cert {} --tls-key {}", BinDir(),
                  server_->address(), pki_["ca.crt"], pki_["client.crt"], pki_["client.key"]);
  // The health probe needs no token.
  auto [health_code, health] = RunCommand(cli + " health");
  EXPECT_EQ(health_code, 0) << health;
  EXPECT_THAT(health, HasSubstr("SERVING"));
  const std::string add = " robots add " + Demo().urdf + " --srdf " + Demo().srdf;
  auto [refused_code, refused] = RunCommand(cli + add);
  EXPECT_EQ(refused_code, 1) << refused;
  EXPECT_THAT(refused, HasSubstr("UNAUTHENTICATED [MISSING_TOKEN]"));
  auto [added_code, added] = RunCommand(fmt::format("TRAJOPT_TOKEN={} {}{}", kAlice, cli, add));
  EXPECT_EQ(added_code, 0) << added;
  EXPECT_THAT(added, HasSubstr("sha256:"));
  // The environment variables the image's HEALTHCHECK reads under compose.
  auto [env_code, env_health] = RunCommand(fmt::format(
      "TRAJOPT_TLS_CA={} TRAJOPT_CLIENT_CERT={} TRAJOPT_CLIENT_KEY={} {}/trajopt --server {} "
      "--timeout-s 3 health",
      pki_["ca.crt"], pki_["client.crt"], pki_["client.key"], BinDir(), server_->address()));
  EXPECT_EQ(env_code, 0) << env_health;
}

// ------------------------------------------------------------------- tokens

TEST_F(SecurityTest, EveryCallButHealthNeedsABearerTokenFromTheFile) {
  StartTenants({}, /*preloaded=*/true);
  auto anonymous = Connect({});
  auto stranger = Connect(Token("not-a-token-of-this-server"));
  auto demo = client::RobotRequestFromFiles(Demo().urdf, Demo().srdf);
  ASSERT_TRUE(demo.ok()) << demo.status();
  v1::PlanRequest plan;
  plan.set_robot_id("sha256:0");
  for (auto [client, reason] :
       {std::pair{anonymous.get(), "MISSING_TOKEN"}, std::pair{stranger.get(), "UNKNOWN_TOKEN"}}) {
    const auto expected = std::pair{kUnauthenticated, std::string(reason)};
    EXPECT_EQ(CodeAndReason(client->RegisterRobot(*demo).status()), expected);
    EXPECT_EQ(CodeAndReason(client->GetRobot("sha256:0").status()), expected);
    EXPECT_EQ(CodeAndReason(client->CreateScene(v1::Scene()).status()), expected);
    EXPECT_EQ(CodeAndReason(client->Plan(plan).status()), expected);
    EXPECT_EQ(CodeAndReason(client->PlanStream(plan, nullptr).status()), expected);
    EXPECT_EQ(CodeAndReason(client->ListCells().status()), expected);
    EXPECT_EQ(CodeAndReason(client->PlanInCell(ArmTask("c")).status()), expected);
    auto serving = client->Health();
    ASSERT_TRUE(serving.ok()) << serving.status();
    EXPECT_TRUE(*serving);
  }
  EXPECT_TRUE(alice_->RegisterRobot(*demo).ok());
  const std::string metrics = HttpGet(server_->metrics_port(), "/metrics");
  EXPECT_THAT(metrics,
              HasSubstr(R"(trajopt_requests_total{method="Plan",code="UNAUTHENTICATED"} 2)"));
  EXPECT_THAT(server_->logs(), HasSubstr("tenant=alice"));
  EXPECT_THAT(server_->logs(), HasSubstr("reason=UNKNOWN_TOKEN"));
}

TEST_F(SecurityTest, TokensWithoutTlsAreRefusedOutsideLoopback) {
  const std::string tokens = "--tokens=" + TokensFile(dir_, {{"alice", kAlice}});
  auto [code, output] = RunCommand(fmt::format(
      "{}/trajopt-server --listen=0.0.0.0:0 --metrics-listen=off {}", BinDir(), tokens));
  EXPECT_EQ(code, 1) << output;
  EXPECT_THAT(output, HasSubstr("[TOKENS_NEED_TLS]"));
  // Over TLS they are fine on any interface.
  std::vector<std::string> flags = pki_.ServerFlags();
  flags.push_back(tokens);
  Start(flags, pki_.Client(), "0.0.0.0");
  auto robot = Connect(pki_.Client("", kAlice))
                   ->RegisterRobot(*client::RobotRequestFromFiles(Demo().urdf, Demo().srdf));
  EXPECT_TRUE(robot.ok()) << robot.status();
}

TEST_F(SecurityTest, AMalformedTokensFileStopsTheStartNamingTheLine) {
  const std::string hash(64, 'a');
  const struct {
    std::string text, says;
  } cases[] = {
      {"alice " + hash + "\nbob\n", "line 2: expected 'TENANT SHA256HEX'"},
      {"al/ice " + hash + "\n", "line 1: the tenant name"},
      {"alice " + hash.substr(1) + "\n", "line 1: the hash must be 64 hex digits"},
      {"alice " + std::string(64, 'g') + "\n", "line 1: the hash must be 64 hex digits"},
      {"alice " + hash + "\nbob " + hash + "\n", "line 2: this hash is listed already"},
      {"# nobody\n", "lists no token"},
  };
  for (const auto& c : cases) {
    WriteFile(dir_ / "tokens", c.text);
    auto [code, output] = FailedStart({"--tokens=" + (dir_ / "tokens")});
    EXPECT_EQ(code, 1) << output;
    EXPECT_THAT(output, HasSubstr("[TOKENS_FILE_INVALID]"));
    EXPECT_THAT(output, HasSubstr(c.says));
  }
  auto [code, output] = FailedStart({"--tokens=" + (dir_ / "absent")});
  EXPECT_THAT(output, HasSubstr("[TOKENS_FILE_UNREADABLE]"));
  auto [limit_code, limit] = FailedStart({"--tenant-max-plans=2"});
  EXPECT_EQ(limit_code, 1) << limit;
  EXPECT_THAT(limit, HasSubstr("without --tokens there are none"));
}

TEST(TenantTokens, AcceptsOnlyTheBearerSchemeAndAKnownToken) {
  char path[] = "/tmp/trajopt-tokens-XXXXXX";
  const int fd = mkstemp(path);
  close(fd);
  auto [code, hash] = RunCommand("printf %s s3cret | sha256sum");
  ASSERT_EQ(code, 0) << hash;
  WriteFile(path, "ops " + hash.substr(0, 64) + "\nother " + std::string(64, 'A') + "\n");
  auto tokens = server::TenantTokens::Load(path);
  std::remove(path);
  ASSERT_TRUE(tokens.ok()) << tokens.status();
  EXPECT_EQ(tokens->tenant_count(), 2);
  const auto authenticate = [&](const std::string& value) {
    std::multimap<grpc::string_ref, grpc::string_ref> metadata;
    if (!value.empty()) metadata.emplace("authorization", value);
    return tokens->Authenticate(metadata);
  };
  auto ops = authenticate("Bearer s3cret");
  ASSERT_TRUE(ops.ok()) << ops.status();
  EXPECT_EQ(*ops, "ops");
  EXPECT_TRUE(authenticate("bearer s3cret").ok());  // the scheme is case-insensitive
  EXPECT_EQ(ReasonOf(authenticate("").status()), "MISSING_TOKEN");
  EXPECT_EQ(ReasonOf(authenticate("Basic s3cret").status()), "MISSING_TOKEN");
  EXPECT_EQ(ReasonOf(authenticate("Bearer ").status()), "MISSING_TOKEN");
  EXPECT_EQ(ReasonOf(authenticate("Bearer s3cret ").status()), "UNKNOWN_TOKEN");
  EXPECT_EQ(ReasonOf(authenticate("Bearer S3CRET").status()), "UNKNOWN_TOKEN");
}

TEST(IsLoopback, KnowsLoopbackAddressesFromTheOthers) {
  for (const char* address : {"127.0.0.1:50051", "127.1.2.3:1", "[::1]:50051", "localhost:0",
                              "[::ffff:127.0.0.1]:5", "unix:/run/trajopt.sock"}) {
    EXPECT_TRUE(server::IsLoopback(address)) << address;
  }
  for (const char* address : {"0.0.0.0:50051", "[::]:50051", ":50051", "10.0.0.1:50051",
                              "example.com:50051", "128.0.0.1:1", "garbage"}) {
    EXPECT_FALSE(server::IsLoopback(address)) << address;
  }
}

// ----------------------------------------------------------------- tenants

TEST_F(SecurityTest, AnotherTenantsRobotsScenesAndCellsAreNotFoundLikeMissingOnes) {
  StartTenants();
  auto demo = client::RobotRequestFromFiles(Demo().urdf, Demo().srdf);
  ASSERT_TRUE(demo.ok()) << demo.status();
  Problem problem = RegisterDemo(*alice_);
  const std::string robot_id = problem.robot.robot_id();
  const std::string missing_robot = "sha256:" + std::string(64, '0');
  // The same code, reason and message (but for the id) as an id nobody has.
  const auto same_as_missing = [](const Status& other, const Status& missing, const std::string& id,
                                  const std::string& missing_id) {
    EXPECT_EQ(CodeAndReason(other), CodeAndReason(missing));
    EXPECT_EQ(other.code(), kNotFound);
    std::string message(other.message());
    message.replace(message.find(id), id.size(), missing_id);
    EXPECT_EQ(message, missing.message());
  };

  same_as_missing(bob_->GetRobot(robot_id).status(), bob_->GetRobot(missing_robot).status(),
                  robot_id, missing_robot);
  v1::PlanRequest bobs_plan = problem.request;
  bobs_plan.clear_scene();
  same_as_missing(bob_->Plan(bobs_plan).status(),
                  bob_->Plan([&] {
                        v1::PlanRequest p = bobs_plan;
                        p.set_robot_id(missing_robot);
                        return p;
                      }())
                      .status(),
                  robot_id, missing_robot);
  v1::Scene framed;
  framed.mutable_frame()->set_robot_id(robot_id);
  EXPECT_EQ(CodeAndReason(bob_->CreateScene(framed).status()),
            (std::pair{kNotFound, std::string("UNKNOWN_ROBOT")}));

  // Scenes: alice's scene is not bob's, and bob may use the same id.
  const std::string scene_id = problem.scene.scene_id();
  v1::UpdateSceneRequest update;
  update.set_scene_id(scene_id);
  update.set_expected_version(1);
  EXPECT_EQ(CodeAndReason(bob_->UpdateScene(update).status()),
            (std::pair{kNotFound, std::string("UNKNOWN_SCENE")}));
  v1::Scene bobs_scene;
  bobs_scene.set_scene_id(scene_id);
  auto created = bob_->CreateScene(bobs_scene);
  ASSERT_TRUE(created.ok()) << created.status();
  EXPECT_EQ(created->version(), 1);

  // Bob registers the same robot: a copy of his own, which he may delete.
  auto bobs_robot = bob_->RegisterRobot(*demo);
  ASSERT_TRUE(bobs_robot.ok()) << bobs_robot.status();
  EXPECT_EQ(bobs_robot->robot_id(), robot_id);

  // Cells: bob cannot see alice's, nor build one with a robot he lacks.
  auto cell = alice_->CreateCell(OneArm("shared-name", robot_id));
  ASSERT_TRUE(cell.ok()) << cell.status();
  const auto unknown_cell = std::pair{kNotFound, std::string("UNKNOWN_CELL")};
  EXPECT_EQ(CodeAndReason(bob_->GetCell("shared-name").status()), unknown_cell);
  EXPECT_EQ(CodeAndReason(bob_->PlanInCell(ArmTask("shared-name")).status()), unknown_cell);
  v1::CommitMotionRequest commit;
  commit.set_cell_id("shared-name");
  commit.set_expected_revision(1);
  commit.mutable_motion()->set_robot("arm");
  EXPECT_EQ(CodeAndReason(bob_->CommitMotion(commit).status()), unknown_cell);
  EXPECT_EQ(CodeAndReason(bob_->DeleteCell("shared-name")), unknown_cell);
  auto bobs_cells = bob_->ListCells();
  ASSERT_TRUE(bobs_cells.ok()) << bobs_cells.status();
  EXPECT_TRUE(bobs_cells->empty());
  auto bobs_cell = bob_->CreateCell(OneArm("shared-name", robot_id));
  ASSERT_TRUE(bobs_cell.ok()) << bobs_cell.status();
  EXPECT_EQ(bobs_cell->cell_id(), "shared-name");

  // Bob's deletions touch only what is his.
  EXPECT_TRUE(bob_->DeleteCell("shared-name").ok());
  v1::DeleteRobotRequest delete_robot;
  auto stub = v1::RobotService::NewStub(
      grpc::CreateChannel(server_->address(), grpc::InsecureChannelCredentials()));
  grpc::ClientContext bob_context;
  bob_context.AddMetadata("authorization", std::string("Bearer ") + kBob);
  delete_robot.set_robot_id(robot_id);
  v1::DeleteRobotResponse deleted;
  EXPECT_TRUE(stub->DeleteRobot(&bob_context, delete_robot, &deleted).ok());

  auto alices_cell = alice_->GetCell("shared-name");
  ASSERT_TRUE(alices_cell.ok()) << alices_cell.status();
  auto planned = alice_->PlanInCell(ArmTask("shared-name"));
  ASSERT_TRUE(planned.ok()) << planned.status();
  EXPECT_TRUE(planned->result().success());
  auto alices_plan = alice_->Plan(problem.request);
  ASSERT_TRUE(alices_plan.ok()) << alices_plan.status();
  EXPECT_EQ(CodeAndReason(bob_->GetRobot(robot_id).status()),
            (std::pair{kNotFound, std::string("UNKNOWN_ROBOT")}));
}

TEST_F(SecurityTest, RobotsLoadedAtStartAreSharedByEveryTenantAndDeletedByNone) {
  StartTenants({}, /*preloaded=*/true);
  Problem alices = RegisterDemo(*alice_);
  Problem bobs = RegisterDemo(*bob_);
  // One robot, the preloaded demo arm, which registering again did not copy.
  EXPECT_EQ(alices.robot.robot_id(), bobs.robot.robot_id());
  v1::ListRobotsResponse listed;
  auto stub = v1::RobotService::NewStub(
      grpc::CreateChannel(server_->address(), grpc::InsecureChannelCredentials()));
  for (const char* token : {kAlice, kBob}) {
    grpc::ClientContext context;
    context.AddMetadata("authorization", std::string("Bearer ") + token);
    ASSERT_TRUE(stub->ListRobots(&context, v1::ListRobotsRequest(), &listed).ok());
    ASSERT_EQ(listed.robots_size(), 1);
    EXPECT_EQ(listed.robots(0).robot_id(), alices.robot.robot_id());
  }
  auto planned = bob_->Plan(bobs.request);
  ASSERT_TRUE(planned.ok()) << planned.status();
  EXPECT_TRUE(planned->result().success());

  grpc::ClientContext context;
  context.AddMetadata("authorization", std::string("Bearer ") + kAlice);
  v1::DeleteRobotRequest request;
  request.set_robot_id(alices.robot.robot_id());
  v1::DeleteRobotResponse response;
  const Status denied = client::FromGrpc(stub->DeleteRobot(&context, request, &response));
  EXPECT_EQ(CodeAndReason(denied),
            (std::pair{absl::StatusCode::kPermissionDenied, std::string("SHARED_ROBOT")}));
  EXPECT_TRUE(bob_->GetRobot(alices.robot.robot_id()).ok());
}

// ------------------------------------------------------------------ quotas

TEST_F(SecurityTest, ATenantPastItsPlansInFlightIsRefusedAndTheOthersAreNot) {
  StartTenants({"--workers=1", "--queue-depth=8", "--tenant-max-plans=1"}, /*preloaded=*/true);
  Problem alices = RegisterDemo(*alice_);
  Problem bobs = RegisterDemo(*bob_);
  std::atomic<bool> stop{false};
  auto started = std::make_shared<std::promise<void>>();
  v1::PlanRequest slow_request = Slow(alices.request);
  slow_request.set_request_id("alices-slow-plan");
  auto slow = std::async(std::launch::async, [&] {
    bool first = true;
    return alice_->PlanStream(slow_request, [&](const v1::IterationProgress&) {
      if (first) started->set_value();
      first = false;
      return !stop.load();
    });
  });
  ASSERT_EQ(started->get_future().wait_for(std::chrono::seconds(60)), std::future_status::ready);

  const Status refused = alice_->Plan(alices.request).status();
  EXPECT_EQ(CodeAndReason(refused),
            (std::pair{absl::StatusCode::kResourceExhausted, std::string("TENANT_PLAN_LIMIT")}));
  EXPECT_THAT(std::string(refused.message()), HasSubstr("--tenant-max-plans"));
  // Bob cannot stop her plan: CancelPlan sees his own plans only.
  EXPECT_EQ(CodeAndReason(bob_->CancelPlan("alices-slow-plan").status()),
            (std::pair{absl::StatusCode::kNotFound, std::string("UNKNOWN_PLAN")}));
  // Bob's plan queues behind alice's and runs once she cancels hers.
  auto bobs_plan = std::async(std::launch::async, [&] { return bob_->Plan(bobs.request); });
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  stop = true;  // CancelPlan: her plan ends with its best result so far
  auto stopped = slow.get();
  ASSERT_TRUE(stopped.ok()) << stopped.status();
  EXPECT_EQ(stopped->termination(), v1::TERMINATION_CANCELLED);
  auto planned = bobs_plan.get();
  ASSERT_TRUE(planned.ok()) << planned.status();
  EXPECT_TRUE(planned->result().success());
  // Her slot came back with her answer.
  auto again = alice_->Plan(alices.request);
  EXPECT_TRUE(again.ok()) << again.status();
}

TEST_F(SecurityTest, ATenantPastItsStoredBytesIsRefusedAndTheOthersAreNot) {
  StartTenants({"--tenant-max-scene-bytes=20000", "--tenant-max-robot-bytes=1000"});
  v1::Scene scene;
  for (int i = 0; i < 5; ++i) {  // 2,500 bytes each, counted as the worlds would hold
    v1::SceneObject* box = scene.add_objects();
    box->set_id(fmt::format("box{}", i));
    box->mutable_pose()->mutable_position_m()->set_x(2.0 + i);
    box->mutable_box()->mutable_size_m()->set_x(0.1);
    box->mutable_box()->mutable_size_m()->set_y(0.1);
    box->mutable_box()->mutable_size_m()->set_z(0.1);
  }
  const auto full =
      std::pair{absl::StatusCode::kResourceExhausted, std::string("TENANT_STORAGE_FULL")};
  scene.set_scene_id("first");
  auto first = alice_->CreateScene(scene);
  ASSERT_TRUE(first.ok()) << first.status();
  scene.set_scene_id("second");
  const Status second = alice_->CreateScene(scene).status();
  EXPECT_EQ(CodeAndReason(second), full);
  EXPECT_THAT(std::string(second.message()), HasSubstr("--tenant-max-scene-bytes"));
  // The same scene replaced fits: its old bytes are not counted twice.
  v1::UpdateSceneRequest update;
  update.set_scene_id("first");
  update.set_expected_version(1);
  *update.mutable_objects() = scene.objects();
  EXPECT_TRUE(alice_->UpdateScene(update).ok());
  EXPECT_TRUE(bob_->CreateScene(scene).ok());
  // The demo arm's files are larger than 1000 bytes.
  auto robot = alice_->RegisterRobot(*client::RobotRequestFromFiles(Demo().urdf, Demo().srdf));
  EXPECT_EQ(CodeAndReason(robot.status()), full);
}

// -------------------------------------------------------------- reflection

TEST_F(SecurityTest, ReflectionIsOnForLoopbackOnlyUnlessAsked) {
  Start({});
  EXPECT_EQ(ReflectionStatus(server_->address(), grpc::InsecureChannelCredentials()),
            grpc::StatusCode::OK);
  server_.reset();
  Start(pki_.ServerFlags(), pki_.Client(), "0.0.0.0");
  EXPECT_EQ(ReflectionStatus(server_->address(), TrustingCa(pki_)),
            grpc::StatusCode::UNIMPLEMENTED);
  EXPECT_THAT(server_->logs(), HasSubstr("reflection=off"));
  server_.reset();
  std::vector<std::string> flags = pki_.ServerFlags();
  flags.push_back("--reflection");
  Start(flags, pki_.Client(), "0.0.0.0");
  EXPECT_EQ(ReflectionStatus(server_->address(), TrustingCa(pki_)), grpc::StatusCode::OK);
}

// ------------------------------------------------------------------ deploy

TEST_F(SecurityTest, DeployMakeSecretsMakesWhatTheServerAndItsClientsNeed) {
  const std::string out = dir_ / "secrets";
  auto [code, output] =
      RunCommand(fmt::format("{}/deploy/make-secrets.sh {} alice bob", SourceDir(), out));
  ASSERT_EQ(code, 0) << output;
  EXPECT_THAT(output, HasSubstr("kubectl create secret generic trajopt-server-tls"));
  const auto read = [&](const std::string& name) {
    std::ifstream file(out + "/" + name);
    return std::string(std::istreambuf_iterator<char>(file), {});
  };
  EXPECT_EQ(fs::status(out + "/server.key").permissions() & fs::perms::others_all, fs::perms::none);
  Start({"--tls-cert=" + out + "/server.crt", "--tls-key=" + out + "/server.key",
         "--tls-client-ca=" + out + "/ca.crt", "--tokens=" + out + "/tokens"},
        [&] {
          client::ClientOptions options;
          options.tls_ca_file = out + "/ca.crt";
          options.tls_cert_file = out + "/client.crt";
          options.tls_key_file = out + "/client.key";
          return options;
        }());
  for (const char* tenant : {"alice", "bob"}) {
    client::ClientOptions options;
    options.tls_ca_file = out + "/ca.crt";
    options.tls_cert_file = out + "/client.crt";
    options.tls_key_file = out + "/client.key";
    options.token = read(std::string("token.") + tenant);
    EXPECT_EQ(options.token.size(), 64u);
    auto robot =
        Connect(options)->RegisterRobot(*client::RobotRequestFromFiles(Demo().urdf, Demo().srdf));
    EXPECT_TRUE(robot.ok()) << tenant << ": " << robot.status();
  }
  EXPECT_THAT(server_->logs(), HasSubstr("tenants=2"));
}

// -------------------------------------------------------------------- soak

// Streaming plans from two tenants over mutual TLS with tokens; every one
// must succeed. TRAJOPT_SOAK_S sets the duration (default 10 s).
TEST_F(SecurityTest, SoakOverMutualTlsWithTokensHasNoErrors) {
  const char* soak_s = std::getenv("TRAJOPT_SOAK_S");
  const auto duration = std::chrono::milliseconds(
      static_cast<long long>((soak_s != nullptr ? std::atof(soak_s) : 10.0) * 1e3));
  std::vector<std::string> flags = pki_.ServerFlags(/*mutual=*/true);
  flags.push_back("--tokens=" + TokensFile(dir_, {{"alice", kAlice}, {"bob", kBob}}));
  flags.push_back("--workers=2");
  flags.push_back("--queue-depth=16");
  flags.push_back("--tenant-max-plans=4");
  Start(flags, pki_.Client("client"));
  constexpr int kClientsPerTenant = 4;
  std::atomic<int> plans{0}, events{0}, errors{0};
  std::vector<std::thread> threads;
  const auto until = std::chrono::steady_clock::now() + duration;
  for (const char* token : {kAlice, kBob}) {
    auto tenant = Connect(pki_.Client("client", token));
    const Problem problem = RegisterDemo(*tenant);
    for (int c = 0; c < kClientsPerTenant; ++c) {
      threads.emplace_back([&, problem, client = Connect(pki_.Client("client", token))] {
        while (std::chrono::steady_clock::now() < until) {
          auto result = client->PlanStream(problem.request, [&](const v1::IterationProgress&) {
            ++events;
            return true;
          });
          if (result.ok() && result->success()) {
            ++plans;
          } else {
            ++errors;
            ADD_FAILURE() << (result.ok() ? "plan did not succeed" : result.status().ToString());
          }
        }
      });
    }
  }
  for (std::thread& thread : threads) thread.join();
  std::cout << "soak: " << plans << " plans, " << events << " progress events, " << errors
            << " errors in " << duration.count() / 1e3 << " s\n";
  EXPECT_EQ(errors, 0);
  EXPECT_GT(plans, 0);
}

}  // namespace
}  // namespace trajopt::testing
