# ros2_control for the arm (urdf/arm.urdf's <ros2_control> block): a joint_state_broadcaster
# publishes joint_states, a forward_command_controller takes the controller's velocity commands
# on forward_velocity_controller/commands (std_msgs/Float64MultiArray, joints in this order).
# Started by launch/ros2_control.launch.py with the suite in external mode (config/external.yaml).
# The keys match these nodes in any namespace (launch argument namespace:=a: /a/controller_manager).
/**/controller_manager:
  ros__parameters:
    update_rate: 100                 # Hz

    joint_state_broadcaster:
      type: joint_state_broadcaster/JointStateBroadcaster

    forward_velocity_controller:
      type: forward_command_controller/ForwardCommandController

/**/forward_velocity_controller:
  ros__parameters:
    joints:
      - shoulder_joint
      - elbow_joint
    interface_name: velocity
