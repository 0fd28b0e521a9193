<?xml version="1.0"?>
<!-- Test robot for ssvplan: 7 moving joints (one prismatic, one continuous with a skew axis), fixed
     joints inside the chain, rotated joint origins and a floating side branch outside the chain. Not a
     real robot: its numbers only have to be different from the KR6's. -->
<robot name="arm7">
  <link name="world_mount"/>
  <link name="base"/>
  <link name="l1"/>
  <link name="l2"/>
  <link name="l3"/>
  <link name="mount"/>
  <link name="l4"/>
  <link name="l5"/>
  <link name="l6"/>
  <link name="l7"/>
  <link name="tcp"/>
  <link name="camera"/>

  <joint name="mount_joint" type="fixed">
    <parent link="world_mount"/>
    <child link="base"/>
    <origin xyz="0.1 -0.2 0.05" rpy="0 0 0.3"/>
  </joint>
  <joint name="j1" type="revolute">
    <parent link="base"/>
    <child link="l1"/>
    <origin xyz="0 0 0.3" rpy="0 0 0.2"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.5" upper="2.5" effort="10" velocity="2.0"/>
  </joint>
  <joint name="j2" type="revolute">
    <parent link="l1"/>
    <child link="l2"/>
    <origin xyz="0.05 0 0.1" rpy="0.1 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.8" upper="1.6" effort="10" velocity="1.5"/>
  </joint>
  <joint name="j3" type="prismatic">
    <parent link="l2"/>
    <child link="l3"/>
    <origin xyz="0.2 0 0" rpy="0 0.3 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="0.0" upper="0.25" effort="100" velocity="0.5"/>
  </joint>
  <joint name="l3_mount" type="fixed">
    <parent link="l3"/>
    <child link="mount"/>
    <origin xyz="0.1 0.02 0" rpy="0.5 -0.2 0.1"/>
  </joint>
  <joint name="j4" type="continuous">
    <parent link="mount"/>
    <child link="l4"/>
    <origin xyz="0.05 0 0.02" rpy="0 0 0"/>
    <axis xyz="1 1 0"/>
  </joint>
  <joint name="j5" type="revolute">
    <parent link="l4"/>
    <child link="l5"/>
    <origin xyz="0.15 0 0" rpy="0 0 -0.4"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.0" upper="2.0" effort="10" velocity="3.0"/>
  </joint>
  <joint name="j6" type="revolute">
    <parent link="l5"/>
    <child link="l6"/>
    <origin xyz="0 0.05 0.1" rpy="0 0 0"/>
    <axis xyz="0 0 -1"/>
    <limit lower="-2.9" upper="2.9" effort="10" velocity="3.5"/>
  </joint>
  <joint name="j7" type="revolute">
    <parent link="l6"/>
    <child link="l7"/>
    <origin xyz="0.08 0 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-3.0" upper="3.0" effort="10" velocity="4.0"/>
  </joint>
  <joint name="tcp_joint" type="fixed">
    <parent link="l7"/>
    <child link="tcp"/>
    <origin xyz="0 0 0.12" rpy="3.0 0.1 -0.2"/>
  </joint>
  <joint name="camera_joint" type="floating">
    <parent link="l2"/>
    <child link="camera"/>
    <origin xyz="0 0 0.1" rpy="0 0 0"/>
  </joint>
</robot>
