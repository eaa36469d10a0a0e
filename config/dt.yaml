# DT: distinguishable targets, Eq. (10) of the paper's discussion (our extension, docs/CHOICES.md).
# Constant dissipation f = f_0 < 0 and a bias b_i per object, R_i -> sqrt(R_i^2 + b_i^2).
# Bias dynamics (arm_selforg.core.model.step_bias): object i charges,
#   tau_b_up db_i/dt = b_max w_i - b_i,
# while it is the object nearest to the hand and is followed (Eq. (9)) or already charging
# (b_i > b_max / 10); otherwise it discharges, tau_b_down db_i/dt = -b_i.
# A charged object's well is flat, the arm slides to another object: sequential switching
# without a dynamic dissipation function. b_weights (w_i) set each object's share of time.
# With resting objects (target_motion: fixed) give v_tar_max > 0, or Eq. (9) never holds and
# no bias charges.
/**:
  ros__parameters:
    variant: DT
    integrator: euler
    dt: 0.01            # s
    seed: 0
    l1: 1.0             # m
    l2: 1.0             # m
    U_m: 17.0           # J
    E_t_over_U_m: 0.05  # E_t of Eq. (9), which starts a bias charging
    kappa_R: 1.0
    kappa_v: 2.8        # Table 1 (ED row)
    s_v: 1.0
    f_0: -1.0           # 1/s, the constant dissipation (negative: dissipative)
    tau_b_up: 15.0      # s
    tau_b_down: 30.0    # s
    b_max: 0.6          # m
    b_weights: []       # empty: all 1; else one weight per object, e.g. [1.0, 0.6, 0.3]
    n_targets: 3
    target_motion: M-PV
    v_max: 0.1          # m/s
    t_max: 10.0         # s
