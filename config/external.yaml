# Overlay for a velocity-controlled arm behind a driver (ros2_control forward_command_controller
# or arm_selforg's mock_arm_driver): load it after a preset, e.g.
#   arm_selforg up --config config/ed.yaml --config config/external.yaml --mock-driver
#   ros2 launch arm_selforg arm_selforg.launch.py ... (two params files)
# Swapping in a real arm needs only this file: set `joints` to the driver's joint names.
/**:
  ros__parameters:
    arm_interface: external      # read joint_states, command forward_velocity_controller/commands
    time_mode: realtime          # a real arm runs in real time
    publish_clock: false         # wall time: the driver stamps joint_states from its clock
    joint_states_timeout: 0.2    # s: older joint_states -> zero velocity + warning
    joints: [shoulder_joint, elbow_joint]
    max_velocity: 5.0            # rad/s, mock_arm_driver's limit (>= kappa_v of the presets)
    rate: 100.0                  # Hz, mock_arm_driver
