<?xml version="1.0"?>
<!-- The planar 2-link arm of Koglin, Sandor & Gros (l1 = l2 = 1 m) for robot_state_publisher.
     Joint angles (arm_selforg/graph/topics.py): shoulder_joint = alpha, elbow_joint = pi - beta, so
     the hand is at l1 e(q1) + l2 e(q1 + q2) in base_link, the paper's Eqs. (1)-(2).
     The joints are continuous: the model's angles are not bounded. -->
<robot name="arm_selforg">
  <material name="arm"><color rgba="0.2 0.4 0.8 1.0"/></material>
  <material name="hand"><color rgba="0.9 0.3 0.1 1.0"/></material>

  <link name="base_link">
    <visual>
      <geometry><cylinder radius="0.08" length="0.05"/></geometry>
      <material name="arm"/>
    </visual>
  </link>

  <link name="upper_arm">
    <visual>
      <origin xyz="0.5 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.03" length="1.0"/></geometry>
      <material name="arm"/>
    </visual>
    <inertial>
      <origin xyz="0.5 0 0"/>
      <mass value="1.0"/>
      <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.0833" iyz="0" izz="0.0833"/>
    </inertial>
  </link>

  <link name="forearm">
    <visual>
      <origin xyz="0.5 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.025" length="1.0"/></geometry>
      <material name="arm"/>
    </visual>
    <inertial>
      <origin xyz="0.5 0 0"/>
      <mass value="1.0"/>
      <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.0833" iyz="0" izz="0.0833"/>
    </inertial>
  </link>

  <link name="hand">
    <visual>
      <geometry><sphere radius="0.05"/></geometry>
      <material name="hand"/>
    </visual>
  </link>

  <joint name="shoulder_joint" type="continuous">
    <parent link="base_link"/>
    <child link="upper_arm"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
  </joint>

  <joint name="elbow_joint" type="continuous">
    <parent link="upper_arm"/>
    <child link="forearm"/>
    <origin xyz="1.0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
  </joint>

  <joint name="hand_joint" type="fixed">
    <parent link="forearm"/>
    <child link="hand"/>
    <origin xyz="1.0 0 0" rpy="0 0 0"/>
  </joint>
</robot>
