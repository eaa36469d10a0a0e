# The model's shared values: the base of every parameter set (arm_selforg.core.config).
# A variant's preset (ed.yaml, tp.yaml, at.yaml, dt.yaml) and your own files go on top of it;
# `arm_selforg params --config <file>` prints the complete result. Paper sections cited.
# s_R, r_area and v_tar_max are left out on purpose: they follow the paper's rules
# s_R = sqrt(3/n) L/2 (= 1 for n = 3), r_area = L (the reach), v_tar_max = v_max (M-PV).
# No use_sim_time here or in the presets: each node derives it from the controller's
# publish_clock (default true: the others run on the controller's /clock), however it is started.
/**:
  ros__parameters:
    variant: ED             # Eq. (6); TP Eq. (7), AT Eq. (8), DT Eq. (10) (ours)
    arm: planar             # the paper's 2-joint arm, Eqs. (1)-(2); chain: a URDF (ur5.yaml, ...)
    integrator: euler       # Parameters: explicit Euler
    dt: 0.01                # s, Parameters
    seed: 0
    l1: 1.0                 # m, Parameters (L = l1 + l2 = 2)
    l2: 1.0                 # m
    U_m: 17.0               # J, Parameters
    E_t_over_U_m: 0.05      # Parameters: E_t = 0.05 U_m
    kappa_R: 1.0            # Parameters
    alpha0: 0.0             # rad: a bent arm at rest (docs/CHOICES.md)
    beta0: 1.5707963267948966
    v_alpha0: 0.0           # rad/s
    v_beta0: 0.0            # rad/s
    sigma_v: 0.0            # rad/s/sqrt(s): no noise (the paper has none; docs/CHOICES.md)
    sigma_x: 0.0            # m
    noise_seed: 0
    n_targets: 3            # Parameters
    target_motion: M-PV     # section "Moving objects"
    v_max: 0.1              # m/s: the paper's a = b = 0.001 per step at dt = 0.01 (S1 Video)
    t_max: 10.0             # s, section "Moving objects"
    criterion: eq9          # Eq. (9) for the metrics; hysteresis, gap: docs/CHOICES.md
