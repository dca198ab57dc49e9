# Demo scene for demo_arm (authored for trajopt-service): the robot stands
# on a table (top at z = -0.02) facing a two-cell shelf 0.57-0.87 m in front
# of it (lower cell z 0.11-0.41, upper cell z 0.43-0.77, 0.70 m wide).
# MoveIt PlanningScene YAML: boxes are full side lengths [x, y, z], poses
# are in the robot base frame, orientations [x, y, z, w].
robot_model_name: demo_arm
name: demo_table_shelf
world:
  collision_objects:
    - id: table
      primitives:
        - type: box
          dimensions: [1.2, 1.4, 0.04]
      primitive_poses:
        - position: [0.35, 0, -0.04]
          orientation: [0, 0, 0, 1]
    - id: shelf_left
      primitives:
        - type: box
          dimensions: [0.3, 0.02, 0.8]
      primitive_poses:
        - position: [0.72, 0.36, 0.38]
          orientation: [0, 0, 0, 1]
    - id: shelf_right
      primitives:
        - type: box
          dimensions: [0.3, 0.02, 0.8]
      primitive_poses:
        - position: [0.72, -0.36, 0.38]
          orientation: [0, 0, 0, 1]
    - id: shelf_bottom
      primitives:
        - type: box
          dimensions: [0.3, 0.7, 0.02]
      primitive_poses:
        - position: [0.72, 0, 0.1]
          orientation: [0, 0, 0, 1]
    - id: shelf_middle
      primitives:
        - type: box
          dimensions: [0.3, 0.7, 0.02]
      primitive_poses:
        - position: [0.72, 0, 0.42]
          orientation: [0, 0, 0, 1]
    - id: shelf_top
      primitives:
        - type: box
          dimensions: [0.3, 0.74, 0.02]
      primitive_poses:
        - position: [0.72, 0, 0.79]
          orientation: [0, 0, 0, 1]
    - id: shelf_back
      primitives:
        - type: box
          dimensions: [0.02, 0.74, 0.8]
      primitive_poses:
        - position: [0.88, 0, 0.38]
          orientation: [0, 0, 0, 1]
