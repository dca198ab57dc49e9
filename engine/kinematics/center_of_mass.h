#pragma once
// The whole-body centre of mass from the URDF inertials and its Jacobian, as
// the statically stable humanoid motions of the paper's Sec. VII-A need it:
//   p_WCm = sum_i m_i p_WCi / M,   J_Cm = sum_i m_i J_i(p_WCi) / M
// with p_WCi link i's centre of mass in world and J_i its point Jacobian.

#include <Eigen/Core>

#include "engine/kinematics/kinematics_state.h"
#include "engine/kinematics/robot_model.h"

namespace trajopt::kinematics {

// Sum of the link masses (kg); 0 for a URDF without inertials.
double TotalMass(const RobotModel& model);

// The world position of the centre of mass for the state's configuration
// (valid after ForwardKinematics). Requires TotalMass(model) > 0.
Eigen::Vector3d CenterOfMass(const RobotModel& model, const KinematicsState& state);

// J (3 x num_dofs): d p_WCm / d q. `scratch` is a 3 x num_dofs workspace (so
// the hot path allocates nothing). Requires TotalMass(model) > 0.
void CenterOfMassJacobian(const RobotModel& model, const KinematicsState& state,
                          Eigen::Ref<Eigen::MatrixXd> J, Eigen::Ref<Eigen::MatrixXd> scratch);

}  // namespace trajopt::kinematics
