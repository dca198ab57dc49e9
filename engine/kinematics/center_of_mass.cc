#include "engine/kinematics/center_of_mass.h"

#include <cassert>

namespace trajopt::kinematics {

double TotalMass(const RobotModel& model) {
  double mass = 0;
  for (const Link& link : model.links()) mass += link.mass_kg;
  return mass;
}

Eigen::Vector3d CenterOfMass(const RobotModel& model, const KinematicsState& state) {
  const std::vector<Link>& links = model.links();
  Eigen::Vector3d weighted = Eigen::Vector3d::Zero();
  double mass = 0;
  for (size_t l = 0; l < links.size(); ++l) {
    if (links[l].mass_kg == 0) continue;
    weighted += links[l].mass_kg * (state.X_WL(static_cast<int>(l)) * links[l].p_LCm);
    mass += links[l].mass_kg;
  }
  assert(mass > 0);
  return weighted / mass;
}

void CenterOfMassJacobian(const RobotModel& model, const KinematicsState& state,
                          Eigen::Ref<Eigen::MatrixXd> J, Eigen::Ref<Eigen::MatrixXd> scratch) {
  assert(J.rows() == 3 && J.cols() == model.num_dofs());
  const std::vector<Link>& links = model.links();
  J.setZero();
  double mass = 0;
  for (size_t l = 0; l < links.size(); ++l) {
    if (links[l].mass_kg == 0) continue;
    const int link = static_cast<int>(l);
    PointJacobian(model, state, link, state.X_WL(link) * links[l].p_LCm, scratch);
    J += links[l].mass_kg * scratch;
    mass += links[l].mass_kg;
  }
  assert(mass > 0);
  J /= mass;
}

}  // namespace trajopt::kinematics
