# TP: trailing potential, Eq. (7), tau_f df/dt = E_t - U_T, tau_T dU_T/dt = U - U_T.
# Standard ROS 2 parameter file: serves `arm_selforg simulate --config`, the nodes and `up`.
# Objects (section "Moving objects"): the paper's a = b = 0.001 are displacements per step at
# dt = 0.01, i.e. v_max = 0.1 m/s (S1 Video: "maximal object velocity 0.1"); t_max = 10 s.
# s_R is left out on purpose: it follows the paper's rule s_R = sqrt(3/n) L/2 (= 1 for n = 3);
# r_area defaults to the reach L = l1 + l2 and v_tar_max of Eq. (9) to v_max (M-PV).
/**:
  ros__parameters:
    variant: TP
    integrator: euler
    dt: 0.01            # s, Parameters
    seed: 0
    l1: 1.0             # m, Parameters (L = 2)
    l2: 1.0             # m
    U_m: 17.0           # J, Parameters
    E_t_over_U_m: 0.05  # E_t = 0.05 U_m, Parameters
    kappa_R: 1.0        # Parameters
    kappa_v: 4.3        # Table 1 (TP)
    s_v: 3.0            # Table 1 (TP)
    tau_f: 6.0          # s, Table 1 (TP)
    tau_T: 4.0          # s, Table 1 (TP)
    n_targets: 3
    target_motion: M-PV
    v_max: 0.1          # m/s
    t_max: 10.0         # s
