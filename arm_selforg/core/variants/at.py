"""AT, adapting threshold, Eq. (8):

    f = f_0 (U_theta - U) exp(-mu U),        tau_theta dU_theta/dt = E_t - U,
    mu = mu_U_m / U_m.

f turns positive when U falls below the threshold U_theta, which itself relaxes towards E_t:
near an object U < E_t, so U_theta rises while the hand stays close and sinks while it is far.
Preset: ``config/at.yaml`` (Table 1).
"""
from ..jit import equation
from ..mathfn import exp
from ..params import MU_U_M, TIME_CONSTANT, Spec, mu

NAME = 'AT'
STATE = (('U_theta', 'J', 'the adapting threshold'),)
PARAMETERS = (
    MU_U_M,
    Spec('tau_theta', 's', 'time constant of the threshold U_theta', 'Table 1', **TIME_CONSTANT),
    Spec('f_0', '1/(J s)', 'overall scale of f', 'Table 1', lo=-1e3, hi=1e3),
)


DERIVED = ('mu',)
derived = mu            # mu (1/J) = mu_U_m / U_m: Table 1 gives mu in units of 1/U_m


def initial_state(params):
    """U_theta = E_t (docs/CHOICES.md)."""
    return (params.E_t,)


@equation
def dissipation(s, U, p):
    """f (1/s) of Eq. (8)."""
    return p.f_0 * (s[0] - U) * exp(-p.mu * U)


@equation
def rates(s, U, p):
    """(dU_theta/dt,) of Eq. (8)."""
    return ((p.E_t - U) / p.tau_theta,)
