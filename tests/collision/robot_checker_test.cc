#include "engine/collision/robot_checker.h"

#include <algorithm>
#include <limits>
#include <random>

#include <gtest/gtest.h>

#include "engine/collision/validator.h"
#include "engine/kinematics/kinematics_state.h"
#include "tests/collision/mbm_scene.h"
#include "tests/support/shared_data.h"

namespace trajopt::collision {
namespace {

using kinematics::ForwardKinematics;
using kinematics::KinematicsState;
using kinematics::RobotModel;

constexpr char kBookshelf[] = "benchmarks/mbm_panda/bookshelf_tall_panda/";

// The Panda among the bookshelf_tall obstacles of problem 0001.
struct PandaInBookshelf {
  std::shared_ptr<const RobotModel> model;
  std::shared_ptr<const RobotCollisionModel> robot;
  Scene scene;
  CollisionWorld world;
  Eigen::VectorXd start;
};

PandaInBookshelf Load(const std::string& shared) {
  PandaInBookshelf p;
  auto model = testing::LoadPanda(shared);
  EXPECT_TRUE(model.ok()) << model.status();
  p.model = *model;
  auto robot = RobotCollisionModel::Build(p.model);
  EXPECT_TRUE(robot.ok()) << robot.status();
  p.robot = *robot;
  auto scene = testing::ReadMbmScene(shared + "/" + kBookshelf + "scene0001.yaml");
  EXPECT_TRUE(scene.ok()) << scene.status();
  p.scene = *scene;
  auto world = CollisionWorld::FromScene(p.scene);
  EXPECT_TRUE(world.ok()) << world.status();
  p.world = std::move(*world);
  auto start = testing::ReadMbmStart(*p.model, shared + "/" + kBookshelf + "request0001.yaml");
  EXPECT_TRUE(start.ok()) << start.status();
  p.start = *start;
  return p;
}

#define LOAD_PANDA_OR_SKIP(var)                                  \
  TRAJOPT_REQUIRE_SHARED(shared_panda_, "robots/panda");         \
  TRAJOPT_REQUIRE_SHARED(shared_scene_, kBookshelf);             \
  PandaInBookshelf var = Load(*::trajopt::testing::SharedDir()); \
  ASSERT_NE(var.model, nullptr)

double MinDistance(const std::vector<Contact>& contacts, bool self) {
  double d = std::numeric_limits<double>::infinity();
  for (const Contact& c : contacts) {
    if ((c.object < 0) == self) d = std::min(d, c.distance_m);
  }
  return d;
}

const Contact* FindPair(const std::vector<Contact>& contacts, int link, int geometry, int object) {
  for (const Contact& c : contacts) {
    if (c.link == link && c.geometry == geometry && c.object == object) return &c;
  }
  return nullptr;
}

TEST(RobotCollisionChecker, PandaStartConfigurationIsClearOfTheBookshelf) {
  LOAD_PANDA_OR_SKIP(p);
  EXPECT_EQ(p.world.num_live_objects(), 15);
  KinematicsState state(*p.model);
  ForwardKinematics(*p.model, p.start, &state);
  RobotCollisionChecker checker(p.robot, &p.world);
  std::vector<Contact> contacts;
  checker.DiscreteContacts(state, {.check_distance_m = 10.0}, &contacts);
  ASSERT_FALSE(contacts.empty());
  EXPECT_GT(MinDistance(contacts, /*self=*/false), 0.0);
  EXPECT_GT(MinDistance(contacts, /*self=*/true), 0.0);
  EXPECT_FALSE(checker.InCollision(state));

  auto validator = ValidatorRobot::Build(p.model);
  ASSERT_TRUE(validator.ok()) << validator.status();
  auto verdict = ValidateTrajectory(**validator, p.scene, std::vector<Eigen::VectorXd>{p.start});
  ASSERT_TRUE(verdict.ok()) << verdict.status();
  EXPECT_TRUE(verdict->collision_free);
  EXPECT_TRUE(verdict->within_limits);
}

TEST(RobotCollisionChecker, ReportsOnlyPairsWithinTheCheckDistance) {
  LOAD_PANDA_OR_SKIP(p);
  KinematicsState state(*p.model);
  ForwardKinematics(*p.model, p.start, &state);
  RobotCollisionChecker checker(p.robot, &p.world);
  std::vector<Contact> all, near;
  checker.DiscreteContacts(state, {.check_distance_m = 10.0}, &all);
  const long long calls_all = checker.stats().narrowphase_calls;
  checker.ResetStats();
  const double d_check = 0.3;
  checker.DiscreteContacts(state, {.check_distance_m = d_check}, &near);
  EXPECT_LT(checker.stats().narrowphase_calls, calls_all);
  const auto expected = std::count_if(all.begin(), all.end(),
                                      [&](const Contact& c) { return c.distance_m < d_check; });
  EXPECT_EQ(static_cast<long long>(near.size()), expected);
  for (const Contact& c : near) EXPECT_LT(c.distance_m, d_check);
}

TEST(RobotCollisionChecker, ContactNormalTimesJacobianMatchesFiniteDifferences) {
  LOAD_PANDA_OR_SKIP(p);
  RobotCollisionChecker checker(p.robot, &p.world);
  KinematicsState state(*p.model);
  std::mt19937 rng(11);
  std::normal_distribution<double> gauss;
  Eigen::MatrixXd J(3, p.model->num_dofs());
  std::vector<Contact> contacts, plus, minus;
  const double h = 1e-6;
  int checked = 0;
  for (int trial = 0; trial < 5; ++trial) {
    Eigen::VectorXd q = p.start;
    for (int d = 0; d < q.size(); ++d) q(d) += 0.3 * gauss(rng);
    Eigen::VectorXd dq(q.size());
    for (int d = 0; d < q.size(); ++d) dq(d) = gauss(rng);
    ForwardKinematics(*p.model, q, &state);
    checker.DiscreteContacts(state, {.check_distance_m = 0.5, .self = false}, &contacts);
    ForwardKinematics(*p.model, q + h * dq, &state);
    checker.DiscreteContacts(state, {.check_distance_m = 0.6, .self = false}, &plus);
    ForwardKinematics(*p.model, q - h * dq, &state);
    checker.DiscreteContacts(state, {.check_distance_m = 0.6, .self = false}, &minus);
    ForwardKinematics(*p.model, q, &state);
    for (const Contact& c : contacts) {
      if (c.distance_m < 1e-3) continue;  // keep to smooth, separated pairs
      const Contact* cp = FindPair(plus, c.link, c.geometry, c.object);
      const Contact* cm = FindPair(minus, c.link, c.geometry, c.object);
      ASSERT_TRUE(cp != nullptr && cm != nullptr);
      const double numeric = (cp->distance_m - cm->distance_m) / (2 * h);
      kinematics::PointJacobian(*p.model, state, c.link, c.p_WA, J);
      const double analytic = c.n_W.dot(J * dq);  // Eq. 19
      EXPECT_NEAR(analytic, numeric, 1e-4 * (1 + std::abs(numeric)))
          << p.model->links()[c.link].name << " vs " << p.world.object_id(c.object);
      ++checked;
    }
  }
  EXPECT_GT(checked, 5);
}

TEST(RobotCollisionChecker, WitnessPointsAreConsistentInWorldAndLocalFrames) {
  LOAD_PANDA_OR_SKIP(p);
  KinematicsState state(*p.model);
  ForwardKinematics(*p.model, p.start, &state);
  RobotCollisionChecker checker(p.robot, &p.world);
  std::vector<Contact> contacts;
  checker.DiscreteContacts(state, {.check_distance_m = 10.0}, &contacts);
  for (const Contact& c : contacts) {
    EXPECT_LT((state.X_WL(c.link) * c.p_LA - c.p_WA).norm(), 1e-9);
    const Eigen::Isometry3d& X_WB =
        c.object >= 0 ? p.world.X_WO(c.object) : state.X_WL(c.other_link);
    EXPECT_LT((X_WB * c.p_BB - c.p_WB).norm(), 1e-9);
    EXPECT_LT((c.p_WB + c.n_W * c.distance_m - c.p_WA).norm(), 1e-9);
    if (c.object < 0) {
      EXPECT_FALSE(p.model->SelfCollisionDisabled(c.link, c.other_link));
    }
  }
}

TEST(RobotCollisionChecker, SweptDistanceBoundsDenselySampledDiscreteDistances) {
  LOAD_PANDA_OR_SKIP(p);
  RobotCollisionChecker checker(p.robot, &p.world);
  KinematicsState s0(*p.model), s1(*p.model), s(*p.model);
  Eigen::VectorXd q0 = p.start, q1 = p.start;
  q1.head(7) += Eigen::VectorXd::LinSpaced(7, 0.15, -0.15);
  q1(0) += 0.4;  // swing towards the shelf
  ForwardKinematics(*p.model, q0, &s0);
  ForwardKinematics(*p.model, q1, &s1);
  std::vector<SweptContact> swept;
  checker.SweptContacts(s0, s1, {.check_distance_m = 0.3}, &swept);
  ASSERT_FALSE(swept.empty());
  std::vector<Contact> discrete;
  for (const SweptContact& c : swept) {
    if (c.object < 0) continue;
    double sampled = std::numeric_limits<double>::infinity();
    for (int i = 0; i <= 100; ++i) {
      ForwardKinematics(*p.model, q0 + (i / 100.0) * (q1 - q0), &s);
      checker.DiscreteContacts(s, {.check_distance_m = 10.0, .self = false}, &discrete);
      const Contact* d = FindPair(discrete, c.link, c.geometry, c.object);
      ASSERT_NE(d, nullptr);
      sampled = std::min(sampled, d->distance_m);
    }
    const std::string pair = p.model->links()[c.link].name + " vs " + p.world.object_id(c.object);
    EXPECT_LE(c.distance_m - c.arc_correction_m, sampled + 1e-9) << pair;
    EXPECT_NEAR(c.distance_m, sampled, 0.02) << pair;
    EXPECT_GE(c.a.world.alpha, 0.0);
    EXPECT_LE(c.a.world.alpha, 1.0);
    EXPECT_LT((s0.X_WL(c.link) * c.a.p0_L - c.a.world.p0_W).norm(), 1e-9);
    EXPECT_LT((s1.X_WL(c.link) * c.a.p1_L - c.a.world.p1_W).norm(), 1e-9);
  }
}

TEST(RobotCollisionChecker, InactiveLinksAreNotReportedAgainstTheWorld) {
  LOAD_PANDA_OR_SKIP(p);
  KinematicsState state(*p.model);
  ForwardKinematics(*p.model, p.start, &state);
  RobotCollisionChecker checker(p.robot, &p.world);
  const auto* group = p.model->FindGroup("panda_arm");
  ASSERT_NE(group, nullptr);
  const std::vector<int> moved = LinksMovedBy(*p.model, group->dofs);
  const int link0 = *p.model->FindLink("panda_link0");
  EXPECT_EQ(std::count(moved.begin(), moved.end(), link0), 0);
  checker.SetActiveLinks(moved);
  std::vector<Contact> contacts;
  checker.DiscreteContacts(state, {.check_distance_m = 10.0}, &contacts);
  ASSERT_FALSE(contacts.empty());
  for (const Contact& c : contacts) {
    EXPECT_NE(c.link, link0);
    EXPECT_TRUE(std::count(moved.begin(), moved.end(), c.link) == 1);
  }
}

// Hulls contain the meshes, so whenever FCL finds the original geometry in
// contact, the optimizer's checker must too.
TEST(RobotCollisionChecker, FindsEveryCollisionTheMeshValidatorFinds) {
  LOAD_PANDA_OR_SKIP(p);
  auto validator = ValidatorRobot::Build(p.model);
  ASSERT_TRUE(validator.ok()) << validator.status();
  RobotCollisionChecker checker(p.robot, &p.world);
  KinematicsState state(*p.model);
  std::mt19937 rng(5);
  int fcl_hits = 0, self_hits = 0;
  for (int trial = 0; trial < 150; ++trial) {
    Eigen::VectorXd q = p.model->default_configuration();
    for (int d = 0; d < q.size(); ++d) {
      std::uniform_real_distribution<double> u(p.model->lower_limits()(d),
                                               p.model->upper_limits()(d));
      q(d) = u(rng);
    }
    auto verdict = ValidateTrajectory(**validator, p.scene, std::vector<Eigen::VectorXd>{q});
    ASSERT_TRUE(verdict.ok()) << verdict.status();
    if (verdict->collision_free) continue;
    ++fcl_hits;
    self_hits += verdict->first_contact->self;
    ForwardKinematics(*p.model, q, &state);
    EXPECT_TRUE(checker.InCollision(state))
        << verdict->first_contact->link << " vs " << verdict->first_contact->other;
  }
  EXPECT_GT(fcl_hits, 10);
  EXPECT_GT(self_hits, 0);
}

}  // namespace
}  // namespace trajopt::collision
