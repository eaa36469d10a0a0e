# Overlay that runs the suite through a physical arm in MuJoCo (mujoco_arm_driver): load it
# after a preset,
#   arm_selforg up --config config/ed.yaml --config config/mujoco.yaml
#   ros2 launch arm_selforg arm_selforg.launch.py overlay:=mujoco.yaml   (starts mujoco_arm_driver)
# Real time on wall time (publish_clock false: no node uses sim time); with --set
# time_mode=lockstep --set publish_clock=true every node moves to the controller's /clock.
# The controller commands joint velocities on forward_velocity_controller/commands and reads
# the driver's joint_states (position, velocity, effort), exactly as with a ros2_control arm.
# The actuator and joint values (actuator_gain, torque_limit, joint_damping, joint_friction,
# sensor_noise, command_latency, physics_timestep) are mujoco_arm_driver parameters with units,
# ranges and defaults in arm_selforg/graph/parameters.py (PLANT_SETTINGS; why these defaults:
# docs/CHOICES.md, "Physical arm"); set any of them here.
/**:
  ros__parameters:
    arm_interface: external      # read joint_states, command forward_velocity_controller/commands
    arm_driver: mujoco           # arm_selforg up starts mujoco_arm_driver
    publish_clock: false         # wall time: the driver stamps joint_states from its clock
