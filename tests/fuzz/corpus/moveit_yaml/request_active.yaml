1
group_name: active
start_state: {joint_state: {name: [a_x, a_y], position: [0, 0]}}
goal_constraints: [{joint_constraints: [{joint_name: a_x, position: 1}, {joint_name: a_y, position: -1}]}]
