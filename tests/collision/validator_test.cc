#include "engine/collision/validator.h"

#include <cmath>
#include <numbers>
#include <random>
#include <thread>

#include <fmt/format.h>
#include <gtest/gtest.h>

#include "engine/collision/motion_bound.h"
#include "engine/collision/robot_checker.h"
#include "engine/collision/validator_cover.h"
#include "engine/kinematics/kinematics_state.h"
#include "tests/collision/mbm_scene.h"
#include "tests/support/shared_data.h"

namespace trajopt::collision {
namespace {

using kinematics::RobotModel;

std::shared_ptr<const RobotModel> DemoArm() {
  const std::string dir = trajopt::testing::SourceDir() + "/models/demo_arm/";
  auto source = kinematics::RobotSourceFromFiles(dir + "demo_arm.urdf", dir + "demo_arm.srdf");
  EXPECT_TRUE(source.ok()) << source.status();
  auto model = RobotModel::Load(*source);
  EXPECT_TRUE(model.ok()) << model.status();
  return *model;
}

// A 1 cm wall in the plane y = 0, in front of the arm (x from 0.25 to 0.95).
Scene ThinWall() {
  SceneObject wall;
  wall.id = "wall";
  wall.shape = Box{Eigen::Vector3d(0.7, 0.01, 1.0)};
  wall.X_WO.translation() = Eigen::Vector3d(0.6, 0, 0.7);
  return Scene{{wall}};
}

// The arm leans towards +x (joint_2) and swings about z (joint_1) from one
// side of the wall to the other: clear at both waypoints, through it between.
std::vector<Eigen::VectorXd> SwingThroughWall(const RobotModel& model) {
  Eigen::VectorXd a = model.default_configuration();
  a(*model.FindDof("joint_2")) = 0.8;
  Eigen::VectorXd b = a;
  a(*model.FindDof("joint_1")) = -0.6;
  b(*model.FindDof("joint_1")) = 0.6;
  return {a, b};
}

TEST(ValidateTrajectory, FindsAThinWallCrossedBetweenTwoWaypoints) {
  auto model = DemoArm();
  ASSERT_NE(model, nullptr);
  auto robot = ValidatorRobot::Build(model);
  ASSERT_TRUE(robot.ok()) << robot.status();
  const Scene scene = ThinWall();
  const auto waypoints = SwingThroughWall(*model);

  // Each waypoint alone is clear of the wall...
  for (const Eigen::VectorXd& q : waypoints) {
    auto alone = ValidateTrajectory(**robot, scene, std::vector<Eigen::VectorXd>{q});
    ASSERT_TRUE(alone.ok()) << alone.status();
    EXPECT_TRUE(alone->collision_free);
    EXPECT_EQ(alone->states_checked, 1);
  }

  // ...the segment between them is not: found midway, saying who touched what.
  auto dense = ValidateTrajectory(**robot, scene, waypoints);
  ASSERT_TRUE(dense.ok()) << dense.status();
  EXPECT_FALSE(dense->collision_free);
  EXPECT_TRUE(dense->within_limits);
  ASSERT_TRUE(dense->first_contact.has_value());
  EXPECT_GT(dense->first_contact->time, 0.2);
  EXPECT_LT(dense->first_contact->time, 0.8);
  EXPECT_EQ(dense->first_contact->other, "wall");
  EXPECT_FALSE(dense->first_contact->self);
  EXPECT_GE(dense->first_contact->depth_m, 0.0);
  EXPECT_FALSE(model->FindLink(dense->first_contact->link) == std::nullopt);
  // Advanced by distances: far fewer states than the 241 of 0.005 rad steps.
  EXPECT_LT(dense->states_checked, 60);

  // The optimizer's swept query sees the same crossing (Sec. IV-B).
  auto checker_robot = RobotCollisionModel::Build(model);
  ASSERT_TRUE(checker_robot.ok());
  auto world = CollisionWorld::FromScene(scene);
  ASSERT_TRUE(world.ok());
  RobotCollisionChecker checker(*checker_robot, &*world);
  kinematics::KinematicsState s0(*model), s1(*model);
  kinematics::ForwardKinematics(*model, waypoints[0], &s0);
  kinematics::ForwardKinematics(*model, waypoints[1], &s1);
  EXPECT_FALSE(checker.InCollision(s0));
  EXPECT_FALSE(checker.InCollision(s1));
  std::vector<SweptContact> swept;
  checker.SweptContacts(s0, s1, {.check_distance_m = 0.05}, &swept);
  double deepest = 0;
  for (const auto& c : swept) deepest = std::min(deepest, c.distance_m);
  EXPECT_LT(deepest, -0.01);
}

// A plate 1 mm thin, 0.8 m long, swung about z (0.6 rad); a 1 mm cube 0.7 m
// from the axis, on the plate's path halfway between two of the old
// validator's states 0.005 rad apart. At those states the plate passes
// 0.75 mm beside the cube; between them it cuts through it.
TEST(ValidateTrajectory, FindsAThinObstacleBetweenTwoFixedStepSamples) {
  kinematics::RobotSource source;
  source.name = "plate.urdf";
  source.urdf_xml = R"(<robot name="plate"><link name="base"/>
      <joint name="swing" type="revolute"><parent link="base"/><child link="plate"/>
        <axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
      <link name="plate"><collision><origin xyz="0.4 0 0"/>
        <geometry><box size="0.8 0.001 0.05"/></geometry></collision></link></robot>)";
  auto model = RobotModel::Load(source);
  ASSERT_TRUE(model.ok()) << model.status();
  auto robot = ValidatorRobot::Build(*model);
  ASSERT_TRUE(robot.ok()) << robot.status();
  const std::vector<Eigen::VectorXd> swing = {Eigen::VectorXd::Constant(1, -0.3),
                                              Eigen::VectorXd::Constant(1, 0.3)};
  const double old_step = 0.005;
  const double between = 0.0025;  // between the old states at 0 and 0.005 rad
  SceneObject cube{"cube", Box{Eigen::Vector3d::Constant(0.001)}, Eigen::Isometry3d::Identity()};
  cube.X_WO.translation() = 0.7 * Eigen::Vector3d(std::cos(between), std::sin(between), 0);
  auto scene = ValidatorScene::Build(Scene{{cube}});
  ASSERT_TRUE(scene.ok()) << scene.status();

