// trajopt-make-cells: writes multi-robot Panda cells in layouts the dev set
// (benchmarks/cells_panda: pair, side, quad, with 2 or 4 robots) does not
// have, three robots each, so that the cell planner's success rate can be
// measured on cells it was never tuned on:
//
//   trajopt-make-cells --panda-dir .../robots/panda --layout tri --count 20 --seed 1 --out DIR
//   trajopt-bench --cells DIR --out cells.json
//
// It writes DIR/<layout>/cell0001.../{cell.yaml, scene.yaml} in the format of
// cells_panda/FORMAT.md. Layouts:
//   tri     three Pandas 120 degrees apart around a round or hexagonal table,
//           facing its centre; goals above the middle of the table.
//   line    three Pandas side by side (0.5-0.7 m apart) along one long table;
//           goals above the table between two neighbours.
//   corner  three Pandas inside an L-shaped bench in a room corner, one at
//           the inner corner facing it diagonally, one along each wing;
//           goals above the bench between the corner robot and a wing robot.
// Every goal is approached from above (the hand within 30 degrees of
// pointing down), and a robot's tasks start 2.2-4 s apart while the others'
// run, so that the robots must take turns in the regions they share.
//
// Validity, as the dev set promises it (cells_panda/README.md): every start
// and goal is inside the joint limits, free of self-collision, and keeps
// 2 cm from the scene, from the other robots' starts, and from every state
// of another robot it can coexist with (a goal is held from its task's start
// time to the robot's next task's). Clearances are measured on the
// optimizer's convex hulls of the links, which contain the meshes; the
// engine's own checks then decide on the meshes: planning::Cell::Create for
// the starts, Cell::ValidateTimeline of each goal at rest against the others
// at their starts. Each written cell is read back as trajopt-bench reads it
// (io::LoadCellYaml, io::BuildCell) and checked again; one that does not
// load, or loads different from what was checked, is a bug and stops the run.
//
// A cell depends only on --seed, --layout and its number (cell0007 is the
// same whatever --count), through mt19937_64, whose output the standard fixes.

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iostream>
#include <limits>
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
#include "engine/collision/narrowphase.h"
#include "engine/collision/robot_checker.h"
#include "engine/collision/robot_geometry.h"
#include "engine/io/cell_file.h"
#include "engine/io/cell_loader.h"
#include "engine/kinematics/kinematics_state.h"
#include "engine/kinematics/robot_model.h"
#include "engine/planning/cell.h"

