# TP: trailing potential, Eq. (7): tau_f df/dt = E_t - U_T, tau_T dU_T/dt = U - U_T.
# Table 1's TP row; on top of config/model.yaml.
/**:
  ros__parameters:
    variant: TP
    kappa_v: 4.3            # rad/s, Table 1
    s_v: 3.0                # rad/s, Table 1
    tau_f: 6.0              # s, Table 1
    tau_T: 4.0              # s, Table 1
