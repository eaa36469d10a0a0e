# AT: adapting threshold, Eq. (8), f = f_0 (U_theta - U) exp(-mu U), tau_theta dU_theta/dt = E_t - U.
# Standard ROS 2 parameter file: serves `arm_selforg simulate --config`, the nodes and `up`.
# Paper values: section "Parameters" and Table 1 (mu is given in units of 1/U_m: mu_U_m).
# Objects (section "Moving objects"): the paper's a = b = 0.001 are displacements per step at
# dt = 0.01, i.e. v_max = 0.1 m/s (S1 Video: "maximal object velocity 0.1"); t_max = 10 s.
# s_R is left out on purpose: it follows the paper's rule s_R = sqrt(3/n) L/2 (= 1 for n = 3);
# r_area defaults to the reach L = l1 + l2 and v_tar_max of Eq. (9) to v_max (M-PV).
/**:
  ros__parameters:
    variant: AT
    integrator: euler
    dt: 0.01            # s, Parameters
    seed: 0
    l1: 1.0             # m, Parameters (L = 2)
    l2: 1.0             # m
    U_m: 17.0           # J, Parameters
    E_t_over_U_m: 0.05  # E_t = 0.05 U_m, Parameters
    kappa_R: 1.0        # Parameters
    kappa_v: 4.0        # Table 1 (AT)
    s_v: 2.0            # Table 1 (AT)
    mu_U_m: 34.0        # Table 1 (AT): mu = 34 / U_m
    tau_theta: 1.0      # s, Table 1 (AT)
    f_0: 0.5            # 1/s, Table 1 (AT)
    n_targets: 3
    target_motion: M-PV
    v_max: 0.1          # m/s
    t_max: 10.0         # s
