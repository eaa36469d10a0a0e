"""DT, distinguishable targets (our extension of the paper's Eq. (10), docs/CHOICES.md):

constant dissipation f = f_0 < 0 and a bias b_i per object, R_i -> sqrt(R_i^2 + b_i^2).
Object i *charges* while it is the object nearest to the hand and either is followed
(Eq. (9)) or is charging already (b_i above the latch b_max / 10), else it *discharges*:

    tau_b_up   db_i/dt = b_max w_i - b_i      (charging)
    tau_b_down db_i/dt = -b_i                  (otherwise)

A charged object's well is flat and the arm slides to another object: sequential switching
without a dynamic dissipation function; the weights w_i (``b_weights``) set each object's
share of time. The latch matters: a growing b_i lifts U above E_t, which ends Eq. (9)'s
following long before the well of object i is flat enough to let the arm go; without it b_i
would stall there and the arm stay on its first object for ever. Preset: ``config/dt.yaml``.
"""
from ..jit import equation
from ..params import ParameterError, Spec

NAME = 'DT'
STATE = ()
PARAMETERS = (
    Spec('f_0', '1/s', 'the constant dissipation (negative: dissipative)', 'docs/CHOICES.md',
         lo=-1e3, hi=1e3),
    Spec('tau_b_up', 's', 'time constant of a bias b_i growing while object i is followed',
         'docs/CHOICES.md', lo=0.0, hi=1e6, lo_open=True),
    Spec('tau_b_down', 's', 'time constant of b_i relaxing back to 0', 'docs/CHOICES.md',
         lo=0.0, hi=1e6, lo_open=True),
    Spec('b_max', 'm', 'bias reached by an object followed for long', 'docs/CHOICES.md',
         lo=0.0, hi=100.0),
    Spec('b_weights', '1', 'per-object gain w_i of the bias growth (unset or empty: all 1)',
         'docs/CHOICES.md', 'floats'),
)


def initial_state(params):
    return ()


def check(values) -> None:
    w = values.get('b_weights') or []
    if w and len(w) != values['n_targets']:
        raise ParameterError(f"parameter 'b_weights' has {len(w)} numbers: allowed empty or "
                             f"exactly n_targets = {values['n_targets']}")


def object_weights(params):
    """w_i, one per object."""
    return list(params.b_weights or [1.0] * params.n_targets)


@equation
def dissipation(s, U, p):
    """f = f_0 (1/s)."""
    return p.f_0


@equation
def rates(s, U, p):
    return ()


@equation
def bias_rate(b, w, nearest, following, p):
    """db_i/dt (m/s) of object i with bias b (m) and weight w; ``nearest``: i is the object
    nearest to the hand; ``following``: Eq. (9) holds."""
    if nearest and (following or b > 0.1 * p.b_max):
        return (p.b_max * w - b) / p.tau_b_up
    return -b / p.tau_b_down
