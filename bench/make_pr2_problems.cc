// trajopt-make-pr2-problems: writes PR2 planning problems in the
// MotionBenchMaker layout (a folder per scene family, sceneNNNN.yaml a MoveIt
// PlanningScene, requestNNNN.yaml a MoveIt MotionPlanRequest with a
// joint-space goal), authored here for the paper's two PR2 benchmarks:
//
//   trajopt-make-pr2-problems --pr2-dir .../robots/pr2 --count 40 --out DIR
//   trajopt-bench --robot .../pr2_description/urdf/robot.xml
//     --srdf .../pr2_whole_body.srdf --group right_arm
//     --problems DIR/right_arm/shelf_reach --planner trajopt-multi --out r.json
//
// Families (bench/README.md has the full description):
//   right_arm/  the base fixed at the origin of the scene frame, the torso
//               and the left arm (at the robot's left side) held at their
//               start values:
//     kitchen_counter  a counter with clutter and an open wall cabinet above
//                      it; goals above the counter or inside the cabinet.
//     shelf_reach      a bookshelf of 4-5 boards; goals inside a compartment,
//                      from another compartment or the robot's side.
//     table_pick       a table with boxes, cans and bottles; goals above
//                      them (top-down) or beside them (from the front).
//   whole_body/ the base (x, y, theta), the torso and both arms; the goal is
//               at other furniture, so the base has to move:
//     kitchen_galley   two counters facing each other across an aisle: from
//                      one counter to the other (the base turns around).
//     doorway          two rooms joined by a door: from a table in one to a
//                      counter or shelf in the other.
//     table_to_shelf   one room, a table and a bookshelf on adjacent walls,
//                      bins between them: from one to the other.
//
// Every start and goal is inside the joint limits (the continuous forearm and
// wrist rolls drawn in [-pi, pi]), keeps 2 cm from the scene on the
// optimizer's convex link hulls, has no self contact of an arm on them, and
// is collision-free (the scene and self-collision) for the engine's
// independent validator (FCL on the meshes). Goals
// are drawn until the straight joint-space line from the start (continuous
// joints the short way) is in collision for the validator; a goal that needs
// no planning is kept only when none is found in kMaxGoalDraws, and the
// summary printed at the end gives the fraction. Each problem is read back
// as trajopt-bench reads it and compared with what was checked.
//
// The base is written as MoveIt writes it: the start's multi_dof_joint_state
// (joint world_joint, translation x, y, 0 and a yaw quaternion) and goal joint
// constraints on world_joint/x, world_joint/y, world_joint/theta.
//
// A problem depends only on --seed, its family and its number (request0007 is
// the same whatever --count), through mt19937_64, whose output the standard
// fixes.

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <memory>
#include <numbers>
#include <optional>
#include <random>
#include <string>
#include <utility>
#include <variant>
#include <vector>

#include <fmt/format.h>
#include <CLI/CLI.hpp>

#include "bench/problem_files.h"
#include "engine/collision/collision_world.h"
#include "engine/collision/robot_checker.h"
#include "engine/collision/robot_geometry.h"
#include "engine/collision/validator.h"
#include "engine/io/moveit_yaml.h"
#include "engine/kinematics/kinematics_state.h"
#include "engine/kinematics/robot_model.h"

