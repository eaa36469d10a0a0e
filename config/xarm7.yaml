# UFACTORY xArm7 as the model's arm (arm: chain): 7 joints (joint1, joint2, joint3, joint4, joint5, joint6, joint7), rho = 0.7719 m.
# Its URDF is the package's urdf/robots/xarm7.urdf (licence there). The workspace and the scales
# come from `arm_selforg robot-preset --urdf xarm7` (the rule: docs/CHOICES.md, "Workspace"): the robot stands
# on a table (z = 0), the objects move in a disc 0.1 rho above it, 0.55 rho in front, radius
# 0.3 rho; s_R follows the reach as the paper's (L / 2), v_max the disc. Compose with a variant:
#   arm_selforg simulate --config config/xarm7.yaml --variant TP
/**:
  ros__parameters:
    arm: chain
    robot_description: xarm7
    base_link: ''
    tip_link: ''
    tool_offset: []
    joint_limits: ''
    q0: [-0.0, 0.155, 0.0, 0.5708, -0.0, -0.204, 0.0]      # rad: the hand 0.2 rho above the disc's centre
    joint_margin: 0.05      # rad, >= dt kappa_v for every variant (TP: 0.043)
    floor_z: 0.0            # m: the table
    floor_margin: 0.0386
    disc_x: 0.4246
    disc_y: 0.0
    disc_z: 0.0772
    r_area: 0.2316
    s_R: 0.386              # m: sqrt(3/n) rho / 2 at n = 3 (the planar arm's L / 2)
    v_max: 0.0116            # m/s: 0.1 m/s x r_area / 2
