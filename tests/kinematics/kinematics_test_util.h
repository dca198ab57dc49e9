#pragma once
// Helpers for the kinematics tests: temporary model folders, loading from
// strings, and finite-difference Jacobian checks.

#include <filesystem>
#include <map>
#include <memory>
#include <string>

#include <gtest/gtest.h>
#include <Eigen/Core>

#include "engine/kinematics/robot_model.h"

namespace trajopt::kinematics::testing {

// A fresh folder under the system temp dir, removed when the object dies.
class TempDir {
 public:
  TempDir();
  ~TempDir();
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;

  const std::filesystem::path& path() const { return path_; }
  // Writes `contents` to path()/relative (creating folders); returns the path.
  std::string Write(const std::string& relative, const std::string& contents) const;

 private:
  std::filesystem::path path_;
};

// A RobotSource whose meshes come from `meshes` (URI -> bytes).
RobotSource SourceFromStrings(const std::string& urdf, const std::string& srdf = "",
                              std::map<std::string, std::string> meshes = {});

// A URDF document: <robot name="test"> + body + </robot>.
std::string Urdf(const std::string& body);

// The project's demo robot (models/demo_arm).
std::shared_ptr<const RobotModel> LoadDemoArm(const LoadOptions& options = {});

// A configuration inside the limits (finite limits are sampled uniformly,
// infinite ones in [-2, 2]), from a fixed-seed generator.
Eigen::VectorXd RandomConfiguration(const RobotModel& model, unsigned seed);

// Checks PointJacobian and FrameJacobian of every link against central
// finite differences at q (max abs error <= tol).
void ExpectJacobiansMatchFiniteDifferences(const RobotModel& model, const Eigen::VectorXd& q,
                                           double tol = 1e-6);

}  // namespace trajopt::kinematics::testing
