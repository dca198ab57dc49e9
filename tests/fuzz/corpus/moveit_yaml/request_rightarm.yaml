1
planner_id: BKPIECEGood
group_name: rightarm
allowed_planning_time: 60
max_velocity_scaling_factor: 0.25
max_acceleration_scaling_factor: 0
start_state:
  joint_state:
    name: [r_j0, r_j1, r_j2, r_j3, r_j4, r_j5, r_j6, torso, r_finger]
    position: [0.0, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.2, 0.065]
  multi_dof_joint_state: {joint_names: [virtual_joint], transforms: [{translation: [0, 0, 0], rotation: [0, 0, 0, 1]}], twist: [], wrench: []}
goal_constraints:
  - joint_constraints:
      - {joint_name: r_j6, position: -0.6}
      - {joint_name: r_j5, position: -0.5}
      - {joint_name: r_j4, position: -0.4}
      - {joint_name: r_j3, position: -0.3}
      - {joint_name: r_j2, position: -0.2, tolerance_above: 0.001, tolerance_below: 0.001, weight: 1}
      - {joint_name: r_j1, position: -0.1}
      - {joint_name: r_j0, position: 0.0}
      - {joint_name: r_finger, position: 0.04}