namespace trajopt::bench {
namespace {

namespace fs = std::filesystem;
using Eigen::Vector2d;
using Eigen::Vector3d;
using std::numbers::pi;

// The published set's seed (bench/README.md).
constexpr uint64_t kDefaultSeed = 1;
constexpr char kArmGroup[] = "right_arm";
constexpr char kBodyGroup[] = "whole_body";
// What starts and goals keep from the scene, on the optimizer's convex hulls.
constexpr double kClearance_m = 0.02;
// A hand target's approach (the gripper's x axis) within this of one of the
// target's directions.
constexpr double kMaxApproachTilt_rad = 35.0 * pi / 180.0;
// The PR2's base is a 0.67 m square about base_footprint.
constexpr double kBaseHalf_m = 0.335;
constexpr double kWallHeight_m = 2.2;
constexpr double kWallThickness_m = 0.1;
constexpr double kBoard_m = 0.02;
// Budgets: base (and torso) placements per state, arm draws per placement,
// and arm draws with the hand on target that are collision-checked.
constexpr int kMaxPlacements = 40;
constexpr int kMaxArmDraws = 20'000;
constexpr int kMaxHandHits = 20;
// Goals drawn per problem while looking for one the straight line cannot reach.
constexpr int kMaxGoalDraws = 8;
// A layout whose start or goal cannot be found is drawn again.
constexpr int kMaxAttempts = 20;

// The arms' joints (r_<name>_joint, l_<name>_joint), shoulder to wrist.
constexpr const char* kArmJoints[7] = {"shoulder_pan", "shoulder_lift", "upper_arm_roll",
                                       "elbow_flex",   "forearm_roll",  "wrist_flex",
                                       "wrist_roll"};

// Numbers are written with 4 decimals and checked as written.
double Round(double x) { return std::round(x * 1e4) / 1e4 + 0.0; }

// Furniture is built in a frame whose +x points away from where the robot
// stands (the front face at x = 0), then turned by quarter turns about z and
// placed; so boxes and target regions stay axis-aligned in the scene.
struct Frame {
  Vector2d origin = Vector2d::Zero();
  int quarter_turns = 0;
  double yaw() const { return quarter_turns * pi / 2; }
  Vector3d Point(const Vector3d& p) const {
    const double c = std::round(std::cos(yaw())), s = std::round(std::sin(yaw()));
    return Vector3d(origin.x() + c * p.x() - s * p.y(), origin.y() + s * p.x() + c * p.y(), p.z());
  }
  Vector3d Direction(const Vector3d& d) const { return Point(d) - Point(Vector3d::Zero()); }
};

// An axis-aligned box of the scene frame.
struct Region {
  Vector3d lo, hi;
  bool Contains(const Vector3d& p) const {
    return (p.array() >= lo.array()).all() && (p.array() <= hi.array()).all();
  }
};

Region RegionIn(const Frame& f, const Vector3d& lo, const Vector3d& hi) {
  const Vector3d a = f.Point(lo), b = f.Point(hi);
  return {a.cwiseMin(b), a.cwiseMax(b)};
}

// Where a hand (r_gripper_tool_frame, l_gripper_tool_frame) is to be.
struct HandTarget {
  std::string name;
  Region region;                     // in the scene frame, or with base_frame in base_footprint's
  std::vector<Vector3d> approaches;  // empty: any orientation
  bool base_frame = false;
};

// Where the base stands for a state (whole-body problems): its centre in
// `area`, its yaw within yaw_jitter of `yaw`.
struct Stand {
  Region area;  // z ignored
  double yaw = 0, yaw_jitter = 0;
};

// What a start or goal state is: the right hand on a target; for
// whole-body problems also where the base stands.
struct StateSpec {
  HandTarget hand;
  std::optional<Stand> stand;
};

struct Object {
  std::string id;
  Shape shape;  // Box or Cylinder
  Vector3d p;
  double yaw = 0;
  // Written with 6 decimals, and read back so.
  double qz() const { return std::round(std::sin(std::remainder(yaw, 2 * pi) / 2) * 1e6) / 1e6; }
  double qw() const { return std::round(std::cos(std::remainder(yaw, 2 * pi) / 2) * 1e6) / 1e6; }
  Eigen::Isometry3d X() const {
    Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
    X.linear() = Eigen::Quaterniond(qw(), 0, 0, qz()).normalized().toRotationMatrix();
    X.translation() = p;
    return X;
  }
};

struct Layout {
  std::string description;
  std::vector<Object> objects;
  Vector2d workspace_lo{-1.5, -1.5}, workspace_hi{1.5, 1.5};
  StateSpec start, goal;
};

void AddBox(Layout* layout, std::string id, const Frame& f, const Vector3d& lo,
            const Vector3d& hi) {
  const Vector3d size = hi - lo;
  layout->objects.push_back(
      {std::move(id), Box{Vector3d(Round(size.x()), Round(size.y()), Round(size.z()))},
       f.Point((lo + hi) / 2).unaryExpr([](double v) { return Round(v); }), f.yaw()});
}

void AddCylinder(Layout* layout, std::string id, double radius_m, double height_m,
                 const Vector3d& centre) {
  layout->objects.push_back({std::move(id), Cylinder{Round(radius_m), Round(height_m)},
                             centre.unaryExpr([](double v) { return Round(v); }), 0.0});
}

// Boxes, cans and bottles standing on a surface at top_z, inside local
// x0..x1, y0..y1 of `f`, kept apart. Returns how many were placed.
int AddClutter(Layout* layout, Rng& rng, const std::string& prefix, const Frame& f, int count,
               double top_z, double x0, double x1, double y0, double y1, double max_height_m) {
  std::vector<Vector3d> placed;  // local x, y, footprint radius
  for (int k = 1; k <= count; ++k) {
    const int kind = rng.Int(0, 2);  // box, can, bottle
    const Vector3d size(rng.Uniform(0.05, 0.10), rng.Uniform(0.05, 0.08),
                        rng.Uniform(0.06, std::min(0.16, max_height_m)));
    const double radius = kind == 0   ? size.head<2>().norm() / 2
                          : kind == 1 ? rng.Uniform(0.03, 0.045)
                                      : rng.Uniform(0.025, 0.04);
    const double height = kind == 0   ? size.z()
                          : kind == 1 ? rng.Uniform(0.07, 0.14)
                                      : rng.Uniform(0.18, max_height_m);
    const double yaw = rng.Uniform(-pi, pi);
    for (int tries = 0; tries < 100; ++tries) {
      const double x = rng.Uniform(x0 + radius, x1 - radius);
      const double y = rng.Uniform(y0 + radius, y1 - radius);
      bool apart = true;
      for (const Vector3d& o : placed) {
        apart = apart && std::hypot(x - o.x(), y - o.y()) > radius + o.z() + 0.04;
      }
      if (!apart) continue;
      placed.emplace_back(x, y, radius);
      const Vector3d centre = f.Point(Vector3d(x, y, top_z + Round(height) / 2));
      if (kind == 0) {
        layout->objects.push_back({fmt::format("{}_box{}", prefix, k),
                                   Box{Vector3d(Round(size.x()), Round(size.y()), Round(height))},
                                   centre.unaryExpr([](double v) { return Round(v); }), yaw});
      } else {
        AddCylinder(layout, fmt::format("{}_{}{}", prefix, kind == 1 ? "can" : "bottle", k), radius,
                    height, centre);
      }
      break;
    }
  }
  return static_cast<int>(placed.size());
}

const Vector3d kForward(1, 0, 0), kDown(0, 0, -1);

// The targets a piece of furniture offers, in the scene frame, and where a
// base stands to use it.
struct Furniture {
  std::string description;
  std::vector<HandTarget> targets;
  Stand stand;
};

// The base in front of the furniture (local x < 0), facing it, its front
// 5-20 cm from the front face, anywhere along `half_span` of it.
Stand StandBefore(const Frame& f, double half_span, double yaw_jitter) {
  const Region area = RegionIn(f, Vector3d(-kBaseHalf_m - 0.20, -half_span, 0),
                               Vector3d(-kBaseHalf_m - 0.05, half_span, 0));
  return {area, f.yaw(), yaw_jitter};
}

// A kitchen counter (a solid cabinet up to top_z, a wall behind it) with
// clutter on it and, sometimes, an open wall cabinet with one shelf above.
Furniture AddCounter(Layout* layout, Rng& rng, const std::string& id, const Frame& f, double width,
                     bool wall_cabinet) {
  Furniture out;
  const double depth = rng.Uniform(0.55, 0.65), top_z = rng.Uniform(0.80, 0.92);
  const double w = width / 2;
  AddBox(layout, id + "_cabinet", f, Vector3d(0, -w, 0), Vector3d(depth, w, top_z));
  AddBox(layout, id + "_wall", f, Vector3d(depth, -w - 0.2, 0),
         Vector3d(depth + kWallThickness_m, w + 0.2, kWallHeight_m));
  const int items = AddClutter(layout, rng, id, f, rng.Int(2, 5), top_z, 0.05, depth - 0.05,
                               -w + 0.05, w - 0.05, 0.25);
  out.targets.push_back({id + ": hand above the counter",
                         RegionIn(f, Vector3d(0.05, -w + 0.1, top_z + 0.05),
                                  Vector3d(std::min(depth - 0.1, 0.40), w - 0.1, top_z + 0.25)),
                         {kForward, kDown}});
  out.description = fmt::format("{}: counter {:.2f} x {:.2f} m, top {:.3f} m, {} items", id, depth,
                                width, top_z, items);
  if (wall_cabinet) {
    const double cab_depth = rng.Uniform(0.32, 0.38), cab_w = std::min(w, rng.Uniform(0.4, 0.6));
    const double bottom = top_z + rng.Uniform(0.40, 0.50), height = rng.Uniform(0.55, 0.70);
    const double mid = bottom + height * rng.Uniform(0.45, 0.55);
    const double front = depth - cab_depth, cy = rng.Uniform(-w + cab_w, w - cab_w);
    for (const auto& [name, z] : {std::pair{"bottom", bottom}, std::pair{"shelf", mid},
                                  std::pair{"top", bottom + height}}) {
      AddBox(layout, fmt::format("{}_wall_cabinet_{}", id, name), f,
             Vector3d(front, cy - cab_w, z - kBoard_m), Vector3d(depth, cy + cab_w, z));
    }
    for (const double side : {-1.0, 1.0}) {
      AddBox(layout, fmt::format("{}_wall_cabinet_{}", id, side < 0 ? "right" : "left"), f,
             Vector3d(front, cy + side * cab_w - kBoard_m / 2, bottom - kBoard_m),
             Vector3d(depth, cy + side * cab_w + kBoard_m / 2, bottom + height));
    }
    out.targets.push_back({id + ": hand in the wall cabinet",
                           RegionIn(f, Vector3d(front + 0.02, cy - cab_w + 0.1, bottom + 0.06),
                                    Vector3d(front + 0.2, cy + cab_w - 0.1, mid - 0.08)),
                           {kForward}});
    out.description +=
        fmt::format(", open wall cabinet {:.2f} m wide from {:.3f} m", 2 * cab_w, bottom);
  }
  out.stand = StandBefore(f, w - 0.3, 0.25);
  return out;
}

// A bookshelf: side panels, a back panel, `boards` boards from bottom_z,
// spacing apart; a target inside each compartment whose middle is between
// 0.45 and 1.55 m.
Furniture AddShelf(Layout* layout, Rng& rng, const std::string& id, const Frame& f) {
  Furniture out;
  const double depth = rng.Uniform(0.30, 0.40), w = rng.Uniform(0.45, 0.65);
  const int boards = rng.Int(4, 5);
  const double bottom_z = rng.Uniform(0.30, 0.45), spacing = rng.Uniform(0.30, 0.38);
  const double top_z = bottom_z + (boards - 1) * spacing;
  for (const double side : {-1.0, 1.0}) {
    AddBox(layout, fmt::format("{}_{}", id, side < 0 ? "right" : "left"), f,
           Vector3d(0, side * w - kBoard_m / 2, 0),
           Vector3d(depth, side * w + kBoard_m / 2, top_z));
  }
  AddBox(layout, id + "_back", f, Vector3d(depth, -w, 0), Vector3d(depth + kBoard_m, w, top_z));
  for (int b = 0; b < boards; ++b) {
    const double z = bottom_z + b * spacing;
    AddBox(layout, fmt::format("{}_board{}", id, b + 1), f, Vector3d(0, -w, z - kBoard_m),
           Vector3d(depth, w, z));
    if (b + 1 == boards) break;
    const double middle = z + spacing / 2;
    if (middle < 0.45 || middle > 1.55) continue;
    out.targets.push_back({fmt::format("{}: hand in compartment {}", id, b + 1),
                           RegionIn(f, Vector3d(0.03, -w + 0.12, z + 0.07),
                                    Vector3d(0.22, w - 0.12, z + spacing - kBoard_m - 0.07)),
                           {kForward}});
  }
  const int items = AddClutter(layout, rng, id, f, rng.Int(1, 3), bottom_z + spacing, 0.03,
                               depth - 0.03, -w + 0.03, w - 0.03, spacing - 0.1);
  out.description = fmt::format(
      "{}: bookshelf {:.2f} x {:.2f} m, {} boards from {:.3f} m, {:.3f} m apart, {} items", id,
      depth, 2 * w, boards, bottom_z, spacing, items);
  out.stand = StandBefore(f, std::max(0.05, w - 0.3), 0.2);
  return out;
}

// A table (top and four legs) with boxes, cans and bottles on it.
Furniture AddTable(Layout* layout, Rng& rng, const std::string& id, const Frame& f, double width) {
  Furniture out;
  const double depth = rng.Uniform(0.60, 0.80), top_z = rng.Uniform(0.68, 0.80);
  const double w = width / 2, thickness = 0.04, leg = 0.05;
  AddBox(layout, id + "_top", f, Vector3d(0, -w, top_z - thickness), Vector3d(depth, w, top_z));
  int k = 1;
  for (const double x : {0.0, depth - leg}) {
    for (const double y : {-w, w - leg}) {
      AddBox(layout, fmt::format("{}_leg{}", id, k++), f, Vector3d(x, y, 0),
             Vector3d(x + leg, y + leg, top_z - thickness));
    }
  }
  const int items = AddClutter(layout, rng, id, f, rng.Int(3, 6), top_z, 0.05, depth - 0.05,
                               -w + 0.05, w - 0.05, 0.30);
  out.targets.push_back({id + ": hand above the table, pointing down",
                         RegionIn(f, Vector3d(0.08, -w + 0.1, top_z + 0.12),
                                  Vector3d(std::min(depth - 0.08, 0.5), w - 0.1, top_z + 0.30)),
                         {kDown}});
  out.targets.push_back({id + ": hand over the table, from the front",
                         RegionIn(f, Vector3d(0.05, -w + 0.1, top_z + 0.06),
                                  Vector3d(std::min(depth - 0.1, 0.4), w - 0.1, top_z + 0.20)),
                         {kForward}});
  out.description = fmt::format("{}: table {:.2f} x {:.2f} m, top {:.3f} m, {} items", id, depth,
                                width, top_z, items);
  out.stand = StandBefore(f, std::max(0.05, w - 0.35), 0.25);
  return out;
}

// The right hand low at the robot's side, below most work surfaces.
HandTarget RightSide() {
  return {"hand at the robot's right side",
          {Vector3d(-0.1, -0.85, 0.45), Vector3d(0.35, -0.45, 1.0)},
          {},
          true};
}

// Where the left arm is kept: the hand at the robot's left side, close in.
HandTarget LeftSide() {
  return {"left hand at the robot's left side",
          {Vector3d(-0.2, 0.3, 0.55), Vector3d(0.25, 0.6, 1.05)},
          {},
          true};
}

// Arm problems: the base at the origin facing +x, furniture ahead of it.
Frame AheadOfBase(Rng& rng, double front_lo, double front_hi) {
  return {Vector2d(rng.Uniform(front_lo, front_hi), rng.Uniform(-0.35, 0.05)), 0};
}

// A start: the hand at the robot's side, or on one of `targets` (index
// returned, -1 when none); the goal then takes another target.
std::pair<StateSpec, int> ArmStart(Rng& rng, const std::vector<HandTarget>& targets) {
  if (rng.Chance(0.4)) return {StateSpec{RightSide(), std::nullopt}, -1};
  const int i = rng.Int(0, static_cast<int>(targets.size()) - 1);
  return {StateSpec{targets[i], std::nullopt}, i};
}

StateSpec OtherTarget(Rng& rng, const std::vector<HandTarget>& targets, int not_this) {
  int j = rng.Int(0, static_cast<int>(targets.size()) - 1);
  if (j == not_this) j = (j + 1) % static_cast<int>(targets.size());
  return {targets[j], std::nullopt};
}

// An arm problem: one piece of furniture ahead of the base, added by `add`;
// the start at the robot's side or on one of its targets, the goal on
// another.
template <typename Add>
Layout MakeArmLayout(Rng& rng, double front_lo, double front_hi, Add&& add) {
  Layout layout;
  const Frame f = AheadOfBase(rng, front_lo, front_hi);
  const Furniture furniture = add(&layout, rng, f);
  auto [start, i] = ArmStart(rng, furniture.targets);
  layout.start = start;
  layout.goal = OtherTarget(rng, furniture.targets, i);
  layout.description = furniture.description;
  return layout;
}

Layout MakeKitchenCounter(Rng& rng) {
  return MakeArmLayout(rng, 0.42, 0.55, [](Layout* layout, Rng& r, const Frame& f) {
    return AddCounter(layout, r, "counter", f, r.Uniform(1.6, 2.2), true);
  });
}

Layout MakeShelfReach(Rng& rng) {
  return MakeArmLayout(rng, 0.50, 0.68, [](Layout* layout, Rng& r, const Frame& f) {
    return AddShelf(layout, r, "shelf", f);
  });
}

Layout MakeTablePick(Rng& rng) {
  return MakeArmLayout(rng, 0.38, 0.50, [](Layout* layout, Rng& r, const Frame& f) {
    return AddTable(layout, r, "table", f, r.Uniform(1.0, 1.6));
  });
}

// A state at `furniture`: the hand on one of its targets, or (with
// probability `side`) at the robot's side.
StateSpec AtFurniture(Rng& rng, const Furniture& furniture, double side) {
  StateSpec spec;
  spec.stand = furniture.stand;
  spec.hand = rng.Chance(side)
                  ? RightSide()
                  : furniture.targets[rng.Int(0, static_cast<int>(furniture.targets.size()) - 1)];
  return spec;
}

// Four walls around x0..x1, y0..y1.
void AddRoomWalls(Layout* layout, double x0, double x1, double y0, double y1) {
  const Frame world;
  const double t = kWallThickness_m;
  AddBox(layout, "wall_west", world, Vector3d(x0 - t, y0 - t, 0),
         Vector3d(x0, y1 + t, kWallHeight_m));
  AddBox(layout, "wall_east", world, Vector3d(x1, y0 - t, 0),
         Vector3d(x1 + t, y1 + t, kWallHeight_m));
  AddBox(layout, "wall_south", world, Vector3d(x0, y0 - t, 0), Vector3d(x1, y0, kWallHeight_m));
  AddBox(layout, "wall_north", world, Vector3d(x0, y1, 0), Vector3d(x1, y1 + t, kWallHeight_m));
  layout->workspace_lo = Vector2d(x0, y0);
  layout->workspace_hi = Vector2d(x1, y1);
}

// Two counters along x facing each other across an aisle; the robot goes
// from one to the other.
Layout MakeKitchenGalley(Rng& rng) {
  Layout layout;
  const double aisle = rng.Uniform(1.35, 1.60), length = rng.Uniform(2.6, 3.4);
  const Frame north{Vector2d(0, aisle / 2), 1}, south{Vector2d(0, -aisle / 2), -1};
  const Furniture a = AddCounter(&layout, rng, "counter_north", north, length, rng.Chance(0.5));
  const Furniture b = AddCounter(&layout, rng, "counter_south", south, length, rng.Chance(0.5));
  // The galley's closed end.
  AddBox(&layout, "end_wall", Frame{},
         Vector3d(-length / 2 - kWallThickness_m, -aisle / 2 - 0.8, 0),
         Vector3d(-length / 2, aisle / 2 + 0.8, kWallHeight_m));
  const bool north_first = rng.Chance(0.5);
  layout.start = AtFurniture(rng, north_first ? a : b, 0.4);
  layout.goal = AtFurniture(rng, north_first ? b : a, 0.0);
  layout.workspace_lo = Vector2d(-length / 2, -aisle / 2 - 0.7);
  layout.workspace_hi = Vector2d(length / 2 + 0.5, aisle / 2 + 0.7);
  layout.description = fmt::format("galley, aisle {:.2f} m, {:.2f} m long; {}; {}", aisle, length,
                                   a.description, b.description);
  return layout;
}

// Two rooms side by side (x < 0 and x > 0), joined by a door in the wall
// between them; a table in the west room, a counter or a bookshelf against
// the east room's far wall.
Layout MakeDoorway(Rng& rng) {
  Layout layout;
  const double x0 = -rng.Uniform(2.6, 3.0), x1 = rng.Uniform(2.6, 3.0),
               half_y = rng.Uniform(1.8, 2.2);
  AddRoomWalls(&layout, x0, x1, -half_y, half_y);
  const double door_w = rng.Uniform(0.90, 1.10), door_y = rng.Uniform(-half_y + 0.8, half_y - 0.8);
  const double t = 0.12, lintel = 2.0;
  const Frame world;
  AddBox(&layout, "partition_south", world, Vector3d(-t / 2, -half_y, 0),
         Vector3d(t / 2, door_y - door_w / 2, kWallHeight_m));
  AddBox(&layout, "partition_north", world, Vector3d(-t / 2, door_y + door_w / 2, 0),
         Vector3d(t / 2, half_y, kWallHeight_m));
  AddBox(&layout, "partition_lintel", world, Vector3d(-t / 2, door_y - door_w / 2, lintel),
         Vector3d(t / 2, door_y + door_w / 2, kWallHeight_m));
  const double table_w = rng.Uniform(1.0, 1.4), table_y = rng.Uniform(-half_y + 0.8, half_y - 0.8);
  // The table against the west wall, the robot standing east of it.
  const Furniture table =
      AddTable(&layout, rng, "table", Frame{Vector2d(x0 + 0.75, table_y), 2}, table_w);
  const double far_y = rng.Uniform(-half_y + 0.8, half_y - 0.8);
  const bool shelf = rng.Chance(0.5);
  const Frame far{Vector2d(x1 - (shelf ? 0.42 : 0.7), far_y), 0};
  const Furniture other =
      shelf ? AddShelf(&layout, rng, "shelf", far)
            : AddCounter(&layout, rng, "counter", far, rng.Uniform(1.2, 1.6), rng.Chance(0.5));
  const bool west_first = rng.Chance(0.5);
  layout.start = AtFurniture(rng, west_first ? table : other, 0.4);
  layout.goal = AtFurniture(rng, west_first ? other : table, 0.0);
  layout.description =
      fmt::format("two rooms, a {:.2f} m door at y {:.2f} in the wall at x 0; west: {}; east: {}",
                  door_w, door_y, table.description, other.description);
  return layout;
}

// One room: a table against the west wall, a bookshelf against the north
// wall, one to three bins on the floor between them.
Layout MakeTableToShelf(Rng& rng) {
  Layout layout;
  const double half = rng.Uniform(1.9, 2.3);
  AddRoomWalls(&layout, -half, half, -half, half);
  const Furniture table =
      AddTable(&layout, rng, "table", Frame{Vector2d(-half + 0.75, rng.Uniform(-0.8, 0.4)), 2},
               rng.Uniform(1.0, 1.4));
  const Furniture shelf =
      AddShelf(&layout, rng, "shelf", Frame{Vector2d(rng.Uniform(-0.4, 0.8), half - 0.42), 1});
  const int bins = rng.Int(1, 3);
  for (int k = 1; k <= bins; ++k) {
    const double r = rng.Uniform(0.12, 0.22), h = rng.Uniform(0.4, 0.9);
    AddCylinder(&layout, fmt::format("bin{}", k), r, h,
                Vector3d(rng.Uniform(-half + 1.8, 0.3), rng.Uniform(-0.3, half - 1.8), h / 2));
  }
  const bool table_first = rng.Chance(0.5);
  layout.start = AtFurniture(rng, table_first ? table : shelf, 0.4);
  layout.goal = AtFurniture(rng, table_first ? shelf : table, 0.0);
  layout.description = fmt::format("room {:.2f} m square, {} bins; {}; {}", 2 * half, bins,
                                   table.description, shelf.description);
  return layout;
}

struct Family {
  const char* group;
  const char* name;
  Layout (*make)(Rng&);
};

constexpr Family kFamilies[] = {
    {kArmGroup, "kitchen_counter", MakeKitchenCounter},
    {kArmGroup, "shelf_reach", MakeShelfReach},
    {kArmGroup, "table_pick", MakeTablePick},
    {kBodyGroup, "kitchen_galley", MakeKitchenGalley},
    {kBodyGroup, "doorway", MakeDoorway},
    {kBodyGroup, "table_to_shelf", MakeTableToShelf},
};

// The PR2 as loaded once for every problem, with the planar base.
struct Pr2 {
  fs::path urdf, srdf;
  std::shared_ptr<const collision::RobotGeometry> geometry;
  std::string virtual_joint;  // the SRDF's planar joint, "world_joint"
  const kinematics::Group* arm = nullptr;
  const kinematics::Group* body = nullptr;
  int base_x = -1, base_y = -1, base_yaw = -1, torso = -1, base_link = -1;
  int right_tool = -1, left_tool = -1;
  std::vector<int> right, left;  // arm DOFs in kArmJoints order
  std::vector<int> arm_links;    // the links either arm moves
  const kinematics::RobotModel& model() const { return *geometry->model; }
};

StatusOr<Pr2> LoadPr2(const fs::path& dir) {
  Pr2 pr2;
  pr2.urdf = fs::absolute(dir / "pr2_description" / "urdf" / "robot.xml");
  pr2.srdf = fs::absolute(dir / "pr2_whole_body.srdf");
  TRAJOPT_ASSIGN_OR_RETURN(kinematics::RobotSource source,
                           kinematics::RobotSourceFromFiles(pr2.urdf.string(), pr2.srdf.string()));
  TRAJOPT_ASSIGN_OR_RETURN(
      std::shared_ptr<const kinematics::RobotModel> model,
      kinematics::RobotModel::Load(source));  // the SRDF's planar world_joint is the base
  TRAJOPT_ASSIGN_OR_RETURN(pr2.geometry, collision::RobotGeometry::Build(std::move(model)));
  const kinematics::RobotModel& m = pr2.model();
  const auto not_a_pr2 = [&](const std::string& what) {
    return InvalidArgument(
        "NOT_A_PR2", fmt::format("{} with {}: {}", pr2.urdf.string(), pr2.srdf.string(), what));
  };
  for (const kinematics::SrdfVirtualJoint& j : m.srdf_virtual_joints()) {
    if (j.type == "planar") pr2.virtual_joint = j.name;
  }
  if (pr2.virtual_joint.empty()) return not_a_pr2("no planar virtual joint in the SRDF");
  pr2.arm = m.FindGroup(kArmGroup);
  pr2.body = m.FindGroup(kBodyGroup);
  if (pr2.arm == nullptr || pr2.body == nullptr) {
    return not_a_pr2(fmt::format("no group '{}' or '{}'", kArmGroup, kBodyGroup));
  }
  const auto dof = [&](const std::string& name) -> StatusOr<int> {
    const std::optional<int> d = m.FindDof(name);
    if (!d) return not_a_pr2(fmt::format("no joint '{}'", name));
    return *d;
  };
  // The planar base's DOFs come first, x, y, yaw, whatever their names.
  std::vector<int> base;
  for (int d = 0; d < m.num_dofs(); ++d) {
    if (m.joints()[m.dof_joint(d)].is_virtual) base.push_back(d);
  }
  if (base.size() != 3) return not_a_pr2("the planar base does not have 3 DOFs");
  pr2.base_x = base[0];
  pr2.base_y = base[1];
  pr2.base_yaw = base[2];
  TRAJOPT_ASSIGN_OR_RETURN(pr2.torso, dof("torso_lift_joint"));
  for (int k = 0; k < 7; ++k) {
    TRAJOPT_ASSIGN_OR_RETURN(const int r, dof(fmt::format("r_{}_joint", kArmJoints[k])));
    TRAJOPT_ASSIGN_OR_RETURN(const int l, dof(fmt::format("l_{}_joint", kArmJoints[k])));
    pr2.right.push_back(r);
    pr2.left.push_back(l);
  }
  const auto link = [&](const std::string& name) -> StatusOr<int> {
    const std::optional<int> l = m.FindLink(name);
    if (!l) return not_a_pr2(fmt::format("no link '{}'", name));
    return *l;
  };
  TRAJOPT_ASSIGN_OR_RETURN(pr2.right_tool, link("r_gripper_tool_frame"));
  TRAJOPT_ASSIGN_OR_RETURN(pr2.left_tool, link("l_gripper_tool_frame"));
  TRAJOPT_ASSIGN_OR_RETURN(pr2.base_link, link("base_footprint"));
  for (int l = 0; l < static_cast<int>(m.links().size()); ++l) {
    const std::vector<int>& supporting = m.supporting_dofs(l);
    if (std::any_of(supporting.begin(), supporting.end(), [&](int d) {
          return std::find(pr2.right.begin(), pr2.right.end(), d) != pr2.right.end() ||
                 std::find(pr2.left.begin(), pr2.left.end(), d) != pr2.left.end();
        })) {
      pr2.arm_links.push_back(l);
    }
  }
  std::vector<int> arm_dofs = pr2.arm->dofs, right = pr2.right;
  std::sort(arm_dofs.begin(), arm_dofs.end());
  std::sort(right.begin(), right.end());
  if (arm_dofs != right)
    return not_a_pr2(fmt::format("group '{}' is not the right arm", kArmGroup));
  return pr2;
}

// The checks every start and goal passes, in one scene.
class Checks {
 public:
  static StatusOr<std::unique_ptr<Checks>> Create(const Pr2& pr2, const collision::Scene& scene) {
    auto checks = std::unique_ptr<Checks>(new Checks(pr2));
    TRAJOPT_ASSIGN_OR_RETURN(checks->world_, collision::CollisionWorld::FromScene(scene));
    TRAJOPT_ASSIGN_OR_RETURN(checks->validator_scene_, collision::ValidatorScene::Build(scene));
    checks->checker_.emplace(pr2.geometry->collision, &*checks->world_);
    checks->arm_checker_.emplace(pr2.geometry->collision, &*checks->world_);
    checks->arm_checker_->SetActiveLinks(pr2.arm_links);
    return checks;
  }

