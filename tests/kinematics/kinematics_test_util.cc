#include "tests/kinematics/kinematics_test_util.h"

#include <fstream>
#include <random>

#include <fmt/format.h>

#include "engine/kinematics/kinematics_state.h"
#include "tests/support/shared_data.h"

namespace trajopt::kinematics::testing {

namespace fs = std::filesystem;

TempDir::TempDir() {
  std::random_device rd;
  path_ = fs::temp_directory_path() / fmt::format("trajopt_kin_{:08x}{:08x}", rd(), rd());
  fs::create_directories(path_);
}

TempDir::~TempDir() {
  std::error_code ec;
  fs::remove_all(path_, ec);
}

std::string TempDir::Write(const std::string& relative, const std::string& contents) const {
  const fs::path p = path_ / relative;
  fs::create_directories(p.parent_path());
  std::ofstream(p, std::ios::binary) << contents;
  return p.string();
}

RobotSource SourceFromStrings(const std::string& urdf, const std::string& srdf,
                              std::map<std::string, std::string> meshes) {
  RobotSource source;
  source.urdf_xml = urdf;
  source.srdf_xml = srdf;
  source.name = "test.urdf";
  source.srdf_name = "test.srdf";
  source.read_mesh = [meshes = std::move(meshes)](std::string_view uri) -> StatusOr<std::string> {
    auto it = meshes.find(std::string(uri));
    if (it == meshes.end()) {
      return NotFound("MESH_NOT_FOUND", fmt::format("mesh '{}' not found", std::string(uri)));
    }
    return it->second;
  };
  return source;
}

std::string Urdf(const std::string& body) {
  return "<?xml version=\"1.0\"?>\n<robot name=\"test\">\n" + body + "\n</robot>\n";
}

std::shared_ptr<const RobotModel> LoadDemoArm(const LoadOptions& options) {
  const std::string dir = trajopt::testing::SourceDir() + "/models/demo_arm/";
  auto source = RobotSourceFromFiles(dir + "demo_arm.urdf", dir + "demo_arm.srdf");
  EXPECT_TRUE(source.ok()) << source.status();
  if (!source.ok()) return nullptr;
  auto model = RobotModel::Load(*source, options);
  EXPECT_TRUE(model.ok()) << model.status();
  return model.ok() ? *model : nullptr;
}

Eigen::VectorXd RandomConfiguration(const RobotModel& model, unsigned seed) {
  std::mt19937 rng(seed);
  Eigen::VectorXd q(model.num_dofs());
  for (int d = 0; d < model.num_dofs(); ++d) {
    const double lo = std::isfinite(model.lower_limits()(d)) ? model.lower_limits()(d) : -2.0;
    const double hi = std::isfinite(model.upper_limits()(d)) ? model.upper_limits()(d) : 2.0;
    q(d) = std::uniform_real_distribution<double>(lo, hi)(rng);
  }
  return q;
}

void ExpectJacobiansMatchFiniteDifferences(const RobotModel& model, const Eigen::VectorXd& q,
                                           double tol) {
  const int n = model.num_dofs();
  const double h = 1e-6;
  KinematicsState state(model), plus(model), minus(model);
  ForwardKinematics(model, q, &state);
  const Eigen::Vector3d p_LP(0.03, -0.02, 0.05);  // a point fixed to each link
  Eigen::MatrixXd Jp(3, n), Jf(6, n);
  for (int link = 0; link < static_cast<int>(model.links().size()); ++link) {
    const Eigen::Vector3d p_WP = state.X_WL(link) * p_LP;
    PointJacobian(model, state, link, p_WP, Jp);
    FrameJacobian(model, state, link, Jf);
    Eigen::MatrixXd Jp_fd(3, n), Jf_fd(6, n);
    for (int d = 0; d < n; ++d) {
      Eigen::VectorXd qp = q, qm = q;
      qp(d) += h;
      qm(d) -= h;
      ForwardKinematics(model, qp, &plus);
      ForwardKinematics(model, qm, &minus);
      Jp_fd.col(d) = (plus.X_WL(link) * p_LP - minus.X_WL(link) * p_LP) / (2 * h);
      const Eigen::AngleAxisd w(plus.X_WL(link).linear() * minus.X_WL(link).linear().transpose());
      Jf_fd.col(d).head<3>() = w.axis() * w.angle() / (2 * h);
      Jf_fd.col(d).tail<3>() =
          (plus.X_WL(link).translation() - minus.X_WL(link).translation()) / (2 * h);
    }
    EXPECT_LE((Jp - Jp_fd).cwiseAbs().maxCoeff(), tol)
        << "point Jacobian of link " << model.links()[link].name << "\nanalytic\n"
        << Jp << "\nfinite differences\n"
        << Jp_fd;
    EXPECT_LE((Jf - Jf_fd).cwiseAbs().maxCoeff(), tol)
        << "frame Jacobian of link " << model.links()[link].name << "\nanalytic\n"
        << Jf << "\nfinite differences\n"
        << Jf_fd;
  }
}

}  // namespace trajopt::kinematics::testing
