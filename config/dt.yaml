# DT: distinguishable targets, Eq. (10) (our extension, arm_selforg/core/variants/dt.py):
# constant dissipation f = f_0 < 0 and a bias b_i per object, R_i -> sqrt(R_i^2 + b_i^2),
# charging while object i is followed. On top of config/model.yaml. Values: docs/CHOICES.md.
# With resting objects (target_motion: fixed) give v_tar_max > 0, or Eq. (9) never holds and
# no bias charges.
/**:
  ros__parameters:
    variant: DT
    kappa_v: 2.8            # rad/s: ours, equal to ED's (docs/CHOICES.md, DT defaults)
    s_v: 1.0                # rad/s: ours, equal to ED's (docs/CHOICES.md, DT defaults)
    f_0: -1.0               # 1/s: the constant dissipation (negative: dissipative)
    tau_b_up: 15.0          # s
    tau_b_down: 30.0        # s
    b_max: 0.6              # m
    b_weights: []           # empty: all 1; else one weight per object, e.g. [1.0, 0.6, 0.3]
    b_sequence: free        # free (self-organised order) or cyclic (0 -> 1 -> ... -> n-1 -> 0)
    b_shares: []            # empty: off; else a share per object, > 0, sum 1, e.g. [0.5, 0.3, 0.2]
