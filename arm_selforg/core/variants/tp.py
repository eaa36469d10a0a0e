"""TP, trailing potential, Eq. (7): the dissipation f itself is the state (named f_TP in
traces and the internals row, beside the observable f it equals),

    tau_f df/dt = E_t - U_T,        tau_T dU_T/dt = U - U_T.

The arm dissipates while the trailing potential U_T is large and takes up energy once U_T has
fallen below E_t. f has no bound of its own (issue 9: the TP trap). Preset: ``config/tp.yaml``.
"""
from ..jit import equation
from ..params import TIME_CONSTANT, Spec, check_relaxation

NAME = 'TP'
STATE = (('f_TP', '1/s', 'the dissipation f, the state itself (the observable f equals it)'),
         ('U_T', 'J', 'the trailing potential'))
PARAMETERS = (
    Spec('tau_f', 's', 'time constant of f', 'Table 1', **TIME_CONSTANT),
    Spec('tau_T', 's', 'time constant of the trailing potential U_T', 'Table 1', **TIME_CONSTANT),
)


def check(values) -> None:
    """U_T relaxes towards U with tau_T (Eq. (7)): tau_T >= dt / 2, else Euler's U_T grows
    without bound."""
    check_relaxation(values, 'tau_T')


def initial_state(params):
    """f = 0 and U_T = U_m, as far from every object (docs/CHOICES.md)."""
    return (0.0, params.U_m)


@equation
def dissipation(s, U, p):
    """f (1/s) of Eq. (7)."""
    return s[0]


@equation
def rates(s, U, p):
    """(df/dt, dU_T/dt) of Eq. (7)."""
    return ((p.E_t - s[1]) / p.tau_f, (U - s[1]) / p.tau_T)
