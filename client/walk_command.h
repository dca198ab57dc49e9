#pragma once
// `trajopt walk`: a statically stable multi-phase humanoid walk
// (humanoid.proto) of a PlanWalkRequest file, on a server (PlanWalk, the
// robot registered with a floating base) or, without --server, in process
// through the service's own conversion and validation
// (server/humanoid_convert.h), so both print the same answer.
//
//   trajopt [--server ADDR] walk --robot URDF --srdf SRDF
//           (--request WALK.json|WALK.txtpb | --fig8 [--phases N] [--print-request])
//           [--package-path DIR ...] [--json] [--csv FILE]
//
// --fig8 is the paper's Fig. 8 demo for the Atlas of ../shared/robots/atlas_v3
// (bench/atlas_walks.h): through a door to a button, with the room inline.

#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "client/client.h"

namespace trajopt::client {

struct WalkFlags {
  std::string robot, srdf;                 // the URDF and SRDF, loaded with a floating base
  std::vector<std::string> package_paths;  // where package:// URIs are looked for
  // A PlanWalkRequest: protobuf JSON (.json) or text format (otherwise).
  // Its robot_id is set to the registered robot's; in process its scene
  // may only be inline, in the world frame.
  std::string request;
  bool fig8 = false;            // the Fig. 8 walk instead of --request
  int phases = 0;               // > 0: only the first this many phases of it
  bool print_request = false;   // print the request as JSON instead of planning
  bool json = false;  // print the PlanWalkResponse as JSON
  std::string csv;    // write the timed trajectory here: time_s, then each joint's position
};

// Adds the `walk` subcommand to `app`, filling `flags`.
CLI::App* AddWalkCommand(CLI::App& app, WalkFlags* flags);

// The request: the --request file (INVALID_ARGUMENT naming it when it does
// not parse) or the --fig8 walk for the robot of `flags`.
StatusOr<v1::PlanWalkRequest> WalkRequestOf(const WalkFlags& flags);

// The robot of `flags`, as RegisterRobot with BASE_JOINT_TYPE_FLOATING loads it.
StatusOr<v1::RegisterRobotRequest> WalkRobotRequest(const WalkFlags& flags);

// The service's answer computed here, for the robot of `flags`.
StatusOr<v1::PlanWalkResponse> PlanWalkInProcess(const WalkFlags& flags,
                                                 const v1::PlanWalkRequest& request);

// One row per phase and one for the walk.
std::string WalkSummary(const v1::PlanWalkResponse& response);

// The timed trajectory as CSV: a header "time_s,<joint>...", one row per point.
std::string WalkCsv(const v1::PlanWalkResponse& response);

}  // namespace trajopt::client
