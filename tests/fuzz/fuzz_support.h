#pragma once
// What every fuzzer asserts beyond "no crash, no sanitizer report": an
// error is a non-OK status with a stable reason and a message, and what a
// reader accepts passes the validation the next stage relies on. A broken
// invariant prints what broke and aborts, which libFuzzer reports as a
// crash and keeps the input of.

#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "engine/collision/scene.h"
#include "engine/common/status.h"
#include "engine/kinematics/robot_model.h"
#include "engine/planning/planner.h"

namespace trajopt::fuzz {

[[noreturn]] void Fail(std::string_view what, std::string_view detail);

// An error names what is wrong: non-OK, a reason (ReasonOf), a message.
void CheckError(const Status& status, std::string_view where);

// OK, or an error as CheckError wants it; true when OK.
template <typename T>
bool Accepted(const StatusOr<T>& result, std::string_view where) {
  if (result.ok()) return true;
  CheckError(result.status(), where);
  return false;
}
inline bool Accepted(const Status& status, std::string_view where) {
  if (status.ok()) return true;
  CheckError(status, where);
  return false;
}

// The structure RobotModel documents (topological order, DOF tables,
// limits, groups, collision geometry that ValidateShape/ValidatePose pass),
// finite forward kinematics at the default configuration, and a
// collision::RobotGeometry built from it (or refused with a reason).
void CheckModel(const std::shared_ptr<const kinematics::RobotModel>& model);

// ValidateScene passes, and the planner's collision worlds build or are
// refused with a reason.
void CheckScene(const collision::Scene& scene, std::string_view where);

// planning::ValidatePlanRequest's contract: OK, or INVALID_ARGUMENT with a
// reason, marked with the field at fault and saying so first
// ("PlanRequest.<field>: ...").
void CheckPlanRequest(const kinematics::RobotModel& model, const planning::PlanRequest& request,
                      std::string_view where);

// A robot for the problem readers, no meshes: the joints and groups of the
// original TrajOpt problems and the io tests (two 7-DOF arms "rightarm"
// r_j0..r_j6 and "leftarm" l_j0..l_j6 on a prismatic "torso", a 2-DOF
// "active" box a_x, a_y), with r_tool fixed to r_link6.
struct RobotText {
  std::string urdf;
  std::string srdf;
};
const RobotText& FuzzRobotText();
std::shared_ptr<const kinematics::RobotModel> FuzzRobot();

// `data` cut at every occurrence of `marker`: the part before the first,
// then each part after one.
std::vector<std::string_view> Split(std::string_view data, std::string_view marker);

// The first byte of an input that selects among a few cases: '0' + n is n,
// so that text seeds can start with a digit.
inline uint8_t Digit(uint8_t byte) { return static_cast<uint8_t>(byte - '0'); }

inline std::string_view AsText(const uint8_t* data, size_t size) {
  return {reinterpret_cast<const char*>(data), size};
}

}  // namespace trajopt::fuzz