namespace trajopt::bench {
namespace {

namespace fs = std::filesystem;
using std::numbers::pi;

constexpr char kGroup[] = "panda_arm";
constexpr char kHand[] = "panda_hand";
constexpr int kPandaDofs = 7;
// What starts and goals keep from the scene and from other robots'
// coexisting states (cells_panda/README.md).
constexpr double kClearance_m = 0.02;
// "Approached from above": the hand's approach axis (its z) at most this far
// from straight down.
constexpr double kMaxApproachTilt_rad = 30.0 * pi / 180.0;
// The hand frame's origin above the work surface: the fingers reach about
// 0.11 m below it, so the lower bound leaves them kClearance_m and a little.
constexpr double kHandAboveTopMin_m = 0.15;
constexpr double kHandAboveTopMax_m = 0.40;
// Tables and benches stand on a floor this far below the robots' bases, whose
// (unmodelled) pedestals put them a few cm below the work surface, as in the
// dev set.
constexpr double kFloorZ_m = -0.70;
constexpr double kTopThickness_m = 0.04;
constexpr double kLegSide_m = 0.04;
// Random configurations tried per goal, and how many of them (with the hand
// in place) are collision-checked, before the attempt is given up.
constexpr int kMaxGoalSamples = 4'000'000;
constexpr int kMaxGoalCandidates = 3'000;
constexpr int kMaxStartSamples = 200;
// A layout whose starts or goals cannot be found is drawn again.
constexpr int kMaxAttempts = 20;

// Every number is written with 4 decimals (quaternions with 6) and checked
// as written: rounding after the checks could move a goal into a limit or
// a clearance.
double Round(double x, double scale = 1e4) { return std::round(x * scale) / scale + 0.0; }

Eigen::VectorXd Rounded(Eigen::VectorXd q) {
  for (int d = 0; d < q.size(); ++d) q(d) = Round(q(d));
  return q;
}

// A pose turned only about z, as written.
struct Pose {
  Eigen::Vector3d p;
  double qz = 0, qw = 1;
  // As cell_file.cc and moveit_yaml.cc read it back.
  Eigen::Isometry3d X() const {
    Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
    X.linear() = Eigen::Quaterniond(qw, 0, 0, qz).normalized().toRotationMatrix();
    X.translation() = p;
    return X;
  }
};

Pose YawPose(const Eigen::Vector3d& p, double yaw_rad) {
  const double half = std::remainder(yaw_rad, 2 * pi) / 2;  // keeps w >= 0
  return {Eigen::Vector3d(Round(p.x()), Round(p.y()), Round(p.z())), Round(std::sin(half), 1e6),
          Round(std::cos(half), 1e6)};
}

struct Object {
  std::string id;
  Shape shape;  // Box or Cylinder: the primitives both readers take
  Pose pose;
};

// Where the hand frame's origin may be for a goal, in the scene frame.
struct Region {
  Eigen::Vector3d lo, hi;
  bool Contains(const Eigen::Vector3d& p) const {
    return (p.array() >= lo.array()).all() && (p.array() <= hi.array()).all();
  }
};

struct Layout {
  std::string description;  // for the first comment line
  std::vector<Object> objects;
  std::vector<std::string> names;
  std::vector<Pose> bases;
  std::vector<std::vector<Region>> regions;  // per robot: its goals' hand lies in one of them
};

void AddBox(Layout* layout, std::string id, const Eigen::Vector3d& size,
            const Eigen::Vector3d& centre, double yaw_rad = 0) {
  layout->objects.push_back(
      {std::move(id), Box{Eigen::Vector3d(Round(size.x()), Round(size.y()), Round(size.z()))},
       YawPose(centre, yaw_rad)});
}

void AddCylinder(Layout* layout, std::string id, double radius_m, double height_m,
                 const Eigen::Vector3d& centre) {
  layout->objects.push_back(
      {std::move(id), Cylinder{Round(radius_m), Round(height_m)}, YawPose(centre, 0)});
}

// A square leg from the floor to the underside of a top at top_z.
void AddLeg(Layout* layout, std::string id, double x, double y, double top_z) {
  const double bottom = top_z - kTopThickness_m;
  AddBox(layout, std::move(id), Eigen::Vector3d(kLegSide_m, kLegSide_m, bottom - kFloorZ_m),
         Eigen::Vector3d(x, y, (bottom + kFloorZ_m) / 2));
}

// A work surface: a slab whose top face is at top_z.
void AddTop(Layout* layout, std::string id, double x_lo, double x_hi, double y_lo, double y_hi,
            double top_z) {
  AddBox(layout, std::move(id), Eigen::Vector3d(x_hi - x_lo, y_hi - y_lo, kTopThickness_m),
         Eigen::Vector3d((x_lo + x_hi) / 2, (y_lo + y_hi) / 2, top_z - kTopThickness_m / 2));
}

// Boxes and cans standing on the surface at top_z, at points of the box
// lo..hi (x, y) that `fits` accepts for a footprint of the given radius,
// kept apart so that they read as separate items. Returns how many were
// placed: fewer than `count` when the surface is full.
int AddClutter(Layout* layout, Rng& rng, int count, double top_z, const Eigen::Vector2d& lo,
               const Eigen::Vector2d& hi,
               const std::function<bool(double x, double y, double radius)>& fits) {
  std::vector<Eigen::Vector3d> placed;  // x, y, footprint radius
  for (int k = 1; k <= count; ++k) {
    const bool box = rng.Uniform(0, 1) < 0.6;
    const Eigen::Vector3d size(rng.Uniform(0.05, 0.10), rng.Uniform(0.05, 0.08),
                               rng.Uniform(0.06, 0.14));
    const double can_radius = rng.Uniform(0.025, 0.045), can_height = rng.Uniform(0.06, 0.13);
    const double yaw = rng.Uniform(-pi, pi);
    const double radius = box ? size.head<2>().norm() / 2 : can_radius;
    for (int tries = 0; tries < 100; ++tries) {
      const double x = rng.Uniform(lo.x(), hi.x()), y = rng.Uniform(lo.y(), hi.y());
      if (!fits(x, y, radius)) continue;
      bool apart = true;
      for (const Eigen::Vector3d& o : placed) {
        apart = apart && std::hypot(x - o.x(), y - o.y()) > radius + o.z() + 0.03;
      }
      if (!apart) continue;
      placed.emplace_back(x, y, radius);
      if (box) {
        AddBox(layout, fmt::format("box{}", k), size,
               Eigen::Vector3d(x, y, top_z + Round(size.z()) / 2), yaw);
      } else {
        AddCylinder(layout, fmt::format("can{}", k), can_radius, can_height,
                    Eigen::Vector3d(x, y, top_z + Round(can_height) / 2));
      }
      break;
    }
  }
  return static_cast<int>(placed.size());
}

Region HandRegion(double x_lo, double x_hi, double y_lo, double y_hi, double top_z) {
  return {Eigen::Vector3d(x_lo, y_lo, top_z + kHandAboveTopMin_m),
          Eigen::Vector3d(x_hi, y_hi, top_z + kHandAboveTopMax_m)};
}

// Three bases 120 degrees apart, each `setback` outside the edge of a round
// (cylinder) or hexagonal (three slabs turned 60 degrees apart) table and
// facing its centre; robots stand at every other edge of the hexagon. All
// three share the middle of the table.
Layout MakeTri(Rng& rng) {
  Layout layout;
  const bool round = rng.Uniform(0, 1) < 0.5;
  const double top_z = rng.Uniform(0.04, 0.09);
  const double setback = rng.Uniform(0.14, 0.20);
  const double turn = rng.Uniform(-pi, pi);
  // The distance from the centre to the edge in front of each robot.
  const double edge = round ? rng.Uniform(0.30, 0.38) : rng.Uniform(0.29, 0.36);
  const double circumradius = edge * 2 / std::sqrt(3.0);
  if (round) {
    AddCylinder(&layout, "table_top", edge, kTopThickness_m,
                Eigen::Vector3d(0, 0, top_z - kTopThickness_m / 2));
  } else {
    // A regular hexagon is the union of three slabs, each as long as the
    // circumradius and as wide as twice the apothem, turned 60 degrees apart.
    for (int k = 0; k < 3; ++k) {
      AddBox(&layout, fmt::format("table_top{}", k + 1),
             Eigen::Vector3d(circumradius, 2 * edge, kTopThickness_m),
             Eigen::Vector3d(0, 0, top_z - kTopThickness_m / 2), turn + k * pi / 3);
    }
  }
  const double bottom = top_z - kTopThickness_m;
  AddCylinder(&layout, "table_pedestal", 0.05, bottom - kFloorZ_m,
              Eigen::Vector3d(0, 0, (bottom + kFloorZ_m) / 2));
  const char* names[] = {"a", "b", "c"};
  for (int k = 0; k < 3; ++k) {
    const double angle = turn + pi / 2 + k * 2 * pi / 3;  // a hexagon edge's normal
    layout.names.push_back(names[k]);
    layout.bases.push_back(YawPose(
        (edge + setback) * Eigen::Vector3d(std::cos(angle), std::sin(angle), 0), angle + pi));
    layout.regions.push_back({HandRegion(-0.12, 0.12, -0.12, 0.12, top_z)});
  }
  const auto on_table = [&](double x, double y, double r) {
    if (round) return std::hypot(x, y) + r < edge - 0.03;
    for (int j = 0; j < 6; ++j) {
      const double n = turn + pi / 2 + j * pi / 3;
      if (x * std::cos(n) + y * std::sin(n) + r > edge - 0.03) return false;
    }
    return true;
  };
  const int objects = AddClutter(&layout, rng, rng.Int(1, 3), top_z, Eigen::Vector2d(-edge, -edge),
                                 Eigen::Vector2d(edge, edge), on_table);
  layout.description = fmt::format(
      "3 bases 120 deg apart, {:.3f} m from the centre of a {} table ({} {:.3f} m, top z {:.3f}) "
      "and facing it, {} objects on it; goals above the middle of the table, approached from "
      "above.",
      edge + setback, round ? "round" : "hexagonal", round ? "radius" : "apothem", edge, top_z,
      objects);
  return layout;
}

// Three bases `spacing` apart on a line (y), all facing +x across one long
// table; each neighbouring pair shares the part of the table between them.
Layout MakeLine(Rng& rng) {
  Layout layout;
  const double spacing = rng.Uniform(0.50, 0.70);
  const double front = rng.Uniform(0.14, 0.20);  // the table's near edge, x
  const double depth = rng.Uniform(0.55, 0.70);
  const double half_length = spacing + rng.Uniform(0.35, 0.50);
  const double top_z = rng.Uniform(0.04, 0.09);
  AddTop(&layout, "table_top", front, front + depth, -half_length, half_length, top_z);
  const double inset = 0.05;
  int leg = 1;
  for (double x : {front + inset, front + depth - inset}) {
    for (double y : {-half_length + inset, half_length - inset}) {
      AddLeg(&layout, fmt::format("table_leg{}", leg++), x, y, top_z);
    }
  }
  const char* names[] = {"left", "middle", "right"};
  for (int k = 0; k < 3; ++k) {
    layout.names.push_back(names[k]);
    layout.bases.push_back(YawPose(Eigen::Vector3d(0, (1 - k) * spacing, 0), 0));
  }
  const double x_lo = front + 0.10, x_hi = front + std::min(depth - 0.05, 0.50);
  const Region left = HandRegion(x_lo, x_hi, spacing / 2 - 0.10, spacing / 2 + 0.10, top_z);
  const Region right = HandRegion(x_lo, x_hi, -spacing / 2 - 0.10, -spacing / 2 + 0.10, top_z);
  layout.regions = {{left}, {left, right}, {right}};
  const auto on_table = [&](double x, double y, double r) {
    return x - r > front + 0.03 && x + r < front + depth - 0.03 &&
           std::abs(y) + r < half_length - 0.03;
  };
  const int objects =
      AddClutter(&layout, rng, rng.Int(2, 5), top_z, Eigen::Vector2d(front, -half_length),
                 Eigen::Vector2d(front + depth, half_length), on_table);
  layout.description = fmt::format(
      "bases {:.3f} m apart side by side along a table (near edge x {:.3f}, {:.2f} x {:.2f} m, top "
      "z {:.3f}), {} objects on it; goals above the table between neighbours, approached from "
      "above.",
      spacing, front, depth, 2 * half_length, top_z, objects);
  return layout;
}

// An L-shaped bench against two walls meeting at the origin: one wing along
// x, one along y, both `depth` deep. The corner robot stands at the inner
// corner facing it diagonally, the others in front of each wing facing the
// wall; the corner robot shares the bench between it and each of the others.
Layout MakeCorner(Rng& rng) {
  Layout layout;
  const double depth = rng.Uniform(0.50, 0.60);
  const double setback = rng.Uniform(0.14, 0.20);
  const double to_left = rng.Uniform(0.50, 0.70), to_right = rng.Uniform(0.50, 0.70);
  const double top_z = rng.Uniform(0.04, 0.09);
  const double corner = depth + setback;  // the corner base at (corner, corner)
  const double length_x = corner + to_left + rng.Uniform(0.35, 0.50);
  const double length_y = corner + to_right + rng.Uniform(0.35, 0.50);
  AddTop(&layout, "bench_wing_x", 0, length_x, 0, depth, top_z);
  AddTop(&layout, "bench_wing_y", 0, depth, depth, length_y, top_z);
  const double inset = 0.05;
  const double legs[][2] = {{inset, inset},
                            {length_x - inset, inset},
                            {length_x - inset, depth - inset},
                            {depth - inset, depth - inset},
                            {depth - inset, length_y - inset},
                            {inset, length_y - inset}};
  for (int k = 0; k < 6; ++k) {
    AddLeg(&layout, fmt::format("bench_leg{}", k + 1), legs[k][0], legs[k][1], top_z);
  }
  const double wall = 0.02, wall_top = top_z + 0.60;
  AddBox(&layout, "wall_x", Eigen::Vector3d(length_x + wall, wall, wall_top - kFloorZ_m),
         Eigen::Vector3d((length_x - wall) / 2, -wall / 2, (wall_top + kFloorZ_m) / 2));
  AddBox(&layout, "wall_y", Eigen::Vector3d(wall, length_y, wall_top - kFloorZ_m),
         Eigen::Vector3d(-wall / 2, length_y / 2, (wall_top + kFloorZ_m) / 2));
  layout.names = {"left", "corner", "right"};
  layout.bases = {YawPose(Eigen::Vector3d(corner + to_left, corner, 0), -pi / 2),
                  YawPose(Eigen::Vector3d(corner, corner, 0), -3 * pi / 4),
                  YawPose(Eigen::Vector3d(corner, corner + to_right, 0), pi)};
  const double mid_x = corner + to_left / 2, mid_y = corner + to_right / 2;
  const Region on_x = HandRegion(mid_x - 0.10, mid_x + 0.10, depth - 0.35, depth - 0.05, top_z);
  const Region on_y = HandRegion(depth - 0.35, depth - 0.05, mid_y - 0.10, mid_y + 0.10, top_z);
  layout.regions = {{on_x}, {on_x, on_y}, {on_y}};
  const auto on_bench = [&](double x, double y, double r) {
    const bool wing_x = x + r < length_x - 0.03 && y + r < depth - 0.03;
    const bool wing_y = x + r < depth - 0.03 && y + r < length_y - 0.03;
    return x - r > 0.03 && y - r > 0.03 && (wing_x || wing_y);
  };
  const int objects = AddClutter(&layout, rng, rng.Int(2, 4), top_z, Eigen::Vector2d(0, 0),
                                 Eigen::Vector2d(length_x, length_y), on_bench);
  layout.description = fmt::format(
      "an L-shaped bench in a room corner ({:.2f} m deep, wings {:.2f} and {:.2f} m, top z "
      "{:.3f}), bases at its inner corner (facing it) and {:.3f} and {:.3f} m from it along the "
      "wings, {} objects on it; goals above the bench between the corner robot and each other, "
      "approached from above.",
      depth, length_x, length_y, top_z, to_left, to_right, objects);
  return layout;
}

// The Panda as loaded once for every cell: its arm moves all 7 DOFs, so a
// goal of the arm is a full configuration.
struct Panda {
  fs::path urdf, srdf;
  std::shared_ptr<const collision::RobotGeometry> geometry;
  const kinematics::Group* arm = nullptr;
  int hand = -1;
  Eigen::VectorXd ready;  // the SRDF's "ready" state, full configuration
  const kinematics::RobotModel& model() const { return *geometry->model; }
};

StatusOr<Panda> LoadPanda(const fs::path& dir) {
  Panda panda;
  panda.urdf = fs::absolute(dir / "panda.urdf");
  panda.srdf = fs::absolute(dir / "panda.srdf");
  TRAJOPT_ASSIGN_OR_RETURN(
      kinematics::RobotSource source,
      kinematics::RobotSourceFromFiles(panda.urdf.string(), panda.srdf.string()));
  TRAJOPT_ASSIGN_OR_RETURN(std::shared_ptr<const kinematics::RobotModel> model,
                           kinematics::RobotModel::Load(source));
  TRAJOPT_ASSIGN_OR_RETURN(panda.geometry, collision::RobotGeometry::Build(std::move(model)));
  const kinematics::RobotModel& m = panda.model();
  panda.arm = m.FindGroup(kGroup);
  const std::optional<int> hand = m.FindLink(kHand);
  const kinematics::GroupState* ready = m.FindGroupState(kGroup, "ready");
  if (m.num_dofs() != kPandaDofs || panda.arm == nullptr ||
      static_cast<int>(panda.arm->dofs.size()) != kPandaDofs || !hand || ready == nullptr) {
    return InvalidArgument("NOT_A_PANDA",
                           fmt::format("{}: expected 7 joints, group '{}' moving them, its "
                                       "'ready' state, and link '{}'",
                                       panda.urdf.string(), kGroup, kHand));
  }
  panda.hand = *hand;
  panda.ready = m.default_configuration();
  for (size_t k = 0; k < panda.arm->dofs.size(); ++k) {
    panda.ready(panda.arm->dofs[k]) = ready->values(static_cast<int>(k));
  }
  return panda;
}

// The robots of a layout in its scene, and the clearance checks on the
// optimizer's convex link geometry (hulls of the meshes, so a clearance
// found here holds for the meshes the engine's validator checks).
class Clearance {
 public:
  static StatusOr<Clearance> Create(const Panda& panda, const Layout& layout,
                                    const collision::Scene& scene) {
    Clearance c(panda);
    for (const Pose& base : layout.bases) {
      c.X_WB_.push_back(base.X());
      // The checker works in the robot's own frame, as the planner does.
      collision::Scene local = scene;
      for (collision::SceneObject& o : local.objects) o.X_WO = c.X_WB_.back().inverse() * o.X_WO;
      TRAJOPT_ASSIGN_OR_RETURN(collision::CollisionWorld world,
                               collision::CollisionWorld::FromScene(local));
      c.worlds_.push_back(std::move(world));
    }
    return c;
  }