  // The states the fixed-step check visited (every 0.005 rad, 121 of them),
  // each checked alone: all clear of the cube, so it passed the swing.
  const int steps = static_cast<int>(std::ceil(0.6 / old_step));
  ASSERT_EQ(steps, 120);
  for (int k = 0; k <= steps; ++k) {
    const Eigen::VectorXd q = swing[0] + (static_cast<double>(k) / steps) * (swing[1] - swing[0]);
    auto sample = ValidateTrajectory(**robot, **scene, std::vector<Eigen::VectorXd>{q});
    ASSERT_TRUE(sample.ok()) << sample.status();
    EXPECT_TRUE(sample->collision_free) << "old state " << k << " at " << q(0) << " rad";
  }

  // The certified check finds the cube where the plate reaches it: the
  // plate's near face, 0.5 mm off its axis, meets the cube's face, 0.5 mm
  // before its centre, at about 2.5e-3 - 1 mm / 0.7 m rad.
  auto verdict = ValidateTrajectory(**robot, **scene, swing);
  ASSERT_TRUE(verdict.ok()) << verdict.status();
  EXPECT_FALSE(verdict->collision_free);
  ASSERT_TRUE(verdict->first_contact.has_value());
  EXPECT_EQ(verdict->first_contact->link, "plate");
  EXPECT_EQ(verdict->first_contact->other, "cube");
  const double angle = -0.3 + 0.6 * verdict->first_contact->time;
  EXPECT_GT(angle, 0.0);
  EXPECT_LT(angle, old_step);
  EXPECT_NEAR(angle, between - 0.001 / 0.7, 2e-4);
  // And without the cube, the same swing passes.
  auto empty = ValidatorScene::Build(Scene{});
  ASSERT_TRUE(empty.ok());
  auto clear = ValidateTrajectory(**robot, **empty, swing);
  ASSERT_TRUE(clear.ok()) << clear.status();
  EXPECT_TRUE(clear->collision_free);
  EXPECT_EQ(clear->states_checked, 1);
}

// Points whose motion MotionBound bounds: the corners, rims, poles or mesh
// vertices of a part, in its frame.
std::vector<Eigen::Vector3d> SurfacePoints(const Shape& shape) {
  std::vector<Eigen::Vector3d> points;
  auto rim = [&](double radius, double z) {
    for (int i = 0; i < 8; ++i) {
      const double a = i * M_PI / 4;
      points.emplace_back(radius * std::cos(a), radius * std::sin(a), z);
    }
  };
  if (const auto* box = std::get_if<Box>(&shape)) {
    for (int i = 0; i < 8; ++i) {
      points.emplace_back((i & 1 ? 0.5 : -0.5) * box->size_m.x(), (i & 2 ? 0.5 : -0.5) * box->size_m.y(),
                          (i & 4 ? 0.5 : -0.5) * box->size_m.z());
    }
  } else if (const auto* sphere = std::get_if<Sphere>(&shape)) {
    for (int d = 0; d < 3; ++d) {
      points.push_back(sphere->radius_m * Eigen::Vector3d::Unit(d));
      points.push_back(-sphere->radius_m * Eigen::Vector3d::Unit(d));
    }
  } else if (const auto* cyl = std::get_if<Cylinder>(&shape)) {
    rim(cyl->radius_m, cyl->length_m / 2);
    rim(cyl->radius_m, -cyl->length_m / 2);
  } else if (const auto* cap = std::get_if<Capsule>(&shape)) {
    rim(cap->radius_m, cap->length_m / 2);
    points.emplace_back(0, 0, cap->length_m / 2 + cap->radius_m);
  } else if (const auto* mesh = std::get_if<Mesh>(&shape)) {
    points = mesh->triangles->vertices;
  }
  return points;
}

// Along random straight segments inside the limits, no sampled point of any
// part moves farther from where it starts than s times the part's bound, and
// no pair's distance between sampled points shrinks by more than s times the
// pair's bound. Returns the largest displacement / bound ratio seen.
double ExpectMotionBoundHolds(const RobotModel& model, int segments) {
  std::vector<PartPlacement> placements;
  for (int l = 0; l < static_cast<int>(model.links().size()); ++l) {
    for (const auto& c : model.links()[l].collision) placements.push_back({l, c.X_LG, &c.shape});
  }
  const MotionBound bound(model, placements);
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> unit(0, 1);
  auto random_q = [&] {
    Eigen::VectorXd q(model.num_dofs());
    for (int d = 0; d < q.size(); ++d) {
      const double lo = std::max(model.lower_limits()(d), -M_PI);
      const double hi = std::min(model.upper_limits()(d), M_PI);
      q(d) = lo + (hi - lo) * unit(rng);
    }
    return q;
  };
  kinematics::KinematicsState s0(model), s(model);
  double tightest = 0;
  for (int n = 0; n < segments; ++n) {
    const Eigen::VectorXd qa = random_q();
    // Short segments too, where the bound is tight.
    const Eigen::VectorXd qb = qa + (n % 2 == 0 ? 1.0 : 0.05) * (random_q() - qa);
    kinematics::ForwardKinematics(model, qa, &s0);
    auto points_at = [&](const kinematics::KinematicsState& state, size_t g) {
      std::vector<Eigen::Vector3d> out;
      const Eigen::Isometry3d X_WG = state.X_WL(placements[g].link) * placements[g].X_LG;
      for (const Eigen::Vector3d& p : SurfacePoints(*placements[g].shape)) out.push_back(X_WG * p);
      return out;
    };
    for (double f : {0.1, 0.25, 0.5, 0.75, 1.0}) {
      kinematics::ForwardKinematics(model, qa + f * (qb - qa), &s);
      std::vector<std::vector<Eigen::Vector3d>> from, to;
      for (size_t g = 0; g < placements.size(); ++g) {
        from.push_back(points_at(s0, g));
        to.push_back(points_at(s, g));
      }
      for (size_t g = 0; g < placements.size(); ++g) {
        const double b = bound.Part(static_cast<int>(g), s0, qb);
        for (size_t i = 0; i < from[g].size(); ++i) {
          const double moved = (to[g][i] - from[g][i]).norm();
          if (moved > f * b + 1e-12) {
            ADD_FAILURE() << model.links()[placements[g].link].name << " point " << i
                          << " moved " << moved << " > " << f * b << " at s = " << f;
            return 0;
          }
          if (b > 1e-9) tightest = std::max(tightest, moved / (f * b));
        }
      }
      // Pairs: the first vertex of a against every sampled point of b.
      for (size_t a = 0; a < placements.size(); ++a) {
        for (size_t b = a + 1; b < placements.size(); ++b) {
          if (placements[a].link == placements[b].link) continue;
          const double closing = bound.Pair(static_cast<int>(a), static_cast<int>(b), s0, qb);
          for (size_t i = 0; i < from[b].size(); ++i) {
            const double shrunk =
                (from[b][i] - from[a][0]).norm() - (to[b][i] - to[a][0]).norm();
            if (shrunk > f * closing + 1e-12) {
              ADD_FAILURE() << model.links()[placements[a].link].name << " - "
                            << model.links()[placements[b].link].name << " closed by " << shrunk
                            << " > " << f * closing << " at s = " << f;
              return 0;
            }
          }
        }
      }
    }
  }
  return tightest;
}

TEST(MotionBound, BoundsEveryPointOfTheDemoArm) {
  auto model = DemoArm();
  ASSERT_NE(model, nullptr);
  const double tightest = ExpectMotionBoundHolds(*model, 200);
  // Not vacuous: some point moves at least half as far as its bound.
  EXPECT_GT(tightest, 0.5);
}

TEST(MotionBound, BoundsEveryMeshVertexOfThePanda) {
  TRAJOPT_REQUIRE_SHARED(panda, "robots/panda");
  auto model = testing::LoadPanda(*testing::SharedDir());
  ASSERT_TRUE(model.ok()) << model.status();
  const double tightest = ExpectMotionBoundHolds(**model, 40);
  EXPECT_GT(tightest, 0.5);
}

// A prismatic joint below a revolute one: the stroke adds to the radius, and
// a mimic joint's multiplier scales its DOF.
TEST(MotionBound, BoundsPrismaticAndMimicJoints) {
  kinematics::RobotSource source;
  source.name = "slider.urdf";
  source.urdf_xml = R"(<robot name="slider"><link name="base"/>
      <joint name="turn" type="revolute"><parent link="base"/><child link="arm"/>
        <axis xyz="0 0 1"/><limit lower="-3" upper="3" effort="1" velocity="1"/></joint>
      <link name="arm"><collision><origin xyz="0.2 0 0"/>
        <geometry><box size="0.4 0.05 0.05"/></geometry></collision></link>
      <joint name="slide" type="prismatic"><parent link="arm"/><child link="carriage"/>
        <origin xyz="0.4 0 0"/><axis xyz="1 0 0"/>
        <limit lower="-0.3" upper="0.5" effort="1" velocity="1"/></joint>
      <link name="carriage"><collision>
        <geometry><box size="0.1 0.1 0.1"/></geometry></collision></link>
      <joint name="twin" type="prismatic"><parent link="carriage"/><child link="finger"/>
        <axis xyz="0 1 0"/><limit lower="-0.2" upper="0.2" effort="1" velocity="1"/>
        <mimic joint="slide" multiplier="-0.5" offset="0.05"/></joint>
      <link name="finger"><collision><origin xyz="0 0.05 0"/>
        <geometry><sphere radius="0.02"/></geometry></collision></link></robot>)";
  auto model = RobotModel::Load(source);
  ASSERT_TRUE(model.ok()) << model.status();
  ASSERT_EQ((*model)->num_dofs(), 2);
  const double tightest = ExpectMotionBoundHolds(**model, 200);
  EXPECT_GT(tightest, 0.5);
}

