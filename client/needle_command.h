#pragma once
// `trajopt needle`: steerable needles and channel layouts (needle.proto),
// on a server (PlanNeedles) or, without --server, in process through the
// service's own conversion (server/needle_convert.h), so both print the
// same answer.
//
//   trajopt [--server ADDR] needle [--kind single|sequential|channels]
//           [--method shooting|collocation] [--scene pelvis|implant|none] [--seed N]
//           --target X,Y,Z[,R] ... [--arrival DX,DY,DZ ...] [--entry CX,CY,CZ,SX,SY,SZ]
//           [--steps T] [--max-curvature K] [--max-attempts N] [--json]

#include <cstdint>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "client/client.h"

namespace trajopt::client {

struct NeedleFlags {
  std::string kind = "single";
  std::string method = "shooting";
  std::string scene = "pelvis";
  uint64_t seed = 0;
  std::vector<std::string> targets;   // "x,y,z" or "x,y,z,radius" (m)
  std::vector<std::string> arrivals;  // per target, channels only
  std::string entry;                  // "cx,cy,cz,sx,sy,sz" (m)
  int steps = 0;                      // 0: the kind's default
  double max_curvature_per_m = 0;     // 0: the kind's default
  int max_attempts = 0;               // 0: the default
  bool json = false;
};

// Adds the `needle` subcommand to `app`, filling `flags`.
CLI::App* AddNeedleCommand(CLI::App& app, NeedleFlags* flags);

// The request the flags describe; INVALID_ARGUMENT for a malformed list.
StatusOr<v1::PlanNeedlesRequest> NeedleRequestOf(const NeedleFlags& flags);

// The service's answer computed here: the request converted and checked as
// the server does; its obstacles a built-in scene or none (a stored or
// inline scene needs a server's registry: INVALID_ARGUMENT).
StatusOr<v1::PlanNeedlesResponse> PlanNeedlesInProcess(const v1::PlanNeedlesRequest& request);

// One line per curve and one for the plan.
std::string NeedleSummary(const v1::PlanNeedlesResponse& response);

}  // namespace trajopt::client
