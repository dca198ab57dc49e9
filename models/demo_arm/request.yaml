# Demo MoveIt MotionPlanRequest for demo_arm in scene.yaml: from the tool
# pointing down above the table at (0.30, -0.50, 0.30) to the tool reaching
# horizontally into the upper shelf cell, tip at (0.70, 0.00, 0.60). Both ends
# are collision-free; the straight line in joint space sweeps the tool
# through the middle shelf board, which the optimizer has to bend around.
start_state:
  joint_state:
    name: [joint_1, joint_2, joint_3, joint_4, joint_5, joint_6, joint_7]
    position: [-0.8083, 0.7844, -0.4791, 1.0562, 0.3386, 1.3722, 1.9115]
goal_constraints:
  - joint_constraints:
      - joint_name: joint_1
        position: -0.317
      - joint_name: joint_2
        position: 0.4644
      - joint_name: joint_3
        position: 0.5007
      - joint_name: joint_4
        position: 1.3422
      - joint_name: joint_5
        position: 0.5654
      - joint_name: joint_6
        position: -0.2535
      - joint_name: joint_7
        position: 0.8013
group_name: arm
num_planning_attempts: 1
allowed_planning_time: 10
max_velocity_scaling_factor: 0
max_acceleration_scaling_factor: 0
