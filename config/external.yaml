# Overlay for a velocity-controlled arm behind a driver (ros2_control forward_command_controller
# or arm_selforg's mock_arm_driver): load it after a preset, e.g.
#   arm_selforg up --config config/ed.yaml --config config/external.yaml --mock-driver
#   ros2 launch arm_selforg arm_selforg.launch.py config:=config/external.yaml mock_driver:=true
# The launch file takes one `config` file; the nodes resolve it over config/model.yaml and the
# preset of its `variant` (ED unless set), so for another variant add e.g. `variant: TP` to a
# copy of this file. It holds only what differs from the nodes' defaults (their Spec rows in
# arm_selforg/graph/parameters.py, e.g. joint_states_timeout 0.2 s, the driver's rate 100 Hz
# and max_velocity 5 rad/s). Swapping in a real arm: uncomment `joints` and set the driver's
# joint names (also the command order).
/**:
  ros__parameters:
    arm_interface: external      # read joint_states, command forward_velocity_controller/commands
    time_mode: realtime          # a real arm runs in real time
    publish_clock: false         # wall time: the driver stamps joint_states from its clock
    # joints: [shoulder_joint, elbow_joint]
