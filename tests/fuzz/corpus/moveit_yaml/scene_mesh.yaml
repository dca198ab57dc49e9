0
world:
  collision_objects:
    - id: wedge
      meshes:
        - vertices: [{x: 0, y: 0, z: 0}, {x: 1, y: 0, z: 0}, {x: 0, y: 1, z: 0}, {x: 0, y: 0, z: 1}]
          triangles: [{vertex_indices: [0, 1, 2]}, {vertex_indices: [0, 1, 3]},
                      {vertex_indices: [0, 2, 3]}, {vertex_indices: [1, 2, 3]}]
      mesh_poses: [{position: [0, 0, 2], orientation: [0, 0, 0, 1]}]