  bool OfScene(int r, const Eigen::VectorXd& q) const {
    kinematics::KinematicsState state(panda_->model());
    kinematics::ForwardKinematics(panda_->model(), q, &state);
    collision::RobotCollisionChecker checker(panda_->geometry->collision, &worlds_[r]);
    std::vector<collision::Contact> contacts;
    checker.DiscreteContacts(
        state, {.check_distance_m = kClearance_m, .world = true, .self = false}, &contacts);
    return contacts.empty();
  }

  bool OfRobot(int r, const Eigen::VectorXd& q, int o, const Eigen::VectorXd& q_o) const {
    const kinematics::RobotModel& model = panda_->model();
    kinematics::KinematicsState a(model), b(model);
    kinematics::ForwardKinematics(model, q, &a);
    kinematics::ForwardKinematics(model, q_o, &b);
    const auto& geometries = panda_->geometry->collision->geometries();
    for (const auto& ga : geometries) {
      const Eigen::Isometry3d X_WGa = X_WB_[r] * a.X_WL(ga.link) * ga.X_LG;
      for (const auto& gb : geometries) {
        const Eigen::Isometry3d X_WGb = X_WB_[o] * b.X_WL(gb.link) * gb.X_LG;
        if ((X_WGa.translation() - X_WGb.translation()).norm() >
            ga.bounding_radius_m + gb.bounding_radius_m + kClearance_m) {
          continue;
        }
        if (collision::SignedDistance(*ga.shape, X_WGa, *gb.shape, X_WGb, kClearance_m).distance <
            kClearance_m) {
          return false;
        }
      }
    }
    return true;
  }