// One ValidatorScene, read by four threads at once, gives each the verdict a
// scene built for it alone gives.
TEST(ValidateTrajectory, OneSceneServesConcurrentValidations) {
  auto model = DemoArm();
  ASSERT_NE(model, nullptr);
  auto robot = ValidatorRobot::Build(model);
  ASSERT_TRUE(robot.ok()) << robot.status();
  const Scene scene = ThinWall();
  auto shared = ValidatorScene::Build(scene);
  ASSERT_TRUE(shared.ok()) << shared.status();
  const auto through = SwingThroughWall(*model);
  const std::vector<Eigen::VectorXd> beside = {through[0], through[0]};
  const std::vector<std::vector<Eigen::VectorXd>> trajectories = {through, beside, through, beside};
  std::vector<StatusOr<ValidationResult>> verdicts(trajectories.size(), ValidationResult{});
  std::vector<std::thread> threads;
  for (size_t i = 0; i < trajectories.size(); ++i) {
    threads.emplace_back([&, i] {
      for (int repeat = 0; repeat < 20 && verdicts[i].ok(); ++repeat) {
        verdicts[i] = ValidateTrajectory(**robot, **shared, trajectories[i]);
      }
    });
  }
  for (std::thread& t : threads) t.join();
  for (size_t i = 0; i < trajectories.size(); ++i) {
    auto alone = ValidateTrajectory(**robot, scene, trajectories[i]);
    ASSERT_TRUE(alone.ok() && verdicts[i].ok());
    EXPECT_EQ(verdicts[i]->collision_free, i % 2 == 1);
    EXPECT_EQ(verdicts[i]->collision_free, alone->collision_free);
    EXPECT_EQ(verdicts[i]->states_checked, alone->states_checked);
    if (!alone->collision_free) {
      EXPECT_EQ(verdicts[i]->first_contact->time, alone->first_contact->time);
      EXPECT_EQ(verdicts[i]->first_contact->other, "wall");
    }
  }
}

