// trajopt-humanoid-bench: plans the authored Atlas walks (bench/atlas_walks.h)
// with the humanoid planner and reports success and time per phase and per
// walk, wall-clock and CPU (of the planning thread):
//
//   trajopt-humanoid-bench [--count 50] [--seed S] [--json out.json]
//   trajopt-humanoid-bench --fig8            # the paper's Fig. 8 demo only
//
// The Atlas is ../shared/robots/atlas_v3 (or $TRAJOPT_SHARED_DIR, or
// --atlas-urdf) with models/atlas/atlas.srdf.

#include <algorithm>
#include <cstdlib>
#include <fstream>
#include <iostream>
#include <string>
#include <vector>

#include <fmt/format.h>
#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "bench/atlas_walks.h"
#include "engine/collision/robot_geometry.h"

namespace {

using trajopt::bench::AtlasWalk;
using trajopt::planning::HumanoidResult;

double Median(std::vector<double> v) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  const size_t n = v.size();
  return n % 2 == 1 ? v[n / 2] : (v[n / 2 - 1] + v[n / 2]) / 2;
}

std::vector<std::vector<double>> Rows(const Eigen::MatrixXd& m) {
  std::vector<std::vector<double>> rows(m.rows());
  for (int t = 0; t < m.rows(); ++t) rows[t].assign(m.row(t).begin(), m.row(t).end());
  return rows;
}