  const Eigen::Isometry3d& X_WB(int r) const { return X_WB_[r]; }

 private:
  explicit Clearance(const Panda& panda) : panda_(&panda) {}
  const Panda* panda_;
  std::vector<Eigen::Isometry3d> X_WB_;
  std::vector<collision::CollisionWorld> worlds_;
};

struct Task {
  int robot = 0;
  double start_time_s = 0;
  Eigen::VectorXd goal;
};

// A configuration a robot holds from from_s to until_s if its tasks took no
// time: a goal from its task's start to the robot's next task (forever after
// the last). The real rest at a goal lies inside that window unless the next
// task fails, which keeps the robot there longer than any window foresees.
struct Held {
  int robot = 0;
  Eigen::VectorXd q;
  double from_s = 0, until_s = 0;
};

struct MadeCell {
  Layout layout;
  collision::Scene scene;
  std::vector<Eigen::VectorXd> starts;
  std::vector<Task> tasks;  // in planning order: by start time
};

collision::Scene SceneOf(const Layout& layout) {
  collision::Scene scene;
  for (const Object& o : layout.objects) scene.objects.push_back({o.id, o.shape, o.pose.X()});
  return scene;
}

// Start times: each robot's first task within the first second, the next
// ones 2.2-4 s apart (as the dev set), so that every robot is busy while the
// others are.
std::vector<Task> MakeSchedule(Rng& rng, int robots) {
  std::vector<Task> tasks;
  for (int r = 0; r < robots; ++r) {
    const int count = rng.Int(2, 4);
    double t = Round(rng.Uniform(0.0, 1.0), 100);
    for (int k = 0; k < count; ++k) {
      tasks.push_back({r, t, {}});
      t = Round(t + rng.Uniform(2.2, 4.0), 100);
    }
  }
  std::stable_sort(tasks.begin(), tasks.end(),
                   [](const Task& a, const Task& b) { return a.start_time_s < b.start_time_s; });
  return tasks;
}

// The window a task's goal is held in: until the robot's next task.
double HeldUntil(const std::vector<Task>& tasks, size_t i) {
  for (size_t j = i + 1; j < tasks.size(); ++j) {
    if (tasks[j].robot == tasks[i].robot) return tasks[j].start_time_s;
  }
  return std::numeric_limits<double>::infinity();
}

// A start near "ready" (the hand in front of the base, above the surface),
// each a little different, as in the dev set; clear of the scene and of
// the starts already drawn. nullopt when none is found.
std::optional<Eigen::VectorXd> SampleStart(const Panda& panda, const Clearance& clear, int r,
                                           const std::vector<Eigen::VectorXd>& others, Rng& rng) {
  const double jitter_rad[kPandaDofs] = {0.3, 0.15, 0.15, 0.15, 0.15, 0.15, 0.3};
  for (int s = 0; s < kMaxStartSamples; ++s) {
    Eigen::VectorXd q = panda.ready;
    for (int d = 0; d < q.size(); ++d) q(d) += rng.Uniform(-1, 1) * jitter_rad[d];
    q = Rounded(q);
    bool ok = clear.OfScene(r, q);
    for (int o = 0; o < static_cast<int>(others.size()) && ok; ++o) {
      ok = clear.OfRobot(r, q, o, others[o]);
    }
    if (ok) return q;
  }
  return std::nullopt;
}

// A goal for robot r held from from_s to until_s: drawn uniformly in the
// joint limits until the hand points down in one of the robot's regions,
// then kept when it clears the scene, every other start and every other
// robot's goal held in an overlapping window, and the engine's validator
// finds it free at rest against the others at their starts. nullopt when
// none is found.
StatusOr<std::optional<Eigen::VectorXd>> SampleGoal(const Panda& panda, const Clearance& clear,
                                                    const planning::Cell& cell,
                                                    const std::vector<Region>& regions, int r,
                                                    double from_s, double until_s,
                                                    const std::vector<Held>& held, Rng& rng) {
  const kinematics::RobotModel& model = panda.model();
  kinematics::KinematicsState state(model);
  const double min_down = std::cos(kMaxApproachTilt_rad);
  int candidates = 0;
  for (int s = 0; s < kMaxGoalSamples && candidates < kMaxGoalCandidates; ++s) {
    Eigen::VectorXd q(model.num_dofs());
    for (int d = 0; d < q.size(); ++d) {
      // Inside the limits after rounding to 4 decimals.
      q(d) = Round(rng.Uniform(model.lower_limits()(d) + 1e-3, model.upper_limits()(d) - 1e-3));
    }
    kinematics::ForwardKinematics(model, q, &state);
    const Eigen::Isometry3d X_WH = clear.X_WB(r) * state.X_WL(panda.hand);
    if (-X_WH.linear().col(2).z() < min_down ||
        std::none_of(regions.begin(), regions.end(),
                     [&](const Region& g) { return g.Contains(X_WH.translation()); })) {
      continue;
    }
    ++candidates;
    bool ok = clear.OfScene(r, q);
    for (int o = 0; o < static_cast<int>(cell.robots().size()) && ok; ++o) {
      ok = o == r || clear.OfRobot(r, q, o, cell.robots()[o].start);
    }
    for (const Held& h : held) {
      ok = ok && (h.robot == r || h.until_s <= from_s || until_s <= h.from_s ||
                  clear.OfRobot(r, q, h.robot, h.q));
    }
    if (!ok) continue;
    TRAJOPT_ASSIGN_OR_RETURN(collision::ValidationResult v,
                             cell.ValidateTimeline(r, JointTimeline::Resting(q), 0.0));
    if (v.collision_free && v.within_limits) return std::optional<Eigen::VectorXd>(q);
  }
  return std::optional<Eigen::VectorXd>();
}

// One try at a cell on a freshly drawn layout: nullopt when some start or
// goal could not be found (the caller draws again); an error is a bug.
StatusOr<std::optional<MadeCell>> TryMakeCell(const Panda& panda,
                                              const std::function<Layout(Rng&)>& make_layout,
                                              Rng& rng) {
  MadeCell made;
  made.layout = make_layout(rng);
  made.scene = SceneOf(made.layout);
  const int robots = static_cast<int>(made.layout.bases.size());
  TRAJOPT_ASSIGN_OR_RETURN(const Clearance clear,
                           Clearance::Create(panda, made.layout, made.scene));
  std::vector<planning::CellRobot> cell_robots;
  for (int r = 0; r < robots; ++r) {
    std::optional<Eigen::VectorXd> start = SampleStart(panda, clear, r, made.starts, rng);
    if (!start) return std::nullopt;
    made.starts.push_back(*start);
    cell_robots.push_back({made.layout.names[r], panda.geometry, clear.X_WB(r), *start});
  }
  const StatusOr<std::shared_ptr<const planning::Cell>> cell =
      planning::Cell::Create(std::move(cell_robots), made.scene);
  if (!cell.ok()) {
    if (ReasonOf(cell.status()) == "START_IN_COLLISION") return std::nullopt;
    return cell.status();
  }

  made.tasks = MakeSchedule(rng, robots);
  std::vector<Held> held;
  for (size_t i = 0; i < made.tasks.size(); ++i) {
    Task& task = made.tasks[i];
    const double until_s = HeldUntil(made.tasks, i);
    TRAJOPT_ASSIGN_OR_RETURN(std::optional<Eigen::VectorXd> goal,
                             SampleGoal(panda, clear, **cell, made.layout.regions[task.robot],
                                        task.robot, task.start_time_s, until_s, held, rng));
    if (!goal) return std::nullopt;
    task.goal = *goal;
    held.push_back({task.robot, *goal, task.start_time_s, until_s});
  }
  return made;
}

std::string JointMap(const kinematics::RobotModel& model, const std::vector<int>& dofs,
                     const Eigen::VectorXd& q) {
  std::string out = "{";
  for (size_t k = 0; k < dofs.size(); ++k) {
    out += fmt::format("{}{}: {}", k ? ", " : "", model.dof_name(dofs[k]), Number(q(dofs[k])));
  }
  return out + "}";
}

std::string PositionList(const Eigen::Vector3d& p) {
  return fmt::format("[{}, {}, {}]", Number(p.x()), Number(p.y()), Number(p.z()));
}

std::string OrientationList(const Pose& pose) {
  return fmt::format("[0.0, 0.0, {}, {}]", Number(pose.qz), Number(pose.qw));
}

std::string SceneYaml(const std::string& name, const Layout& layout) {
  std::string out = fmt::format("name: {}\nworld:\n  collision_objects:\n", name);
  for (const Object& o : layout.objects) {
    std::string primitive;
    if (const auto* box = std::get_if<Box>(&o.shape)) {
      primitive = fmt::format("type: box\n      dimensions: {}", PositionList(box->size_m));
    } else {
      const auto& can = std::get<Cylinder>(o.shape);
      primitive = fmt::format("type: cylinder\n      dimensions: [{}, {}]", Number(can.length_m),
                              Number(can.radius_m));
    }
    out += fmt::format(
        "  - id: {}\n    primitives:\n    - {}\n    primitive_poses:\n    - position: {}\n"
        "      orientation: {}\n",
        o.id, primitive, PositionList(o.pose.p), OrientationList(o.pose));
  }
  return out;
}

std::string CellYaml(const Panda& panda, const MadeCell& made, const std::string& how,
                     const fs::path& cell_dir) {
  const kinematics::RobotModel& model = panda.model();
  std::vector<int> all_dofs(model.num_dofs());
  for (int d = 0; d < model.num_dofs(); ++d) all_dofs[d] = d;
  const std::string urdf = fs::relative(panda.urdf, cell_dir).generic_string();
  const std::string srdf = fs::relative(panda.srdf, cell_dir).generic_string();
  std::string out = fmt::format(
      "# {}: {}\n# {} robots, {} tasks, planned in the listed order; format: FORMAT.md "
      "(multi-robot cells)\nrobots:\n",
      how, made.layout.description, made.starts.size(), made.tasks.size());
  for (size_t r = 0; r < made.starts.size(); ++r) {
    out += fmt::format(
        "- name: {}\n  urdf: {}\n  srdf: {}\n  base_pose:\n    position: {}\n"
        "    orientation: {}\n  start: {}\n",
        made.layout.names[r], urdf, srdf, PositionList(made.layout.bases[r].p),
        OrientationList(made.layout.bases[r]), JointMap(model, all_dofs, made.starts[r]));
  }
  out += "scene: scene.yaml\ntasks:\n";
  for (const Task& task : made.tasks) {
    out += fmt::format("- robot: {}\n  group: {}\n  goal: {}\n  start_time_s: {}\n",
                       made.layout.names[task.robot], kGroup,
                       JointMap(model, panda.arm->dofs, task.goal), Number(task.start_time_s));
  }
  return out;
}

// Reads the cell back as trajopt-bench does and checks it as read (FORMAT.md
// section 5): starts by BuildCell (Cell::Create), each goal at rest against
// the others at their starts. It must also read back exactly what was
// checked while it was made.
Status CheckWrittenCell(const fs::path& file, const MadeCell& made) {
  TRAJOPT_ASSIGN_OR_RETURN(io::CellSpec spec, io::LoadCellYaml(file.string()));
  if (!spec.warnings.empty()) {
    return absl::InternalError(fmt::format("{}: {}", file.string(), spec.warnings.front()));
  }
  TRAJOPT_ASSIGN_OR_RETURN(io::LoadedCell loaded, io::BuildCell(spec));
  const planning::Cell& cell = *loaded.cell;
  bool same = cell.robots().size() == made.starts.size() &&
              loaded.tasks.size() == made.tasks.size() &&
              spec.scene.value_or(collision::Scene{}).objects.size() == made.scene.objects.size();
  for (size_t r = 0; same && r < made.starts.size(); ++r) {
    same = cell.robots()[r].start == made.starts[r] &&
           cell.robots()[r].X_WB.isApprox(made.layout.bases[r].X(), 1e-12);
  }
  for (size_t i = 0; same && i < made.tasks.size(); ++i) {
    const auto* goal = std::get_if<planning::JointGoal>(&loaded.tasks[i].request.goal);
    same = goal != nullptr && goal->positions == made.tasks[i].goal &&
           loaded.tasks[i].start_time_s == made.tasks[i].start_time_s;
  }
  if (!same) {
    return absl::InternalError(
        fmt::format("{}: reads back different from the cell that was checked", file.string()));
  }
  for (size_t i = 0; i < loaded.tasks.size(); ++i) {
    const int r = *cell.FindRobot(loaded.tasks[i].robot);
    TRAJOPT_ASSIGN_OR_RETURN(
        collision::ValidationResult v,
        cell.ValidateTimeline(r, JointTimeline::Resting(made.tasks[i].goal), 0.0));
    if (!v.collision_free || !v.within_limits) {
      return absl::InternalError(
          fmt::format("{}: tasks[{}]: the goal is {}", file.string(), i,
                      v.first_contact ? fmt::format("in contact: '{}' touches '{}'",
                                                    v.first_contact->link, v.first_contact->other)
                                      : std::string("outside the joint limits")));
    }
  }
  return absl::OkStatus();
}

int Main(int argc, char** argv) {
  CLI::App app{
      "Writes multi-robot Panda cells (cells_panda/FORMAT.md) in layouts the dev set "
      "does not have."};
  std::string panda_dir, layout_name, out_dir;
  int count = 0;
  uint64_t seed = 0;
  app.add_option("--panda-dir", panda_dir, "folder with panda.urdf, panda.srdf and meshes")
      ->required()
      ->check(CLI::ExistingDirectory);
  const std::vector<std::pair<std::string, std::function<Layout(Rng&)>>> layouts = {
      {"tri", MakeTri}, {"line", MakeLine}, {"corner", MakeCorner}};
  std::vector<std::string> layout_names;
  for (const auto& l : layouts) layout_names.push_back(l.first);
  app.add_option("--layout", layout_name, "tri, line or corner")
      ->required()
      ->check(CLI::IsMember(layout_names));
  app.add_option("--count", count, "cells to write")->required()->check(CLI::PositiveNumber);
  app.add_option("--seed", seed, "random seed")->required();
  app.add_option("--out", out_dir, "writes OUT/<layout>/cellNNNN/")->required();
  CLI11_PARSE(app, argc, argv);
  // Its index seeds the cells, so a layout's cells do not repeat another's.
  const int layout = static_cast<int>(
      std::find(layout_names.begin(), layout_names.end(), layout_name) - layout_names.begin());

  const StatusOr<Panda> panda = LoadPanda(panda_dir);
  if (!panda.ok()) {
    std::cerr << "trajopt-make-cells: " << panda.status().message() << "\n";
    return 1;
  }
  for (int n = 1; n <= count; ++n) {
    Rng rng(seed, layout, n);
    std::optional<MadeCell> made;
    int attempt = 0;
    while (!made && attempt < kMaxAttempts) {
      ++attempt;
      StatusOr<std::optional<MadeCell>> tried = TryMakeCell(*panda, layouts[layout].second, rng);
      if (!tried.ok()) {
        std::cerr << "trajopt-make-cells: " << tried.status().message() << "\n";
        return 1;
      }
      made = std::move(*tried);
    }
    if (!made) {
      std::cerr << fmt::format("trajopt-make-cells: {} cell {}: no valid cell in {} attempts\n",
                               layout_name, n, kMaxAttempts);
      return 1;
    }
    const std::string name = fmt::format("cell{:04d}", n);
    const fs::path dir = fs::absolute(fs::path(out_dir) / layout_name / name);
    std::error_code error;
    fs::create_directories(dir, error);
    if (error) {
      std::cerr << "trajopt-make-cells: cannot create " << dir << ": " << error.message() << "\n";
      return 1;
    }
    const std::string how = fmt::format(
        "{} cell {:04d} (unseen set, trajopt-make-cells --layout {} --seed {}, "
        "attempt {})",
        layout_name, n, layout_name, seed, attempt);
    Status status = WriteFile(dir / "scene.yaml",
                              SceneYaml(fmt::format("{}{:04d}", layout_name, n), made->layout));
    if (status.ok()) status = WriteFile(dir / "cell.yaml", CellYaml(*panda, *made, how, dir));
    if (status.ok()) status = CheckWrittenCell(dir / "cell.yaml", *made);
    if (!status.ok()) {
      std::cerr << "trajopt-make-cells: " << status.message() << "\n";
      return 1;
    }
    std::cerr << fmt::format("{}/{}: attempt {}, {} tasks, {} scene objects\n", layout_name, name,
                             attempt, made->tasks.size(), made->scene.objects.size());
  }
  return 0;
}

}  // namespace
}  // namespace trajopt::bench

int main(int argc, char** argv) { return trajopt::bench::Main(argc, argv); }
