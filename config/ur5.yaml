# Universal Robots UR5 as the model's arm (arm: chain): 6 joints (shoulder_pan_joint, shoulder_lift_joint, elbow_joint, wrist_1_joint, wrist_2_joint, wrist_3_joint), rho = 0.9495 m.
# Its URDF is the package's urdf/robots/ur5.urdf (licence there). The workspace and the scales
# come from `arm_selforg robot-preset --urdf ur5 --tip-link tool0` (the rule: docs/CHOICES.md, "Workspace"): the robot stands
# on a table (z = 0), the objects move in a disc 0.1 rho above it, 0.55 rho in front, radius
# 0.3 rho; s_R follows the reach as the paper's (L / 2), v_max the disc. Compose with a variant:
#   arm_selforg simulate --config config/ur5.yaml --variant TP
/**:
  ros__parameters:
    arm: chain
    robot_description: ur5
    base_link: ''
    tip_link: 'tool0'
    tool_offset: []
    joint_limits: ''
    q0: [-0.1462, -0.8674, 1.2809, 0.7283, -1.9844, 0.0]      # rad: the hand 0.2 rho above the disc's centre
    joint_margin: 0.05      # rad, >= dt kappa_v for every variant (TP: 0.043)
    floor_z: 0.0            # m: the table
    floor_margin: 0.0475
    disc_x: 0.5222
    disc_y: 0.0
    disc_z: 0.095
    r_area: 0.2849
    s_R: 0.4748              # m: sqrt(3/n) rho / 2 at n = 3 (the planar arm's L / 2)
    v_max: 0.0142            # m/s: 0.1 m/s x r_area / 2
