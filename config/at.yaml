# AT: adapting threshold, Eq. (8): f = f_0 (U_theta - U) exp(-mu U), tau_theta dU_theta/dt = E_t - U.
# Table 1's AT row (mu in units of 1/U_m); on top of config/model.yaml.
/**:
  ros__parameters:
    variant: AT
    kappa_v: 4.0            # rad/s, Table 1
    s_v: 2.0                # rad/s, Table 1
    mu_U_m: 34.0            # Table 1: mu = 34 / U_m
    tau_theta: 1.0          # s, Table 1
    f_0: 0.5                # 1/(J s), Table 1
