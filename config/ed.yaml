# ED: exponentially damped dissipation, Eq. (6): f = f0 exp(-mu U), tau_f df0/dt = E_t - U.
# Table 1's ED row (mu in units of 1/U_m); on top of config/model.yaml.
/**:
  ros__parameters:
    variant: ED
    kappa_v: 2.8            # rad/s, Table 1
    s_v: 1.0                # rad/s, Table 1
    mu_U_m: 25.0            # Table 1: mu = 25 / U_m
    tau_f: 1.2              # s, Table 1