std::string DefaultUrdf() {
  const char* shared = std::getenv("TRAJOPT_SHARED_DIR");
  const std::string dir = shared != nullptr ? shared : TRAJOPT_SOURCE_DIR "/../shared";
  return dir + "/robots/atlas_v3/Atlas/urdf/atlas_convex_hull.relobj.urdf";
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"Plans the authored Atlas walks with the humanoid planner"};
  std::string urdf = DefaultUrdf();
  std::string srdf = TRAJOPT_SOURCE_DIR "/models/atlas/atlas.srdf";
  int count = 50;
  uint64_t seed = trajopt::bench::kAtlasWalkSeed;
  bool fig8 = false;
  std::string only;
  std::string json_path;
  app.add_option("--atlas-urdf", urdf, "the Atlas URDF");
  app.add_option("--srdf", srdf, "its SRDF (groups, disabled pairs)");
  app.add_option("--count", count, "walks to plan")->check(CLI::Range(1, 10'000));
  app.add_option("--seed", seed, "the walks' seed");
  app.add_flag("--fig8", fig8, "plan only the paper's Fig. 8 demo (a door, then a button)");
  app.add_option("--json", json_path,
                 "write every walk's phases and trajectory (rows: waypoints of joint_names) here");
  app.add_option("--only", only,
                 "plan only this walk (e.g. walk0007) and print its SCO iterations");
  CLI11_PARSE(app, argc, argv);

  auto model = trajopt::bench::LoadAtlas(urdf, srdf);
  if (!model.ok()) {
    std::cerr << "cannot load the Atlas: " << model.status() << "\n";
    return 2;
  }
  auto robot = trajopt::collision::RobotGeometry::Build(*model);
  if (!robot.ok()) {
    std::cerr << robot.status() << "\n";
    return 2;
  }
  std::vector<AtlasWalk> walks;
  if (fig8) {
    walks.push_back(trajopt::bench::Fig8Walk(**model));
  } else {
    for (int i = 0; i < count; ++i)
      walks.push_back(trajopt::bench::MakeAtlasWalk(**model, seed, i));
  }

  int successes = 0;
  std::vector<double> walk_wall, walk_cpu, phase_wall, phase_cpu, step_wall, step_cpu;
  nlohmann::json out = nlohmann::json::array();
  if (!only.empty()) {
    std::erase_if(walks, [&](const AtlasWalk& w) { return w.name != only; });
    if (walks.empty()) {
      std::cerr << "no walk named " << only << "\n";
      return 2;
    }
  }
  for (const AtlasWalk& walk : walks) {
    auto scene = trajopt::planning::PreparedScene::Build(walk.scene);
    if (!scene.ok()) {
      std::cerr << walk.name << ": " << scene.status() << "\n";
      return 2;
    }
    trajopt::planning::ProgressCallback progress;
    if (!only.empty()) {
      progress = [](const trajopt::sco::IterationSummary& s) {
        std::cout << fmt::format(
            "  iteration {} mu {:g} merit {:.6g} model {:.3g} true {:.3g} "
            "trust {:.3g} violation {:.3g}\n",
            s.iteration, s.penalty, s.merit, s.model_improve, s.true_improve, s.trust_region,
            s.max_violation);
        return true;
      };
    }
    auto result = trajopt::planning::PlanHumanoid(**robot, **scene, walk.request, progress);
    if (!result.ok()) {
      std::cerr << walk.name << ": " << result.status() << "\n";
      return 2;
    }
    const HumanoidResult& r = *result;
    successes += r.success;
    walk_wall.push_back(r.wall_time.count());
    walk_cpu.push_back(r.cpu_time.count());
    nlohmann::json phases = nlohmann::json::array();
    for (const auto& p : r.phases) {
      phase_wall.push_back(p.wall_time.count());
      phase_cpu.push_back(p.cpu_time.count());
      if (p.name.starts_with("step")) {
        step_wall.push_back(p.wall_time.count());
        step_cpu.push_back(p.cpu_time.count());
      }
      nlohmann::json violations = p.violations;
      phases.push_back(
          {{"name", p.name},
           {"first_waypoint", p.first_waypoint},
           {"success", p.success},
           {"collision_free", p.collision_free},
           {"hold_error_m", p.hold_error_m},
           {"hold_error_rad", p.hold_error_rad},
           {"min_stability_depth_m", p.min_stability_depth_m},
           {"target_error", p.target_error},
           {"termination", trajopt::sco::ToString(p.termination)},
           {"iterations", p.iterations},
           {"violations", violations},
           {"contact",
            p.first_contact ? p.first_contact->link + " / " + p.first_contact->other : ""},
           {"wall_s", p.wall_time.count()},
           {"cpu_s", p.cpu_time.count()}});
    }
    const auto& last = r.phases.back();
    std::cout << fmt::format(
        "{}: {}  ({})  phases {}/{}  wall {:.3f} s  cpu {:.3f} s{}\n", walk.name,
        r.success ? "success" : "FAILED", walk.description, r.phases.size(),
        walk.request.phases.size(), r.wall_time.count(), r.cpu_time.count(),
        r.success ? ""
                  : fmt::format("  (phase '{}': {}, collision_free {}, hold {:.2g} m {:.2g} rad, "
                                "COM depth {:.3g} m, target {:.2g}{})",
                                last.name, trajopt::sco::ToString(last.termination),
                                last.collision_free, last.hold_error_m, last.hold_error_rad,
                                last.min_stability_depth_m, last.target_error,
                                last.first_contact ? ", contact " + last.first_contact->link +
                                                         " / " + last.first_contact->other
                                                   : ""));
    out.push_back({{"name", walk.name},
                   {"success", r.success},
                   {"wall_s", r.wall_time.count()},
                   {"cpu_s", r.cpu_time.count()},
                   {"joint_names", r.joint_names},
                   {"trajectory", Rows(r.trajectory)},
                   {"phases", phases}});
  }
  std::cout << fmt::format(
      "success {}/{} = {:.2f}\n"
      "per phase ({}): median wall {:.1f} ms, cpu {:.1f} ms\n"
      "per footstep phase ({}): median wall {:.1f} ms, cpu {:.1f} ms\n"
      "per walk: median wall {:.3f} s, cpu {:.3f} s\n",
      successes, walks.size(), static_cast<double>(successes) / walks.size(), phase_wall.size(),
      1e3 * Median(phase_wall), 1e3 * Median(phase_cpu), step_wall.size(), 1e3 * Median(step_wall),
      1e3 * Median(step_cpu), Median(walk_wall), Median(walk_cpu));
  if (!json_path.empty()) std::ofstream(json_path) << out.dump(1) << "\n";
  return 0;
}
