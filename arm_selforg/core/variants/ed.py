"""ED, exponentially damped dissipation, Eq. (6):

    f = f0 exp(-mu U),        tau_f df0/dt = E_t - U,        mu = mu_U_m / U_m.

f0 turns positive once U has stayed below E_t for a time of order tau_f (the hand close to an
object), and the arm takes up energy and leaves. Preset: ``config/ed.yaml`` (Table 1).
"""
from ..jit import equation
from ..mathfn import exp
from ..params import MU_U_M, TIME_CONSTANT, Spec, mu

NAME = 'ED'
STATE = (('f0', '1/s', 'prefactor of the dissipation f'),)
PARAMETERS = (
    MU_U_M,
    Spec('tau_f', 's', 'time constant of f0', 'Table 1', **TIME_CONSTANT),
)


DERIVED = ('mu',)
derived = mu            # mu (1/J) = mu_U_m / U_m: Table 1 gives mu in units of 1/U_m


def initial_state(params):
    """f0 = 0: neutral (docs/CHOICES.md)."""
    return (0.0,)


@equation
def dissipation(s, U, p):
    """f (1/s) of Eq. (6)."""
    return s[0] * exp(-p.mu * U)


@equation
def rates(s, U, p):
    """(df0/dt,) of Eq. (6)."""
    return ((p.E_t - U) / p.tau_f,)
