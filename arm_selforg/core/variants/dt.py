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

Ordered and weighted sequences (the paper's future work, its Conclusion: "a well-defined order
or a given multi-modal probability distribution"), docs/CHOICES.md "DT order and shares":

* ``b_sequence: cyclic`` -- the objects in index order 0 -> 1 -> ... -> n-1 -> 0. An object
  that is not charging *opens* (tau_b_down db_i/dt = -b_i) only while the object before it in
  the cycle (i - 1 mod n) is the one nearest to the hand; otherwise it *closes*,
  tau_b_down db_i/dt = b_max w_i - b_i, its well flat. So the only deep well when the arm
  leaves object i is object i + 1's.
* ``b_shares`` (s_i > 0, sum 1) -- object i charges with the time constant n s_i tau_b_up
  (to b_max; b_weights then must be empty), so its residence is proportional to s_i; with the
  cyclic sequence every object is visited once per cycle and its share of the time spent on
  objects is about s_i.
"""
import math

from ..jit import equation
from ..params import TIME_CONSTANT, ParameterError, Spec, check_relaxation

NAME = 'DT'
STATE = ()
SEQUENCES = ('free', 'cyclic')
PARAMETERS = (
    Spec('f_0', '1/s', 'the constant dissipation (negative: dissipative)', 'docs/CHOICES.md',
         lo=-1e3, hi=1e3),
    Spec('tau_b_up', 's', 'time constant of a bias b_i growing while object i is followed',
         'docs/CHOICES.md', **TIME_CONSTANT),
    Spec('tau_b_down', 's', 'time constant of b_i relaxing back to 0', 'docs/CHOICES.md',
         **TIME_CONSTANT),
    Spec('b_max', 'm', 'bias reached by an object followed for long', 'docs/CHOICES.md',
         lo=0.0, hi=100.0),
    Spec('b_weights', '1', 'per-object gain w_i of the bias growth (unset or empty: all 1)',
         'docs/CHOICES.md', 'floats'),
    Spec('b_sequence', '', 'order of the visits: free (self-organised) or cyclic (index order '
         '0 -> 1 -> ... -> n-1 -> 0: only the next object opens)',
         'docs/CHOICES.md, DT order and shares', 'str', choices=SEQUENCES),
    Spec('b_shares', '1', 'prescribed share s_i of the time on each object, one per object, '
         'each > 0, sum 1; object i charges with n s_i tau_b_up (unset or empty: off)',
         'docs/CHOICES.md, DT order and shares', 'floats'),
)

DERIVED = ('cyclic', 'by_share')


def derived(params) -> dict:
    """The kernel's flags (1.0 or 0.0): the cyclic sequence, charging times from b_shares."""
    return {'cyclic': 1.0 if params.b_sequence == 'cyclic' else 0.0,
            'by_share': 1.0 if params.b_shares else 0.0}


def initial_state(params):
    return ()


def check(values) -> None:
    for name in ('tau_b_up', 'tau_b_down'):     # the biases relax with these
        check_relaxation(values, name)
    n = values['n_targets']
    w = values.get('b_weights') or []
    if w and len(w) != n:
        raise ParameterError(f"parameter 'b_weights' has {len(w)} numbers: allowed empty or "
                             f"exactly n_targets = {n}")
    s = values.get('b_shares') or []
    if not s:
        return
    if len(s) != n:
        raise ParameterError(f"parameter 'b_shares' has {len(s)} numbers: allowed empty or "
                             f'exactly n_targets = {n}')
    if min(s) <= 0.0 or abs(math.fsum(s) - 1.0) > 1e-6:
        raise ParameterError(f"parameter 'b_shares' = {s!r}: allowed shares each > 0 that sum "
                             f'to 1 (sum {math.fsum(s):.6g})')
    fastest = n * min(s) * values['tau_b_up']
    if fastest < values['dt']:
        raise ParameterError(f"parameter 'b_shares' = {s!r}: the smallest share gives a charging "
                             f"time n s_i tau_b_up = {fastest:.3g} s below dt = {values['dt']} s "
                             f"(the bias step would overshoot): allowed shares each >= "
                             f"{values['dt'] / (n * values['tau_b_up']):.3g}")
    if w:
        raise ParameterError("parameter 'b_shares' cannot be combined with 'b_weights': "
                             'allowed one of them (b_shares sets the charging times, b_weights '
                             'the charged levels)')


def object_weights(params):
    """w_i, one per object: b_weights (the charged level b_max w_i), or with b_shares the
    charging rate gain 1 / (n s_i)."""
    n = params.n_targets
    if params.b_shares:
        return [1.0 / (n * s) for s in params.b_shares]
    return list(params.b_weights or [1.0] * n)


@equation
def dissipation(s, U, p):
    """f = f_0 (1/s)."""
    return p.f_0


@equation
def rates(s, U, p):
    return ()


@equation
def bias_rate(b, w, nearest, following, next_up, p):
    """db_i/dt (m/s) of object i with bias b (m) and weight w; ``nearest``: i is the object
    nearest to the hand; ``following``: Eq. (9) holds; ``next_up``: the object before i in
    the cycle (i - 1 mod n) is the nearest one (used by the cyclic sequence)."""
    if nearest and (following or b > 0.1 * p.b_max):
        if p.by_share > 0.0:
            return (p.b_max - b) * w / p.tau_b_up
        return (p.b_max * w - b) / p.tau_b_up
    if p.cyclic > 0.0 and not next_up:
        level = p.b_max if p.by_share > 0.0 else p.b_max * w
        return (level - b) / p.tau_b_down
    return -b / p.tau_b_down