TEST(ValidateTrajectory, ReportsTheFirstWaypointOutsideTheJointLimits) {
  auto model = DemoArm();
  ASSERT_NE(model, nullptr);
  auto robot = ValidatorRobot::Build(model);
  ASSERT_TRUE(robot.ok());
  const int dof = *model->FindDof("joint_4");
  Eigen::MatrixXd waypoints = Eigen::MatrixXd::Zero(3, model->num_dofs());
  waypoints(1, dof) = model->upper_limits()(dof) + 1e-7;  // inside the tolerance
  waypoints(2, dof) = model->upper_limits()(dof) + 0.01;
  auto empty = ValidatorScene::Build(Scene{});
  ASSERT_TRUE(empty.ok()) << empty.status();
  auto verdict = ValidateTrajectory(**robot, **empty, waypoints);
  ASSERT_TRUE(verdict.ok()) << verdict.status();
  EXPECT_FALSE(verdict->within_limits);
  ASSERT_TRUE(verdict->first_limit_violation.has_value());
  EXPECT_EQ(verdict->first_limit_violation->waypoint, 2);
  EXPECT_EQ(verdict->first_limit_violation->joint, "joint_4");
}

TEST(ValidateTrajectory, RejectsMalformedInputWithReasons) {
  auto model = DemoArm();
  ASSERT_NE(model, nullptr);
  auto robot = ValidatorRobot::Build(model);
  ASSERT_TRUE(robot.ok());
  const Eigen::VectorXd q = model->default_configuration();

  auto empty = ValidateTrajectory(**robot, Scene{}, std::vector<Eigen::VectorXd>{});
  EXPECT_EQ(ReasonOf(empty.status()), "EMPTY_TRAJECTORY");

  auto short_row = ValidateTrajectory(**robot, Scene{}, std::vector<Eigen::VectorXd>{q, q.head(2)});
  EXPECT_EQ(ReasonOf(short_row.status()), "TRAJECTORY_SIZE_MISMATCH");
  EXPECT_NE(short_row.status().message().find("waypoint 1"), std::string::npos);

  Eigen::VectorXd nan = q;
  nan(0) = std::numeric_limits<double>::quiet_NaN();
  auto non_finite = ValidateTrajectory(**robot, Scene{}, std::vector<Eigen::VectorXd>{q, nan});
  EXPECT_EQ(ReasonOf(non_finite.status()), "NON_FINITE_VALUE");

  for (double contact : {0.0, -1e-3, std::nan("")}) {
    auto bad_option = ValidateTrajectory(**robot, Scene{}, std::vector<Eigen::VectorXd>{q},
                                         {.contact_distance_m = contact});
    EXPECT_EQ(ReasonOf(bad_option.status()), "INVALID_OPTION");
    EXPECT_NE(bad_option.status().message().find("contact_distance_m"), std::string::npos);
  }

  Scene twice = ThinWall();
  twice.objects.push_back(twice.objects.front());
  auto duplicate = ValidateTrajectory(**robot, twice, std::vector<Eigen::VectorXd>{q});
  EXPECT_EQ(ReasonOf(duplicate.status()), "DUPLICATE_OBJECT_ID");
  EXPECT_NE(duplicate.status().message().find("'wall'"), std::string::npos);
}

