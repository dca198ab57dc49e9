#pragma once
// MotionBenchMaker problems (../shared/benchmarks/mbm_panda) as the collision
// tests and benchmark need them: the obstacles of a sceneNNNN.yaml and the
// start/goal of a requestNNNN.yaml as full configurations, read through the
// product's importer (engine/io/moveit_yaml.h).

#include <memory>
#include <string>

#include <Eigen/Core>

#include "engine/collision/scene.h"
#include "engine/common/status.h"
#include "engine/kinematics/robot_model.h"

namespace trajopt::testing {

// Boxes ([x, y, z] full sides) and cylinders ([height, radius]), posed by
// position [x, y, z] and orientation [x, y, z, w]; one object per primitive.
StatusOr<collision::Scene> ReadMbmScene(const std::string& path);

// The request's start joint positions as a full configuration of `model`
// (joints the model lacks, e.g. fixed fingers, are ignored; the rest keep the
// model's default).
StatusOr<Eigen::VectorXd> ReadMbmStart(const kinematics::RobotModel& model,
                                       const std::string& path);

// The request's joint-space goal (goal_constraints[0].joint_constraints) as a
// full configuration, like ReadMbmStart.
StatusOr<Eigen::VectorXd> ReadMbmGoal(const kinematics::RobotModel& model, const std::string& path);

// The Panda of ../shared/robots/panda (URDF + SRDF), or an error.
StatusOr<std::shared_ptr<const kinematics::RobotModel>> LoadPanda(const std::string& shared_dir);

}  // namespace trajopt::testing
