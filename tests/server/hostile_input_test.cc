// Random and hostile requests against a real server: whatever comes in, every
// call ends with a status that names a reason, and the server keeps serving.
// A seeded, shortened form of the fuzzing that found the crashes fixed in
// 68f0b96, bd6aacd and fe35c06; it runs under the sanitizers in CI. Without
// the coordinate limit of 68f0b96 its call 415 takes the server down.

#include <cmath>
#include <limits>
#include <random>
#include <string>

#include <fmt/format.h>
#include <gtest/gtest.h>

#include "client/client.h"
#include "tests/server/server_process.h"

namespace trajopt::testing {
namespace {

class Hostile {
 public:
  explicit Hostile(uint64_t seed) : rng_(seed) {}

  int Below(int n) { return static_cast<int>(rng_() % static_cast<uint64_t>(n)); }
  double Uniform(double lo, double hi) {
    return std::uniform_real_distribution<double>(lo, hi)(rng_);
  }
  // Mostly `normal`; one time in eight an extreme or non-finite value.
  double Value(double normal) {
    static constexpr double kExtremes[] = {
        0,   -0.0, -1,   1e-300, 1e300, -1e300, 1e160, std::numeric_limits<double>::infinity(),
        NAN, 1e6,  -1e6, 1e-9};
    return Below(8) == 0 ? kExtremes[Below(std::size(kExtremes))] : normal;
  }
  std::string Name() {
    static const char* kNames[] = {"", "arm", "joint_1", "tool", "nope", "j\u00e9", "world"};
    return kNames[Below(std::size(kNames))];
  }
  void Vector(v1::Vector3* v, double scale) {
    v->set_x(Value(Uniform(-scale, scale)));
    v->set_y(Value(Uniform(-scale, scale)));
    v->set_z(Value(Uniform(-scale, scale)));
  }
  void Object(int i, v1::SceneObject* o) {
    o->set_id(Below(10) == 0 ? Name() : fmt::format("o{}", Below(10) == 0 ? 0 : i));
    Vector(o->mutable_pose()->mutable_position_m(), 1);
    if (Below(2)) {
      auto* q = o->mutable_pose()->mutable_orientation();
      q->set_x(Value(Uniform(-1, 1)));
      q->set_w(Value(Uniform(-1, 1)));
    }
    switch (Below(6)) {
      case 0:
        Vector(o->mutable_box()->mutable_size_m(), 0.4);
        break;
      case 1:
        o->mutable_sphere()->set_radius_m(Value(Uniform(0, 0.3)));
        break;
      case 2:
        o->mutable_capsule()->set_radius_m(Value(Uniform(0, 0.2)));
        o->mutable_capsule()->set_length_m(Value(Uniform(0, 0.5)));
        break;
      case 3:
        for (int k = 0, n = 3 * (Below(12) + Below(2)); k < n; ++k) {
          o->mutable_convex_mesh()->add_vertices_m(Value(Uniform(-0.2, 0.2)));
        }
        break;
      case 4: {
        const int vertices = Below(12);
        for (int k = 0; k < 3 * vertices + Below(2); ++k) {
          o->mutable_triangle_mesh()->add_vertices_m(Value(Uniform(-0.3, 0.3)));
        }
        for (int k = 0, n = 3 * Below(12); k < n; ++k) {
          o->mutable_triangle_mesh()->add_triangle_vertex_indices(Below(vertices + 2));
        }
        break;
      }
      default:
        break;  // no shape
    }
  }
  void Scene(v1::Scene* scene) {
    for (int i = 0, n = Below(8); i < n; ++i) Object(i, scene->add_objects());
  }
  // `valid` (the demo problem) with some of its fields made strange.
  v1::PlanRequest Plan(const v1::PlanRequest& valid) {
    v1::PlanRequest r = valid;
    if (Below(10) == 0) r.set_group(Name());
    if (Below(2)) {
      r.clear_scene();
      Scene(r.mutable_inline_scene());
    }
    for (double& p : *r.mutable_start()->mutable_positions()) p = Value(p);
    if (Below(6) == 0) r.mutable_start()->add_positions(0.1);
    switch (Below(4)) {
      case 0: {
        auto* goal = r.mutable_goal()->mutable_pose();
        goal->set_link(Below(3) ? "tool" : Name());
        Vector(goal->mutable_target_pose()->mutable_position_m(), 1);
        break;
      }
      case 1: {
        auto* goal = r.mutable_goal()->mutable_orientation();
        goal->set_link(Below(3) ? "tool" : Name());
        goal->mutable_target_orientation()->set_w(Value(1));
        break;
      }
      default:
        for (double& p : *r.mutable_goal()->mutable_joint()->mutable_state()->mutable_positions()) {
          p = Value(p);
        }
    }
    if (Below(3) == 0) r.set_num_steps(Below(4) == 0 ? static_cast<int>(rng_()) : Below(40));
    if (Below(3) == 0) {
      r.mutable_costs()->mutable_joint_acceleration_coeff()->set_value(Value(1));
      r.mutable_costs()->mutable_joint_velocity_coeff()->set_value(Value(1));
    }
    if (Below(4) == 0) {
      auto* c = r.add_orientation_constraints();
      c->set_link(Below(3) ? "tool" : Name());
      Vector(c->mutable_axis_l(), 1);
      Vector(c->mutable_direction_w(), 1);
      c->set_tolerance_rad(Value(0.3));
    }
    if (Below(4) == 0) {
      r.mutable_collision()->mutable_safety_margin_m()->set_value(Value(0.02));
      r.mutable_collision()->mutable_coeff()->set_value(Value(20));
    }
    r.set_init_strategy(static_cast<v1::InitStrategy>(Below(6)));
    if (Below(4) == 0) {
      r.mutable_sco()->mutable_max_iterations()->set_value(Below(30));
      r.mutable_sco()->mutable_initial_trust_region()->set_value(Value(0.1));
      r.mutable_sco()->mutable_initial_penalty()->set_value(Value(10));
    }
    return r;
  }