// Points of the solid `shape` in its frame: its extreme points (corners,
// rims, poles, hull vertices) and random points inside it.
std::vector<Eigen::Vector3d> PointsOf(const Shape& shape, std::mt19937* rng) {
  std::uniform_real_distribution<double> unit(-1, 1), fraction(0, 1);
  std::vector<Eigen::Vector3d> points;
  auto rim = [&](double radius, double z) {
    for (int i = 0; i < 64; ++i) {
      const double a = 2 * std::numbers::pi * i / 64;
      points.emplace_back(radius * std::cos(a), radius * std::sin(a), z);
    }
  };
  if (const auto* box = std::get_if<Box>(&shape)) {
    const Eigen::Vector3d h = box->size_m / 2;
    for (int i = 0; i < 8; ++i) {
      points.emplace_back(i & 1 ? h.x() : -h.x(), i & 2 ? h.y() : -h.y(), i & 4 ? h.z() : -h.z());
    }
    for (int i = 0; i < 500; ++i) {
      points.push_back(h.cwiseProduct(Eigen::Vector3d(unit(*rng), unit(*rng), unit(*rng))));
    }
  } else if (const auto* cyl = std::get_if<Cylinder>(&shape)) {
    rim(cyl->radius_m, cyl->length_m / 2);
    rim(cyl->radius_m, -cyl->length_m / 2);
    rim(cyl->radius_m, unit(*rng) * cyl->length_m / 2);
  } else if (const auto* cap = std::get_if<Capsule>(&shape)) {
    rim(cap->radius_m, cap->length_m / 2);
    rim(cap->radius_m, -cap->length_m / 2);
    for (double z : {-1.0, 1.0}) {
      points.emplace_back(0, 0, z * (cap->length_m / 2 + cap->radius_m));
      for (int i = 0; i < 200; ++i) {
        const Eigen::Vector3d u = Eigen::Vector3d(unit(*rng), unit(*rng), unit(*rng)).normalized();
        points.push_back(Eigen::Vector3d(0, 0, z * cap->length_m / 2) + cap->radius_m * u);
      }
    }
  } else if (const auto* sphere = std::get_if<Sphere>(&shape)) {
    for (int i = 0; i < 200; ++i) {
      const Eigen::Vector3d u = Eigen::Vector3d(unit(*rng), unit(*rng), unit(*rng)).normalized();
      points.push_back(sphere->radius_m * u);
    }
  } else {
    const auto* mesh = std::get_if<Mesh>(&shape);
    const ConvexHull& hull = mesh != nullptr ? *mesh->hull : *std::get<ConvexMesh>(shape).hull;
    points = hull.vertices;
    std::uniform_int_distribution<size_t> pick(0, hull.vertices.size() - 1);
    for (int i = 0; i < 2000; ++i) {
      // On a facet, and inside between four vertices.
      const auto& t = hull.triangles[pick(*rng) % hull.triangles.size()];
      double a = fraction(*rng), b = fraction(*rng);
      if (a + b > 1) {
        a = 1 - a;
        b = 1 - b;
      }
      points.push_back(hull.vertices[t[0]] + a * (hull.vertices[t[1]] - hull.vertices[t[0]]) +
                       b * (hull.vertices[t[2]] - hull.vertices[t[0]]));
      Eigen::Vector4d w(fraction(*rng), fraction(*rng), fraction(*rng), fraction(*rng));
      w /= w.sum();
      Eigen::Vector3d p = Eigen::Vector3d::Zero();
      for (int k = 0; k < 4; ++k) p += w(k) * hull.vertices[pick(*rng)];
      points.push_back(p);
    }
  }
  return points;
}

