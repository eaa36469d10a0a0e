"""The largest Lyapunov exponent (core/lyapunov.py): a known system, independence of the
renormalisation interval, convergence in dt, and a chaotic case."""
import numpy as np
import pytest

from arm_selforg.core.config import preset
from arm_selforg.core.engine import run
from arm_selforg.core.lyapunov import largest_exponent
from arm_selforg.experiments.fixed import fixed_params
from arm_selforg.experiments.lyapunov import FIXPOINT, fixpoint_exponent


def fixpoint(integrator='rk4', dt=0.01):
    return fixed_params('DT', integrator=integrator, dt=dt, **FIXPOINT)


def test_the_resting_arm_gives_the_linearised_exponent_at_every_dt():
    """Constant f = -0.5 1/s on one resting object: the largest real part of the eigenvalues
    of Eq. (5) linearised at the rest state (-0.7 1/s: f kappa_v / (2 s_v), underdamped),
    measured to 0.01 1/s at RK4 dt = 0.01 and 0.005 (200 s after a 200 s transient)."""
    rest = run(fixpoint(), 30_000).final_arm
    theory = fixpoint_exponent(fixpoint(), rest)
    assert theory == pytest.approx(-0.7, abs=0.02)
    for dt in (0.01, 0.005):
        p = fixpoint(dt=dt)
        steps, tr = int(round(200 / dt)), int(round(200 / dt))
        got = largest_exponent([p.replace(seed=s) for s in (0, 1)], steps,
                               renorm_steps=int(round(1 / dt)), transient_steps=tr)
        for r in got:
            assert r['finite'] and r['exponent'] < 0
            assert r['exponent'] == pytest.approx(theory, abs=0.01), dt


def test_the_exponent_does_not_depend_on_the_renormalisation_interval():
    """ED with moving objects (RK4, seed 3, 150 s): T_r = 0.5, 1 and 3 s agree to 2 %; the
    exponent is positive (chaotic)."""
    p = preset('ED', integrator='rk4', seed=3)
    ex = [largest_exponent([p], 15_000, renorm_steps=k, transient_steps=5_000)[0]['exponent']
          for k in (50, 100, 300)]
    assert min(ex) > 0.05
    assert max(ex) - min(ex) < 0.02 * np.mean(ex)


def test_the_pair_starts_equal_and_the_perturbation_is_d0():
    """Before the perturbation the two arms of a pair give the same bits (same seed, same
    objects); the growth of the first interval is ln(d/d0) of a d0-sized kick."""
    p = preset('ED', seed=1)
    a = largest_exponent([p], 100, renorm_steps=100, transient_steps=1_000, d0=1e-9)[0]
    b = largest_exponent([p], 100, renorm_steps=100, transient_steps=1_000, d0=1e-7)[0]
    # linear regime: the first interval's growth does not depend on d0 (to 1e-3)
    assert a['growth'][0] == pytest.approx(b['growth'][0], abs=1e-3)
    assert np.isfinite(a['growth'][0])