 private:
  std::mt19937_64 rng_;
};

// Codes that say the server failed rather than the request.
bool ServerFault(absl::StatusCode code) {
  return code == absl::StatusCode::kUnavailable || code == absl::StatusCode::kInternal ||
         code == absl::StatusCode::kUnknown || code == absl::StatusCode::kDeadlineExceeded;
}

TEST(HostileInput, EveryCallEndsWithAReasonAndTheServerKeepsServing) {
  ServerProcess server({"--workers=2"});
  ASSERT_TRUE(server.ready()) << server.logs();
  auto client = server.Connect();
  const Problem demo = RegisterDemo(*client);
  Hostile hostile(20261213);
  int ok = 0, rejected = 0;
  auto judge = [&](const Status& status, int call) {
    if (status.ok()) {
      ++ok;
      return;
    }
    ++rejected;
    EXPECT_FALSE(ServerFault(status.code())) << "call " << call << ": " << status;
    EXPECT_FALSE(ReasonOf(status).empty()) << "call " << call << ": " << status;
    EXPECT_FALSE(status.message().empty()) << "call " << call;
  };
  for (int call = 0; call < 600; ++call) {
    if (hostile.Below(5) == 0) {
      v1::Scene scene;
      hostile.Scene(&scene);
      judge(client->CreateScene(scene).status(), call);
    } else {
      const v1::PlanRequest request = hostile.Plan(demo.request);
      judge(hostile.Below(2)
                ? client->Plan(request).status()
                : client->PlanStream(request, [](const v1::IterationProgress&) { return true; })
                      .status(),
            call);
    }
    auto serving = client->Health();
    ASSERT_TRUE(serving.ok() && *serving) << "after call " << call << ":\n" << server.logs();
  }
  // Both kinds of outcome were exercised (64 plans and scenes were accepted,
  // 536 rejected), and the demo still plans.
  EXPECT_GT(ok, 40);
  EXPECT_GT(rejected, 300);
  auto after = client->Plan(demo.request);
  ASSERT_TRUE(after.ok()) << after.status();
  EXPECT_TRUE(after->result().success());
}

}  // namespace
}  // namespace trajopt::testing
