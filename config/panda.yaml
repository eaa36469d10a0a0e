# Franka Emika Panda as the model's arm (arm: chain): 7 joints (panda_joint1, panda_joint2, panda_joint3, panda_joint4, panda_joint5, panda_joint6, panda_joint7), rho = 0.9470 m.
# Its URDF is the package's urdf/robots/panda.urdf (licence there). The workspace and the scales
# come from `arm_selforg robot-preset --urdf panda --tip-link panda_hand_tcp` (the rule: docs/CHOICES.md, "Workspace"): the robot stands
# on a table (z = 0), the objects move in a disc 0.1 rho above it, 0.55 rho in front, radius
# 0.3 rho; s_R follows the reach as the paper's (L / 2), v_max the disc. Compose with a variant:
#   arm_selforg simulate --config config/panda.yaml --variant TP
/**:
  ros__parameters:
    arm: chain
    robot_description: panda
    base_link: ''
    tip_link: 'panda_hand_tcp'
    tool_offset: []
    joint_limits: ''
    q0: [0.0, 0.1862, 0.0, -1.8965, 0.0, 1.7132, 0.0]      # rad: the hand 0.2 rho above the disc's centre
    joint_margin: 0.05      # rad, >= dt kappa_v for every variant (TP: 0.043)
    floor_z: 0.0            # m: the table
    floor_margin: 0.0473
    disc_x: 0.5208
    disc_y: 0.0
    disc_z: 0.0947
    r_area: 0.2841
    s_R: 0.4735              # m: sqrt(3/n) rho / 2 at n = 3 (the planar arm's L / 2)
    v_max: 0.0142            # m/s: 0.1 m/s x r_area / 2
