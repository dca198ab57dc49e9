trajopt_library(trajopt_planning
  SOURCES trajectory.cc initialization.cc kinematic_terms.cc collision_term.cc request_validation.cc
          humanoid_terms.cc humanoid_planner.cc
          trajectory_problem.cc result_timing.cc planner.cc
          time_parameterization.cc cell.cc
  DEPS trajopt_sco trajopt_collision trajopt_kinematics trajopt_common Threads::Threads fmt::fmt)
