0
name: ""
robot_state:
  joint_state: {name: [j1], position: [0]}
world:
  collision_objects:
    - id: shelf
      primitives:
        - type: box
          dimensions: [0.7, 0.4, 0.04]
        - type: cylinder
          dimensions: [0.14, 0.03]
      primitive_poses:
        - position: [1, 2, 3]
          orientation: [0, 0, 0.7071067811865476, 0.7071067811865476]
        - position: [0, 0, 0.5]
          orientation: [0, 0, 0, 1]
    - id: ball
      pose: {position: [0, 0, 1], orientation: [0, 0, 0, 1]}
      primitives: [{type: sphere, dimensions: [0.1]}]
      primitive_poses: [{position: [0.5, 0, 0], orientation: [0, 0, 0, 1]}]