  // 2 cm from the scene and no self contact of an arm on the convex hulls
  // (the optimizer's view; its head links' hulls overlap at every state, so
  // only pairs with an arm link are asked), and collision-free (scene and
  // self) and within the limits for the validator.
  StatusOr<bool> Valid(const Eigen::VectorXd& q) {
    kinematics::ForwardKinematics(pr2_->model(), q, &state_);
    checker_->DiscreteContacts(
        state_, {.check_distance_m = kClearance_m, .world = true, .self = false}, &contacts_);
    if (!contacts_.empty()) return false;
    if (arm_checker_->InCollision(state_, {.check_distance_m = 0, .world = false, .self = true})) {
      return false;
    }
    TRAJOPT_ASSIGN_OR_RETURN(
        collision::ValidationResult v,
        collision::ValidateTrajectory(*pr2_->geometry->validator, *validator_scene_,
                                      std::vector<Eigen::VectorXd>{q}));
    return v.collision_free && v.within_limits;
  }

  // Whether the validator finds the straight joint-space line from a to b
  // in collision. The planner turns a continuous joint (the rolls, the
  // base's yaw) the short way, to the turn of its goal nearest the start, as
  // MoveIt compares them; so does this line.
  StatusOr<bool> LineInCollision(const Eigen::VectorXd& a, Eigen::VectorXd b) const {
    const kinematics::RobotModel& m = pr2_->model();
    for (int d = 0; d < m.num_dofs(); ++d) {
      if (m.joints()[m.dof_joint(d)].type == kinematics::JointType::kContinuous) {
        b(d) = a(d) + std::remainder(b(d) - a(d), 2 * pi);
      }
    }
    TRAJOPT_ASSIGN_OR_RETURN(
        collision::ValidationResult v,
        collision::ValidateTrajectory(*pr2_->geometry->validator, *validator_scene_,
                                      std::vector<Eigen::VectorXd>{a, b}));
    return !v.collision_free;
  }

