name: fuzz_cell
robots:
  - name: left
    urdf: robots/panda.urdf
    srdf: robots/panda.srdf
    base_pose: {position: [0, -0.5, 0], orientation: [0, 0, 0, 1]}
    start: {j1: 0.5, j2: -0.25}
  - {name: right, urdf: /opt/robots/ur5.urdf, srdf: /opt/robots/ur5.srdf, base_pose: {position: [0, 0.5, 0], orientation: [0, 0, 1, 0]}}
tasks:
  - robot: left
    group: arm
    goal: {j1: 0.1, j2: 0.2}
    start_time_s: 0
  - robot: right
    group: manipulator
    goal: {shoulder_pan_joint: 1}
    start_time_s: 0.5
  - {robot: left, group: arm, goal: {j1: 0}, start_time_s: 2}