// Every point of the shape lies in one of its cover's spheres, and the cover
// is not one sphere around everything when the shape is long.
void ExpectCovered(const Shape& shape, const std::string& what, std::mt19937* rng) {
  const std::vector<CoverSphere> cover = CoverShape(shape);
  ASSERT_FALSE(cover.empty()) << what;
  EXPECT_LE(static_cast<int>(cover.size()), kMaxCoverSpheres) << what;
  const std::vector<Eigen::Vector3d> points = PointsOf(shape, rng);
  Eigen::Vector3d lo = points.front(), hi = lo;
  for (const Eigen::Vector3d& p : points) {
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
    bool inside = false;
    for (const CoverSphere& s : cover) inside = inside || (p - s.center).norm() <= s.radius_m;
    if (!inside) {
      ADD_FAILURE() << what << ": point " << p.transpose() << " outside its cover";
      return;
    }
  }
  double largest = 0;
  for (const CoverSphere& s : cover) largest = std::max(largest, s.radius_m);
  const Eigen::Vector3d extent = hi - lo;
  if (extent.maxCoeff() > 3 * extent.minCoeff()) {
    EXPECT_LT(largest, 0.45 * extent.norm()) << what << ": a cover no tighter than one sphere";
  }
}

TEST(CoverShape, ContainsEveryPrimitiveAndEveryPandaLink) {
  std::mt19937 rng(7);
  ExpectCovered(Box{Eigen::Vector3d(0.8, 0.001, 0.05)}, "plate", &rng);
  ExpectCovered(Box{Eigen::Vector3d(0.3, 0.2, 0.1)}, "box", &rng);
  ExpectCovered(Sphere{0.05}, "sphere", &rng);
  ExpectCovered(Cylinder{0.04, 0.5}, "cylinder", &rng);
  ExpectCovered(Cylinder{0.3, 0.01}, "disc", &rng);
  ExpectCovered(Capsule{0.03, 0.3}, "capsule", &rng);
  TRAJOPT_REQUIRE_SHARED(panda, "robots/panda");
  auto model = testing::LoadPanda(*testing::SharedDir());
  ASSERT_TRUE(model.ok()) << model.status();
  int meshes = 0;
  for (const auto& link : (*model)->links()) {
    for (const auto& part : link.collision) {
      meshes += std::holds_alternative<Mesh>(part.shape);
      ExpectCovered(part.shape, link.name, &rng);
    }
  }
  EXPECT_GE(meshes, 10);
}