 private:
  explicit Checks(const Pr2& pr2) : pr2_(&pr2), state_(pr2.model()) {}
  const Pr2* pr2_;
  kinematics::KinematicsState state_;
  std::optional<collision::CollisionWorld> world_;
  std::optional<collision::RobotCollisionChecker> checker_, arm_checker_;
  std::shared_ptr<const collision::ValidatorScene> validator_scene_;
  std::vector<collision::Contact> contacts_;
};

bool OnTarget(const HandTarget& target, const Eigen::Isometry3d& X_WH,
              const Eigen::Isometry3d& X_WB) {
  const Eigen::Isometry3d X = target.base_frame ? X_WB.inverse() * X_WH : X_WH;
  if (!target.region.Contains(X.translation())) return false;
  if (target.approaches.empty()) return true;
  const Vector3d axis = X.linear().col(0);
  return std::any_of(target.approaches.begin(), target.approaches.end(), [&](const Vector3d& d) {
    return axis.dot(d) >= std::cos(kMaxApproachTilt_rad);
  });
}

// Draws the arm's DOFs of q uniformly (the continuous ones in [-pi, pi])
// until its hand `tool` is on `target`, at most kMaxArmDraws times, calling
// accept(q) on each such draw until it returns true (or an error). Returns
// whether one was accepted.
template <typename Accept>
StatusOr<bool> DrawArm(const Pr2& pr2, const std::vector<int>& arm, int tool,
                       const HandTarget& target, int max_hits, Rng& rng, Eigen::VectorXd* q,
                       Accept&& accept) {
  const kinematics::RobotModel& m = pr2.model();
  kinematics::KinematicsState state(m);
  int hits = 0;
  for (int draw = 0; draw < kMaxArmDraws && hits < max_hits; ++draw) {
    for (const int d : arm) {
      const double lo = m.lower_limits()(d), hi = m.upper_limits()(d);
      (*q)(d) = std::isfinite(lo) && std::isfinite(hi) ? Round(rng.Uniform(lo + 1e-3, hi - 1e-3))
                                                       : Round(rng.Uniform(-pi, pi));
    }
    kinematics::ForwardKinematics(m, *q, &state);
    if (!OnTarget(target, state.X_WL(tool), state.X_WL(pr2.base_link))) continue;
    ++hits;
    TRAJOPT_ASSIGN_OR_RETURN(const bool accepted, accept(*q));
    if (accepted) return true;
  }
  return false;
}

// A state for `spec`, the DOFs it does not draw taken from `held`: the
// right arm always, the left arm (its hand at the robot's left side) with
// draw_left, and for whole-body specs (with a stand) the base and the torso
// too. nullopt when the budget runs out.
StatusOr<std::optional<Eigen::VectorXd>> DrawState(const Pr2& pr2, Checks& checks,
                                                   const StateSpec& spec, bool draw_left,
                                                   const Eigen::VectorXd& held, Rng& rng) {
  const kinematics::RobotModel& m = pr2.model();
  for (int placement = 0; placement < kMaxPlacements; ++placement) {
    Eigen::VectorXd q = held;
    if (spec.stand) {
      const Stand& s = *spec.stand;
      q(pr2.base_x) = Round(rng.Uniform(s.area.lo.x(), s.area.hi.x()));
      q(pr2.base_y) = Round(rng.Uniform(s.area.lo.y(), s.area.hi.y()));
      q(pr2.base_yaw) =
          Round(std::remainder(s.yaw + rng.Uniform(-s.yaw_jitter, s.yaw_jitter), 2 * pi));
      q(pr2.torso) = Round(
          rng.Uniform(m.lower_limits()(pr2.torso) + 1e-3, m.upper_limits()(pr2.torso) - 1e-3));
    }
    // The left hand is placed on kinematics alone; the checks below see it
    // with the right arm.
    if (draw_left) {
      TRAJOPT_ASSIGN_OR_RETURN(
          const bool placed,
          DrawArm(pr2, pr2.left, pr2.left_tool, LeftSide(), 1, rng, &q,
                  [](const Eigen::VectorXd&) -> StatusOr<bool> { return true; }));
      if (!placed) continue;
    }
    TRAJOPT_ASSIGN_OR_RETURN(
        const bool valid, DrawArm(pr2, pr2.right, pr2.right_tool, spec.hand, kMaxHandHits, rng, &q,
                                  [&](const Eigen::VectorXd& x) { return checks.Valid(x); }));
    if (valid) return std::optional<Eigen::VectorXd>(q);
  }
  return std::optional<Eigen::VectorXd>();
}

struct Made {
  Layout layout;
  collision::Scene scene;
  Eigen::VectorXd start, goal;
  bool line_in_collision = false;
  int goals_drawn = 0;
};

collision::Scene SceneOf(const Layout& layout) {
  collision::Scene scene;
  for (const Object& o : layout.objects) scene.objects.push_back({o.id, o.shape, o.X()});
  return scene;
}

// One try at a problem on a freshly drawn layout: nullopt when its start or
// every goal could not be found (the caller draws again).
StatusOr<std::optional<Made>> TryMake(const Pr2& pr2, const Family& family, Rng& rng) {
  Made made;
  made.layout = family.make(rng);
  made.scene = SceneOf(made.layout);
  TRAJOPT_ASSIGN_OR_RETURN(std::unique_ptr<Checks> checks, Checks::Create(pr2, made.scene));
  const kinematics::RobotModel& m = pr2.model();
  Eigen::VectorXd held = m.default_configuration();
  // Arm problems hold the torso at one height; the base stays at the origin.
  held(pr2.torso) =
      Round(rng.Uniform(m.lower_limits()(pr2.torso) + 0.02, m.upper_limits()(pr2.torso) - 0.02));
  TRAJOPT_ASSIGN_OR_RETURN(std::optional<Eigen::VectorXd> start,
                           DrawState(pr2, *checks, made.layout.start, true, held, rng));
  if (!start) return std::nullopt;
  made.start = *start;
  // The first goal found, replaced by the first whose line is blocked.
  for (int draw = 1; draw <= kMaxGoalDraws; ++draw) {
    TRAJOPT_ASSIGN_OR_RETURN(std::optional<Eigen::VectorXd> goal,
                             DrawState(pr2, *checks, made.layout.goal,
                                       made.layout.goal.stand.has_value(), made.start, rng));
    if (!goal) break;
    TRAJOPT_ASSIGN_OR_RETURN(const bool blocked, checks->LineInCollision(made.start, *goal));
    if (blocked || made.goals_drawn == 0) {
      made.goal = *goal;
      made.goals_drawn = draw;
      made.line_in_collision = blocked;
    }
    if (blocked) break;
  }
  if (made.goals_drawn == 0) return std::nullopt;
  return made;
}

std::string List(const std::vector<std::string>& items) {
  return fmt::format("[{}]", fmt::join(items, ", "));
}

std::string Triple(const Vector3d& p) {
  return List({Number(p.x()), Number(p.y()), Number(p.z())});
}

std::string SceneYaml(const std::string& name, const Layout& layout) {
  std::string out =
      fmt::format("name: {}\nrobot_model_name: pr2\nworld:\n  collision_objects:\n", name);
  for (const Object& o : layout.objects) {
    std::string primitive;
    if (const auto* box = std::get_if<Box>(&o.shape)) {
      primitive = fmt::format("type: box\n        dimensions: {}", Triple(box->size_m));
    } else {
      const auto& can = std::get<Cylinder>(o.shape);
      primitive = fmt::format("type: cylinder\n        dimensions: [{}, {}]", Number(can.length_m),
                              Number(can.radius_m));
    }
    out += fmt::format(
        "    - id: {}\n      primitives:\n      - {}\n      primitive_poses:\n"
        "      - position: {}\n        orientation: [0.0, 0.0, {}, {}]\n",
        o.id, primitive, Triple(o.p), Number(o.qz()), Number(o.qw()));
  }
  return out;
}

// Every DOF the URDF has (not the virtual base), as MoveIt lists a robot
// state.
std::vector<int> UrdfDofs(const kinematics::RobotModel& m) {
  std::vector<int> dofs;
  for (int d = 0; d < m.num_dofs(); ++d) {
    if (!m.joints()[m.dof_joint(d)].is_virtual) dofs.push_back(d);
  }
  return dofs;
}

std::string RequestYaml(const Pr2& pr2, const Family& family, const Made& made,
                        const std::string& how) {
  const kinematics::RobotModel& m = pr2.model();
  std::vector<std::string> names, positions;
  for (const int d : UrdfDofs(m)) {
    names.push_back(m.dof_name(d));
    positions.push_back(Number(made.start(d)));
  }
  const double yaw = made.start(pr2.base_yaw);
  const Layout& l = made.layout;
  std::string out = fmt::format(
      "# {}\n# {}\n# start: {}; goal: {}; the straight joint-space line is {}\n"
      "workspace_parameters:\n  header:\n    frame_id: odom_combined\n"
      "  min_corner: [{}, {}, -1.0]\n  max_corner: [{}, {}, 2.5]\n"
      "group_name: {}\nnum_planning_attempts: 1\nallowed_planning_time: 60\n"
      "max_velocity_scaling_factor: 0\nmax_acceleration_scaling_factor: 0\n"
      "start_state:\n  joint_state:\n    name: {}\n    position: {}\n"
      "  multi_dof_joint_state:\n    joint_names: [{}]\n"
      "    transforms: [{{translation: [{}, {}, 0.0], rotation: [0.0, 0.0, {}, {}]}}]\n"
      "    twist: []\n    wrench: []\n"
      "goal_constraints:\n  - joint_constraints:\n",
      how, l.description, l.start.hand.name, l.goal.hand.name,
      made.line_in_collision ? "in collision" : "collision-free", Number(l.workspace_lo.x()),
      Number(l.workspace_lo.y()), Number(l.workspace_hi.x()), Number(l.workspace_hi.y()),
      family.group, List(names), List(positions), pr2.virtual_joint, Number(made.start(pr2.base_x)),
      Number(made.start(pr2.base_y)), Number(std::sin(yaw / 2)), Number(std::cos(yaw / 2)));
  for (const int d : pr2.model().FindGroup(family.group)->dofs) {
    out += fmt::format("      - joint_name: {}\n        position: {}\n", pr2.model().dof_name(d),
                       Number(made.goal(d)));
  }
  return out;
}

// Reads the problem back as trajopt-bench reads it (io::ToPlanRequest on
// the same model) and compares it with what was checked: the scene's
// objects, the full start state (the base from the multi_dof_joint_state)
// and the goal.
Status CheckWritten(const Pr2& pr2, const Family& family, const fs::path& scene_file,
                    const fs::path& request_file, const Made& made) {
  TRAJOPT_ASSIGN_OR_RETURN(collision::Scene scene, io::LoadPlanningSceneYaml(scene_file.string()));
  TRAJOPT_ASSIGN_OR_RETURN(io::MotionPlanRequest request,
                           io::LoadMotionPlanRequestYaml(request_file.string()));
  TRAJOPT_ASSIGN_OR_RETURN(
      planning::PlanRequest plan,
      io::ToPlanRequest(request, pr2.model(), request_file.filename().string()));
  bool same = scene.objects.size() == made.scene.objects.size() &&
              request.group_name == family.group &&
              plan.fixed_positions.size() == made.start.size();
  for (size_t i = 0; same && i < scene.objects.size(); ++i) {
    same = scene.objects[i].id == made.scene.objects[i].id &&
           scene.objects[i].X_WO.isApprox(made.scene.objects[i].X_WO, 1e-12);
  }
  // The base's yaw comes back through its quaternion.
  same = same && (plan.fixed_positions - made.start).lpNorm<Eigen::Infinity>() < 1e-12;
  const auto* goal = std::get_if<planning::JointGoal>(&plan.goal);
  const std::vector<int>& dofs = pr2.model().FindGroup(family.group)->dofs;
  same = same && goal != nullptr && goal->positions.size() == static_cast<int>(dofs.size());
  for (size_t k = 0; same && k < dofs.size(); ++k) {
    same = goal->positions(static_cast<int>(k)) == made.goal(dofs[k]);
  }
  if (!same) {
    return absl::InternalError(fmt::format(
        "{}: reads back different from the problem that was checked", request_file.string()));
  }
  return absl::OkStatus();
}

int Main(int argc, char** argv) {
  CLI::App app{"Writes PR2 arm and whole-body problems in the MotionBenchMaker layout."};
  std::string pr2_dir, out_dir;
  std::vector<std::string> family_names;
  int count = 40;
  uint64_t seed = kDefaultSeed;
  std::vector<std::string> all_names;
  for (const Family& f : kFamilies) all_names.push_back(f.name);
  app.add_option("--pr2-dir", pr2_dir,
                 "folder with pr2_description/urdf/robot.xml and pr2_whole_body.srdf")
      ->required()
      ->check(CLI::ExistingDirectory);
  app.add_option("--family", family_names, "families to write (repeatable; default: all)")
      ->check(CLI::IsMember(all_names));
  app.add_option("--count", count, "problems per family")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  app.add_option("--seed", seed, "random seed")->capture_default_str();
  app.add_option("--out", out_dir, "writes OUT/<group>/<family>/{scene,request}NNNN.yaml")
      ->required();
  CLI11_PARSE(app, argc, argv);
  if (family_names.empty()) family_names = all_names;

  const StatusOr<Pr2> pr2 = LoadPr2(pr2_dir);
  if (!pr2.ok()) {
    std::cerr << "trajopt-make-pr2-problems: " << pr2.status().message() << "\n";
    return 1;
  }
  for (const std::string& name : family_names) {
    const int index =
        static_cast<int>(std::find(all_names.begin(), all_names.end(), name) - all_names.begin());
    const Family& family = kFamilies[index];
    const fs::path dir = fs::absolute(fs::path(out_dir) / family.group / family.name);
    std::error_code error;
    fs::create_directories(dir, error);
    if (error) {
      std::cerr << "trajopt-make-pr2-problems: cannot create " << dir << ": " << error.message()
                << "\n";
      return 1;
    }
    int blocked = 0;
    const auto family_start = std::chrono::steady_clock::now();
    for (int n = 1; n <= count; ++n) {
      Rng rng(seed, index, n);
      std::optional<Made> made;
      int attempt = 0;
      while (!made && attempt < kMaxAttempts) {
        ++attempt;
        StatusOr<std::optional<Made>> tried = TryMake(*pr2, family, rng);
        if (!tried.ok()) {
          std::cerr << "trajopt-make-pr2-problems: " << tried.status().message() << "\n";
          return 1;
        }
        made = std::move(*tried);
      }
      if (!made) {
        std::cerr << fmt::format(
            "trajopt-make-pr2-problems: {} problem {}: no valid problem in {} attempts\n", name, n,
            kMaxAttempts);
        return 1;
      }
      blocked += made->line_in_collision;
      const std::string id = fmt::format("{:04d}", n);
      const std::string how = fmt::format(
          "{}/{} problem {} (trajopt-make-pr2-problems --seed {}, attempt {}, goal draw {})",
          family.group, name, id, seed, attempt, made->goals_drawn);
      const fs::path scene_file = dir / fmt::format("scene{}.yaml", id);
      const fs::path request_file = dir / fmt::format("request{}.yaml", id);
      Status status = WriteFile(scene_file, SceneYaml(fmt::format("{}{}", name, id), made->layout));
      if (status.ok()) status = WriteFile(request_file, RequestYaml(*pr2, family, *made, how));
      if (status.ok()) status = CheckWritten(*pr2, family, scene_file, request_file, *made);
      if (!status.ok()) {
        std::cerr << "trajopt-make-pr2-problems: " << status.message() << "\n";
        return 1;
      }
      std::cerr << fmt::format("{}/{}/{}: attempt {}, {} objects, start: {}; goal: {}; line {}\n",
                               family.group, name, id, attempt, made->scene.objects.size(),
                               made->layout.start.hand.name, made->layout.goal.hand.name,
                               made->line_in_collision ? "blocked" : "free");
    }
    const double seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - family_start).count();
    std::cout << fmt::format(
        "{}/{}: {} problems, straight line in collision for {} ({:.3f}), {:.1f} s\n", family.group,
        name, count, blocked, static_cast<double>(blocked) / count, seconds);
  }
  return 0;
}

}  // namespace
}  // namespace trajopt::bench

int main(int argc, char** argv) { return trajopt::bench::Main(argc, argv); }
