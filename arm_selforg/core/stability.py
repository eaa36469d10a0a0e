"""Runaway: the dissipation past the integration scheme's stability limit (compiled, no ROS).

Near a resting velocity Eq. (5) reads dv/dt = f T(v) - dU/dangle with T(v) = kappa_v
tanh(v / s_v), so the velocity's own rate is lambda = f kappa_v / s_v (1/s). A negative f
damps. An explicit scheme of step dt keeps that mode stable only while lambda dt stays inside
its stability interval on the negative real axis, [-c, 0]: c = 2 for Euler, c = 2.7853 for
classical RK4. Hence the limit

    f_limit = -c s_v / (kappa_v dt)        (1/s; at Euler dt = 0.01 with Table 1's kappa_v
                                            and s_v: ED -71.4, TP -139.5, AT -100)

Past it (f < f_limit) the velocity grows until T saturates -- with Euler flipping sign every
step, with RK4 (amplification above +1) without: the arm jitters or runs instead of resting,
which no choice of the physics produces and which an exact integration would not show. A run
is *runaway* from the first step whose f is below f_limit (the step and its time are reported;
the steps spent below are counted). TP's f has no bound of its own (Eq. (7)) and runs away at
the paper's scheme (``arm_selforg experiments --only trap``); ED runs away too at the edges of
the sweeps. The criterion is the same for every variant.
"""
from __future__ import annotations

from .jit import equation

RK4_INTERVAL = 2.785293563405282
"""The stability interval of classical RK4 on the negative real axis: |1 + z + z^2/2 + z^3/6
+ z^4/24| = 1 at z = -2.7853..."""
STABILITY_INTERVAL = {'euler': 2.0, 'rk4': RK4_INTERVAL}
"""c of the module docstring, per integrator (names.INTEGRATORS)."""


@equation
def f_limit(kappa_v, s_v, dt, c):
    """f_limit = -c s_v / (kappa_v dt) (1/s), the module docstring."""
    return -c * s_v / (kappa_v * dt)


@equation
def runaway_step(at, beyond, step, f, limit):
    """The runaway record of one step: (at, beyond) with ``at`` the first step past the limit
    plus one (0: never) and ``beyond`` the number of steps with f < limit."""
    below = f < limit            # selects, no branch: the lane loop stays vectorised
    return (step + 1 if below and at == 0 else at), beyond + (1 if below else 0)


def limit_of(params) -> float:
    """f_limit (1/s) of a :class:`~.params.Params` (its kappa_v, s_v, dt and integrator)."""
    return f_limit(params.kappa_v, params.s_v, params.dt,
                   STABILITY_INTERVAL[params.integrator])