// PointBound never exceeds the distance to any point of the obstacle, and is
// that distance along an axis for a primitive (its AABB's for a mesh).
TEST(PointBound, IsALowerBoundOnThePointsDistance) {
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> unit(-1, 1);
  ConvexHull tetra{{{0, 0, 0}, {0.2, 0, 0}, {0, 0.1, 0}, {0, 0, 0.3}},
                   {{0, 2, 1}, {0, 1, 3}, {0, 3, 2}, {1, 2, 3}}};
  const auto hull = std::make_shared<const ConvexHull>(tetra);
  // Each shape with a point `gap` beyond it along an axis of its frame.
  const double gap = 0.07;
  const std::vector<std::pair<Shape, Eigen::Vector3d>> cases = {
      {Box{Eigen::Vector3d(0.3, 0.2, 0.1)}, {0.15 + gap, 0, 0}},
      {Sphere{0.05}, {0, 0.05 + gap, 0}},
      {Cylinder{0.04, 0.5}, {0.04 + gap, 0, 0}},
      {Capsule{0.03, 0.3}, {0, 0, 0.15 + 0.03 + gap}},
      {ConvexMesh{hull}, {0.2 + gap, 0.05, 0.15}}};
  for (const auto& [shape, beyond] : cases) {
    Eigen::Isometry3d X_WO = Eigen::Isometry3d::Identity();
    X_WO.linear() = Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, 2, 3).normalized()).matrix();
    X_WO.translation() = Eigen::Vector3d(0.3, -0.2, 0.5);
    if (std::holds_alternative<ConvexMesh>(shape)) X_WO.linear().setIdentity();
    const PointBound bound(shape, X_WO);
    EXPECT_NEAR(bound.Distance(X_WO * beyond), gap, 1e-8) << shape.index();
    const std::vector<Eigen::Vector3d> points = PointsOf(shape, &rng);
    for (int i = 0; i < 60; ++i) {
      const Eigen::Vector3d p_W = X_WO * (0.4 * Eigen::Vector3d(unit(rng), unit(rng), unit(rng)));
      double nearest = std::numeric_limits<double>::infinity();
      for (const Eigen::Vector3d& x : points) nearest = std::min(nearest, (p_W - X_WO * x).norm());
      ASSERT_LE(bound.Distance(p_W), nearest + 1e-12) << shape.index() << " at " << p_W.transpose();
    }
  }
}

}  // namespace
}  // namespace trajopt::collision
