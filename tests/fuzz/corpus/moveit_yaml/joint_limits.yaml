2
default_velocity_scaling_factor: 0.1
default_acceleration_scaling_factor: 0.1
joint_limits:
  r_j0: {has_velocity_limits: true, max_velocity: 2, has_acceleration_limits: true, max_acceleration: 3.75}
  r_j1: {has_acceleration_limits: false, max_acceleration: 9}
  r_tool_joint: {has_acceleration_limits: true, max_acceleration: 1}
  torso:
    has_position_limits: false
    has_acceleration_limits: true
    max_acceleration: 0.5
