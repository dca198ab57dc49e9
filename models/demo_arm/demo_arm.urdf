<?xml version="1.0"?>
<!-- demo_arm: a 7-DOF arm authored for trajopt-service (primitive geometry only).
     Shoulder at 0.30 m, upper arm 0.40 m, forearm 0.32 m, wrist to flange
     0.08 m, tool tip 0.14 m past the flange: about 0.84 m reach to the flange.
     Axes alternate z (roll) and y (pitch) as on a KUKA iiwa-style arm; at zero
     the arm points straight up. -->
<robot name="demo_arm">
  <link name="base_link">
    <visual>
      <origin xyz="0.0 0.0 0.05" rpy="0 0 0"/>
      <geometry><cylinder radius="0.09" length="0.1"/></geometry>
    </visual>
    <collision>
      <origin xyz="0.0 0.0 0.05" rpy="0 0 0"/>
      <geometry><cylinder radius="0.09" length="0.1"/></geometry>
    </collision>
  </link>
  <joint name="joint_1" type="revolute">
    <parent link="base_link"/>
    <child link="link_1"/>
    <origin xyz="0 0 0.1" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.9" upper="2.9" effort="80" velocity="1.7"/>
  </joint>
  <link name="link_1">
    <visual>
      <origin xyz="0.0 0.0 0.1" rpy="0 0 0"/>
      <geometry><cylinder radius="0.07" length="0.2"/></geometry>
    </visual>
    <collision>
      <origin xyz="0.0 0.0 0.1" rpy="0 0 0"/>
      <geometry><cylinder radius="0.07" length="0.2"/></geometry>
    </collision>
  </link>
  <joint name="joint_2" type="revolute">
    <parent link="link_1"/>
    <child link="link_2"/>
    <origin xyz="0 0 0.2" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.9" upper="1.9" effort="80" velocity="1.7"/>
  </joint>
  <link name="link_2">
    <visual>
      <origin xyz="0 0 0.0" rpy="0 0 0"/>
      <geometry><sphere radius="0.07"/></geometry>
    </visual>
    <visual>
      <origin xyz="0.0 0.0 0.1" rpy="0 0 0"/>
      <geometry><cylinder radius="0.06" length="0.2"/></geometry>
    </visual>
    <collision>
      <origin xyz="0 0 0.0" rpy="0 0 0"/>
      <geometry><sphere radius="0.07"/></geometry>
    </collision>
    <collision>
      <origin xyz="0.0 0.0 0.1" rpy="0 0 0"/>
      <geometry><cylinder radius="0.06" length="0.2"/></geometry>
    </collision>
  </link>
  <joint name="joint_3" type="revolute">
    <parent link="link_2"/>
    <child link="link_3"/>
    <origin xyz="0 0 0.2" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.9" upper="2.9" effort="80" velocity="1.9"/>
  </joint>
  <link name="link_3">
    <visual>
      <origin xyz="0.0 0.0 0.1" rpy="0 0 0"/>
      <geometry><cylinder radius="0.06" length="0.2"/></geometry>
    </visual>
    <collision>
      <origin xyz="0.0 0.0 0.1" rpy="0 0 0"/>
      <geometry><cylinder radius="0.06" length="0.2"/></geometry>
    </collision>
  </link>
  <joint name="joint_4" type="revolute">
    <parent link="link_3"/>
    <child link="link_4"/>
    <origin xyz="0 0 0.2" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.3" upper="2.3" effort="80" velocity="2.0"/>
  </joint>
  <link name="link_4">
    <visual>
      <origin xyz="0 0 0.0" rpy="0 0 0"/>
      <geometry><sphere radius="0.065"/></geometry>
    </visual>
    <visual>
      <origin xyz="0.0 0.0 0.08" rpy="0 0 0"/>
      <geometry><cylinder radius="0.055" length="0.16"/></geometry>
    </visual>
    <collision>
      <origin xyz="0 0 0.0" rpy="0 0 0"/>
      <geometry><sphere radius="0.065"/></geometry>
    </collision>
    <collision>
      <origin xyz="0.0 0.0 0.08" rpy="0 0 0"/>
      <geometry><cylinder radius="0.055" length="0.16"/></geometry>
    </collision>
  </link>
  <joint name="joint_5" type="revolute">
    <parent link="link_4"/>
    <child link="link_5"/>
    <origin xyz="0 0 0.16" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.9" upper="2.9" effort="80" velocity="2.4"/>
  </joint>
  <link name="link_5">
    <visual>
      <origin xyz="0.0 0.0 0.08" rpy="0 0 0"/>
      <geometry><cylinder radius="0.05" length="0.16"/></geometry>
    </visual>
    <collision>
      <origin xyz="0.0 0.0 0.08" rpy="0 0 0"/>
      <geometry><cylinder radius="0.05" length="0.16"/></geometry>
    </collision>
  </link>
  <joint name="joint_6" type="revolute">
    <parent link="link_5"/>
    <child link="link_6"/>
    <origin xyz="0 0 0.16" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.0" upper="2.0" effort="80" velocity="2.4"/>
  </joint>
  <link name="link_6">
    <visual>
      <origin xyz="0 0 0.0" rpy="0 0 0"/>
      <geometry><sphere radius="0.055"/></geometry>
    </visual>
    <visual>
      <origin xyz="0.0 0.0 0.04" rpy="0 0 0"/>
      <geometry><cylinder radius="0.045" length="0.08"/></geometry>
    </visual>
    <collision>
      <origin xyz="0 0 0.0" rpy="0 0 0"/>
      <geometry><sphere radius="0.055"/></geometry>
    </collision>
    <collision>
      <origin xyz="0.0 0.0 0.04" rpy="0 0 0"/>
      <geometry><cylinder radius="0.045" length="0.08"/></geometry>
    </collision>
  </link>
  <joint name="joint_7" type="revolute">
    <parent link="link_6"/>
    <child link="link_7"/>
    <origin xyz="0 0 0.08" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.9" upper="2.9" effort="80" velocity="2.6"/>
  </joint>
  <link name="link_7">
    <visual>
      <origin xyz="0.0 0.0 0.02" rpy="0 0 0"/>
      <geometry><cylinder radius="0.04" length="0.04"/></geometry>
    </visual>
    <collision>
      <origin xyz="0.0 0.0 0.02" rpy="0 0 0"/>
      <geometry><cylinder radius="0.04" length="0.04"/></geometry>
    </collision>
  </link>
  <joint name="tool_joint" type="fixed">
    <parent link="link_7"/>
    <child link="tool"/>
    <origin xyz="0 0 0.04" rpy="0 0 0"/>
  </joint>
  <link name="tool">
    <visual>
      <origin xyz="0 0 0.02" rpy="0 0 0"/>
      <geometry><box size="0.05 0.14 0.04"/></geometry>
    </visual>
    <visual>
      <origin xyz="0 0.05 0.07" rpy="0 0 0"/>
      <geometry><box size="0.02 0.02 0.06"/></geometry>
    </visual>
    <visual>
      <origin xyz="0 -0.05 0.07" rpy="0 0 0"/>
      <geometry><box size="0.02 0.02 0.06"/></geometry>
    </visual>
    <collision>
      <origin xyz="0 0 0.02" rpy="0 0 0"/>
      <geometry><box size="0.05 0.14 0.04"/></geometry>
    </collision>
    <collision>
      <origin xyz="0 0.05 0.07" rpy="0 0 0"/>
      <geometry><box size="0.02 0.02 0.06"/></geometry>
    </collision>
    <collision>
      <origin xyz="0 -0.05 0.07" rpy="0 0 0"/>
      <geometry><box size="0.02 0.02 0.06"/></geometry>
    </collision>
  </link>
  <joint name="tool_tip_joint" type="fixed">
    <parent link="tool"/>
    <child link="tool_tip"/>
    <origin xyz="0 0 0.1" rpy="0 0 0"/>
  </joint>
  <link name="tool_tip"/>
</robot>
