# SO-101 (LeRobot) as the model's arm (arm: chain): 5 joints (shoulder_pan, shoulder_lift, elbow_flex, wrist_flex, wrist_roll), rho = 0.4724 m.
# Its URDF is the package's urdf/robots/so101.urdf (licence there). The workspace and the scales
# come from `arm_selforg robot-preset --urdf so101 --tip-link gripper_frame_link` (the rule: docs/CHOICES.md, "Workspace"): the robot stands
# on a table (z = 0), the objects move in a disc 0.1 rho above it, 0.55 rho in front, radius
# 0.3 rho; s_R follows the reach as the paper's (L / 2), v_max the disc. Compose with a variant:
#   arm_selforg simulate --config config/so101.yaml --variant TP
/**:
  ros__parameters:
    arm: chain
    robot_description: so101
    base_link: ''
    tip_link: 'gripper_frame_link'
    tool_offset: []
    joint_limits: ''
    q0: [-0.0018, -1.064, 0.9618, 0.5278, 0.0479]      # rad: the hand 0.2 rho above the disc's centre
    joint_margin: 0.05      # rad, >= dt kappa_v for every variant (TP: 0.043)
    floor_z: 0.0            # m: the table
    floor_margin: 0.0236
    disc_x: 0.2598
    disc_y: 0.0
    disc_z: 0.0472
    r_area: 0.1417
    s_R: 0.2362              # m: sqrt(3/n) rho / 2 at n = 3 (the planar arm's L / 2)
    v_max: 0.0071            # m/s: 0.1 m/s x r_area / 2
