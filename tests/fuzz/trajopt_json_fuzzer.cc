// io::ParseTrajOptJson for the fuzz robot, whose groups are those of the
// original TrajOpt problems (rightarm, leftarm, active). The first byte
// ('0' + n, n modulo 8) is the size of the start passed for problems whose
// file has none (7 fits an arm, 2 the box; 0 passes none). A
// request the reader accepts must be one ToTrajOptJson writes back, or
// refuses with a reason, and its writing must read back the same problem.

#include <cstddef>
#include <cstdint>

#include "engine/io/trajopt_json.h"
#include "tests/fuzz/fuzz_support.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace trajopt;
  using namespace trajopt::fuzz;
  if (size < 1) return 0;
  const auto model = FuzzRobot();
  io::TrajOptJsonOptions options;
  if (const int n = Digit(data[0]) % 8; n > 0) options.start = Eigen::VectorXd::Constant(n, 0.1);
  auto request = io::ParseTrajOptJson(AsText(data + 1, size - 1), "problem.json", *model, options);
  if (!Accepted(request, "ParseTrajOptJson")) return 0;
  CheckPlanRequest(*model, *request, "problem.json");

  auto written = io::ToTrajOptJson(*request, *model);
  if (!Accepted(written, "ToTrajOptJson")) return 0;
  io::TrajOptJsonOptions again;
  again.start = request->start;
  auto reread = io::ParseTrajOptJson(*written, "written.json", *model, again);
  if (!reread.ok()) Fail("ToTrajOptJson wrote what ParseTrajOptJson refuses", reread.status().ToString());
  if (reread->group != request->group || reread->num_steps != request->num_steps ||
      reread->start != request->start || reread->init != request->init) {
    Fail("ToTrajOptJson did not give back the problem", *written);
  }
  return 0;
}
