// Work bounded before it runs, over loopback against real servers: the
// memory governor (--memory-budget-mb) refuses a plan whose estimated peak
// does not fit the budget and gives a plan's share back when it ends; a
// gzip bomb is refused before it is inflated; bytes that are no request
// are INVALID_ARGUMENT / MALFORMED_REQUEST.

#include <sys/types.h>

#include <atomic>
#include <chrono>
#include <fstream>
#include <future>
#include <iostream>
#include <string>

#include <fmt/format.h>
#include <gmock/gmock.h>
#include <grpcpp/generic/generic_stub.h>
#include <grpcpp/grpcpp.h>
#include <gtest/gtest.h>

#include "client/client.h"
#include "google/rpc/error_details.pb.h"
#include "google/rpc/status.pb.h"
#include "tests/server/server_process.h"

namespace trajopt::testing {
namespace {

using ::testing::HasSubstr;
namespace v1 = ::trajopt::v1;

std::pair<absl::StatusCode, std::string> CodeAndReason(const Status& status) {
  return {status.code(), ReasonOf(status)};
}

// A chain of `joints` revolute joints 1 cm apart, each link a 2 cm box, and
// the SRDF group "arm" of all of them.
v1::RegisterRobotRequest Chain(int joints) {
  std::string urdf = R"(<?xml version="1.0"?><robot name="chain">)";
  for (int i = 0; i <= joints; ++i) {
    urdf += fmt::format(
        R"(<link name="l{}"><collision><geometry><box size="0.02 0.02 0.02"/></geometry>)"
        "</collision></link>",
        i);
  }
  for (int i = 1; i <= joints; ++i) {
    urdf += fmt::format(
        R"(<joint name="j{0}" type="revolute"><parent link="l{1}"/><child link="l{0}"/>)"
        R"(<origin xyz="0 0 0.01"/><axis xyz="1 0 0"/>)"
        R"(<limit lower="-3" upper="3" effort="1" velocity="1"/></joint>)",
        i, i - 1);
  }
  urdf += "</robot>";
  v1::RegisterRobotRequest request;
  request.set_urdf(urdf);
  request.set_srdf(fmt::format(R"(<?xml version="1.0"?><robot name="chain"><group name="arm">)"
                               R"(<chain base_link="l0" tip_link="l{}"/></group></robot>)",
                               joints));
  return request;
}

// Every joint of the chain from 0 to 0.1 rad in `steps` waypoints.
v1::PlanRequest ChainPlan(const std::string& robot_id, int joints, int steps) {
  v1::PlanRequest request;
  request.set_robot_id(robot_id);
  request.set_group("arm");
  request.set_num_steps(steps);
  request.set_init_strategy(v1::INIT_STRATEGY_STRAIGHT_LINE);
  auto* goal = request.mutable_goal()->mutable_joint()->mutable_state();
  for (int i = 1; i <= joints; ++i) {
    request.mutable_start()->add_joint_names(fmt::format("j{}", i));
    request.mutable_start()->add_positions(0);
    goal->add_joint_names(fmt::format("j{}", i));
    goal->add_positions(0.1);
  }
  return request;
}

bool HasRetryInfo(const grpc::Status& status) {
  google::rpc::Status details;
  if (!details.ParseFromString(status.error_details())) return false;
  for (const auto& any : details.details()) {
    if (google::rpc::RetryInfo retry; any.UnpackTo(&retry)) return true;
  }
  return false;
}

// The peak resident memory of a process since its last ResetPeak, in bytes.
int64_t PeakRss(pid_t pid) {
  std::ifstream status(fmt::format("/proc/{}/status", pid));
  for (std::string line; std::getline(status, line);) {
    if (line.rfind("VmHWM:", 0) == 0) return std::stoll(line.substr(6)) << 10;
  }
  return -1;
}
void ResetPeak(pid_t pid) { std::ofstream(fmt::format("/proc/{}/clear_refs", pid)) << "5"; }

// A unary call of `method` with `bytes` as its request, as they are.
grpc::Status RawCall(const std::string& address, const std::string& method,
                     const std::string& bytes,
                     grpc_compression_algorithm compression = GRPC_COMPRESS_NONE) {
  grpc::ChannelArguments args;
  args.SetMaxSendMessageSize(-1);
  grpc::GenericStub stub(
      grpc::CreateCustomChannel(address, grpc::InsecureChannelCredentials(), args));
  grpc::ClientContext context;
  context.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(60));
  context.set_compression_algorithm(compression);
  grpc::Slice slice(bytes);
  grpc::ByteBuffer request(&slice, 1);
  grpc::ByteBuffer response;
  std::promise<grpc::Status> done;
  stub.UnaryCall(&context, method, grpc::StubOptions(), &request, &response,
                 [&done](grpc::Status status) { done.set_value(std::move(status)); });
  return done.get_future().get();
}

class HardeningTest : public ::testing::Test {
 protected:
  void TearDown() override {
    if (HasFailure() && server_ != nullptr) std::cerr << "server log:\n" << server_->logs();
  }
  void Start(std::vector<std::string> flags) {
    server_ = std::make_unique<ServerProcess>(flags);
    ASSERT_TRUE(server_->ready()) << server_->logs();
    client_ = server_->Connect();
  }
  std::unique_ptr<ServerProcess> server_;
  std::unique_ptr<client::Client> client_;
};

// A plan whose estimate alone exceeds the budget is refused before it is
// queued, naming its estimate and the budget, with no retry hint; a small
// one is admitted. (Without the governor a 99-joint chain at 20 steps
// grew a Release server by 309 MiB.)
TEST_F(HardeningTest, APlanEstimatedAboveTheBudgetIsRefusedBeforeItRuns) {
  Start({"--workers=1", "--memory-budget-mb=256"});
  auto chain = client_->RegisterRobot(Chain(99));
  ASSERT_TRUE(chain.ok()) << chain.status();
  const auto start = std::chrono::steady_clock::now();
  auto refused = client_->Plan(ChainPlan(chain->robot_id(), 99, 20));
  EXPECT_LT(std::chrono::steady_clock::now() - start, std::chrono::seconds(5));
  EXPECT_EQ(CodeAndReason(refused.status()), std::make_pair(absl::StatusCode::kResourceExhausted,
                                                            std::string("MEMORY_BUDGET_EXCEEDED")));
  EXPECT_THAT(std::string(refused.status().message()), HasSubstr("memory budget of 256 MiB"));
  EXPECT_THAT(std::string(refused.status().message()), HasSubstr("--memory-budget-mb"));
  EXPECT_NE(server_->logs().find("reason=MEMORY_BUDGET_EXCEEDED"), std::string::npos);
  // A short chain plans.
  auto small = client_->RegisterRobot(Chain(3));
  ASSERT_TRUE(small.ok()) << small.status();
  auto planned = client_->Plan(ChainPlan(small->robot_id(), 3, 10));
  EXPECT_TRUE(planned.ok()) << planned.status();
}

// Plans admitted together share the budget: while one long demo plan
// (about 64 MiB estimated) runs, a second one does not fit 100 MiB and is
// refused at once with a retry hint, instead of waiting in the queue; once
// the first has ended its share is free again.
TEST_F(HardeningTest, AdmittedPlansShareTheBudgetUntilTheyEnd) {
  Start({"--workers=2", "--memory-budget-mb=100"});
  Problem problem = RegisterDemo(*client_);
  std::atomic<bool> stop{false};
  std::promise<void> started;
  auto running = std::async(std::launch::async, [&] {
    bool first = true;
    return client_->PlanStream(Slow(problem.request, v1::INIT_STRATEGY_STRAIGHT_LINE),
                               [&](const v1::IterationProgress&) {
                                 if (first) started.set_value();
                                 first = false;
                                 return !stop.load();
                               });
  });
  ASSERT_EQ(started.get_future().wait_for(std::chrono::seconds(60)), std::future_status::ready);

  auto channel = grpc::CreateChannel(server_->address(), grpc::InsecureChannelCredentials());
  auto stub = v1::PlannerService::NewStub(channel);
  grpc::ClientContext context;
  v1::PlanResponse response;
  const grpc::Status second =
      stub->Plan(&context, Slow(problem.request, v1::INIT_STRATEGY_STRAIGHT_LINE), &response);
  EXPECT_EQ(
      CodeAndReason(client::FromGrpc(second)),
      std::make_pair(absl::StatusCode::kResourceExhausted, std::string("MEMORY_BUDGET_EXCEEDED")));
  EXPECT_TRUE(HasRetryInfo(second));
  EXPECT_THAT(second.error_message(), HasSubstr("the 1 plans admitted hold"));
  stop = true;
  auto stopped = running.get();
  ASSERT_TRUE(stopped.ok()) << stopped.status();

  // Given back: the same plan is admitted now (and stopped at once).
  auto again = client_->PlanStream(Slow(problem.request, v1::INIT_STRATEGY_STRAIGHT_LINE),
                                   [](const v1::IterationProgress&) { return false; });
  ASSERT_TRUE(again.ok()) << again.status();
  EXPECT_EQ(again->termination(), v1::TERMINATION_CANCELLED);
}

// 128 MiB of one letter in a Plan, gzip-compressed to about 128 KB: gRPC
// 1.51 checks the compressed size against --max-message-bytes and would
// then inflate all of it. The server refuses compressed requests before it
// reads their message, so its memory does not grow by the bomb's size.
TEST_F(HardeningTest, AGzipBombIsRefusedBeforeItIsInflated) {
  Start({"--workers=1", "--max-message-bytes=1048576"});
  ASSERT_TRUE(client_->Health().ok());
  v1::PlanRequest bomb;
  bomb.set_trajopt_json_problem(std::string(128 << 20, 'a'));
  const std::string bytes = bomb.SerializeAsString();
  bomb.Clear();
  ResetPeak(server_->pid());
  const int64_t before = PeakRss(server_->pid());
  const grpc::Status status =
      RawCall(server_->address(), "/trajopt.v1.PlannerService/Plan", bytes, GRPC_COMPRESS_GZIP);
  const int64_t growth = PeakRss(server_->pid()) - before;
  std::cerr << "gzip bomb of " << (bytes.size() >> 20) << " MiB: server peak RSS grew by "
            << (growth >> 20) << " MiB; " << status.error_code() << " " << status.error_message()
            << "\n";
  EXPECT_EQ(status.error_code(), grpc::StatusCode::UNIMPLEMENTED);
  EXPECT_THAT(status.error_message(), HasSubstr("'gzip' is disabled"));
  EXPECT_LT(growth, int64_t{32} << 20);
  // The server goes on, and uncompressed calls are served.
  EXPECT_TRUE(client_->Health().ok());
  Problem problem = RegisterDemo(*client_);
  EXPECT_TRUE(client_->Plan(problem.request).ok());
}

// Bytes that are no protobuf of the method's request type, to callback
// (Plan, PlanInCell) and synchronous (GetRobot) methods alike.
TEST_F(HardeningTest, UndecodableRequestsAreInvalidArgumentMalformedRequest) {
  Start({"--workers=1"});
  // A length-delimited field 1 longer than the message; a bare 0xff tag;
  // a varint that never ends.
  const std::string garbage[] = {std::string("\x0a\xff\xff\xff\x0f", 5), std::string("\xff", 1),
                                 std::string(12, '\xff')};
  for (const char* method :
       {"/trajopt.v1.PlannerService/Plan", "/trajopt.v1.CellService/PlanInCell",
        "/trajopt.v1.RobotService/GetRobot"}) {
    for (const std::string& bytes : garbage) {
      SCOPED_TRACE(fmt::format("{} {}", method, bytes.size()));
      const grpc::Status status = RawCall(server_->address(), method, bytes);
      EXPECT_EQ(
          CodeAndReason(client::FromGrpc(status)),
          std::make_pair(absl::StatusCode::kInvalidArgument, std::string("MALFORMED_REQUEST")));
      EXPECT_THAT(status.error_message(), HasSubstr(method));
    }
  }
  EXPECT_NE(server_->logs().find("method=Plan duration_ms="), std::string::npos);
  EXPECT_NE(server_->logs().find("reason=MALFORMED_REQUEST"), std::string::npos);
  // A well-formed request still goes through.
  Problem problem = RegisterDemo(*client_);
  EXPECT_TRUE(client_->Plan(problem.request).ok());
}

}  // namespace
}  // namespace trajopt::testing
