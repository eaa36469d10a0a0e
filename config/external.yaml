# Overlay for a velocity-controlled arm behind a driver (ros2_control forward_command_controller
# or arm_selforg's mock_arm_driver): load it after a preset, e.g.
#   arm_selforg up --config config/ed.yaml --config config/external.yaml --mock-driver
#   ros2 launch arm_selforg arm_selforg.launch.py config:=tp.yaml overlay:=external.yaml \
#       arm_driver:=mock
#   ros2 run arm_selforg controller --ros-args --params-file config/tp.yaml \
#       --params-file config/external.yaml          (and so targets, metrics, mock_arm_driver)
# Time base: publish_clock false puts every node on wall time (a node derives use_sim_time from
# publish_clock unless given; the driver stamps joint_states from its clock). With a driver
# that runs in a simulator owning /clock, give use_sim_time: true to every node instead.
# It holds only what differs from the nodes' defaults (their Spec rows in
# arm_selforg/graph/parameters.py, e.g. joint_states_timeout 0.2 s, the driver's rate 100 Hz
# and max_velocity 5 rad/s). Swapping in a real arm: uncomment `joints` and set the driver's
# joint names (also the command order).
/**:
  ros__parameters:
    arm_interface: external      # read joint_states, command forward_velocity_controller/commands
    time_mode: realtime          # a real arm runs in real time
    publish_clock: false         # wall time: the driver stamps joint_states from its clock
    # joints: []                 # command order (empty: the arm's own, e.g. the URDF chain's)
