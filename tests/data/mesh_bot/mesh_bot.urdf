<?xml version="1.0"?>
<!-- A one-joint robot whose base collides as an STL mesh (tetra.stl: a closed
     tetrahedron, 10 cm on a side), for the tests of mesh parsing and bundling. -->
<robot name="mesh_bot">
  <link name="base">
    <collision><geometry><mesh filename="tetra.stl"/></geometry></collision>
  </link>
  <joint name="swivel" type="revolute">
    <parent link="base"/><child link="tip"/>
    <origin xyz="0 0 0.2"/><axis xyz="0 0 1"/>
    <limit lower="-1" upper="1" effort="1" velocity="1"/>
  </joint>
  <link name="tip">
    <collision><geometry><box size="0.05 0.05 0.05"/></geometry></collision>
  </link>
</robot>
