<?xml version="1.0"?>
<!-- The planar 2-link arm of Koglin, Sandor & Gros (l1 = l2 = 1 m) for robot_state_publisher.
     Joint angles (arm_selforg/graph/topics.py): shoulder_joint = alpha, elbow_joint = pi - beta, so
     the hand is at l1 e(q1) + l2 e(q1 + q2) in base_link, the paper's Eqs. (1)-(2).
     The joints are continuous: the model's angles are not bounded. Inertials: uniform rods of
     1 kg and 1 m about their centres, I = m L^2 / 12 = 0.0833 kg m^2 (ours: the paper has no
     masses; arm_selforg.plant builds its MuJoCo arm from them). -->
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
  <!-- ros2_control (launch/ros2_control.launch.py, config/ros2_controllers.yaml): velocity
       command interfaces, position and velocity state interfaces. mock_components/GenericSystem
       mirrors each command into the state, so it runs on any ROS install; a real arm swaps the
       <hardware> plugin for its own. -->
  <ros2_control name="arm_selforg" type="system">
    <hardware>
      <plugin>mock_components/GenericSystem</plugin>
      <param name="calculate_dynamics">true</param>
    </hardware>
    <joint name="shoulder_joint">
      <command_interface name="velocity"/>
      <state_interface name="position"/>
      <state_interface name="velocity"/>
    </joint>
    <joint name="elbow_joint">
      <command_interface name="velocity"/>
      <state_interface name="position"/>
      <state_interface name="velocity"/>
    </joint>
  </ros2_control>
</robot>
