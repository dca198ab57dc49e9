robots: [{name: solo, urdf: demo_arm.urdf, srdf: demo_arm.srdf, colour: red}]
scene: scene.yaml
tasks: [{robot: solo, group: arm, goal: {joint_1: 0.5}, start_time_s: 1.5}]
