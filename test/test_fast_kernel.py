"""The fast SIMD kernel (core/fast.py, core/vecmath.py) against the readable reference.

model.py's scalar functions stay the reference; the fast kernel is a second implementation of
the physics for speed. Here: its transcendentals against ``math``; its trajectories against the
reference kernel over a short horizon (every variant, Euler and RK4); the moving objects and the
random-number consumption exactly; bit-identity of an arm whatever block and lane it runs in;
and the long-run statistics of both kernels side by side.
"""
import math

import numpy as np
import pytest
from numba import njit

from arm_selforg.core import vecmath as vm
from arm_selforg.core.engine import Ensemble, run
from arm_selforg.core.fast import BLOCK
from arm_selforg.core.presets import preset


@njit(error_model='numpy')
def _vm_eval(x, out):
    for j in range(x.shape[0]):
        out[0, j] = vm.exp(x[j])
        out[1, j] = vm.expm1(x[j])
        out[2, j] = vm.tanh(x[j])
        out[3, j], out[4, j] = vm.sincos(x[j])


@pytest.mark.parametrize('lo,hi', [(-1e-12, 1e-12), (-1.0, 1.0), (-30.0, 30.0),
                                   (-700.0, 700.0), (-1e4, 1e4)])
def test_vecmath_within_a_few_ulp_of_math(lo, hi):
    x = np.random.default_rng(1).uniform(lo, hi, 50_000)
    out = np.empty((5, x.size))
    _vm_eval(x, out)
    with np.errstate(over='ignore'):
        refs = [np.exp(x), np.expm1(x), np.tanh(x), np.sin(x), np.cos(x)]
    for name, got, ref in zip(('exp', 'expm1', 'tanh', 'sin', 'cos'), out, refs):
        if name in ('sin', 'cos') and hi > 100:       # absolute error after reduction
            assert np.max(np.abs(got - ref)) < 4e-16, name
            continue
        ok = np.abs(x) <= 708.0 if name in ('exp', 'expm1') else np.isfinite(ref)  # clamped
        ulp = np.abs(got[ok] - ref[ok]) / np.spacing(np.maximum(np.abs(ref[ok]), 1e-300))
        assert ulp.max() <= 4.0, (name, ulp.max())


def test_vecmath_edges():
    x = np.array([0.0, -0.0, 1e-300, -1e-300, 5e-324, 1e3, -1e3, 20.0, 25.0, -25.0])
    out = np.empty((5, x.size))
    _vm_eval(x, out)
    assert np.all(np.isfinite(out))
    assert out[2, 0] == 0.0 and out[2, 2] == 1e-300 and out[2, 8] == 1.0 and out[2, 9] == -1.0
    assert out[0, 0] == 1.0 and out[3, 0] == 0.0 and out[4, 0] == 1.0


def _pair(params, steps, **options):
    out = []
    for kernel in ('reference', 'fast'):
        ens = Ensemble([params], kernel=kernel, **options)
        ens.advance(steps)
        out.append(ens)
    return out


VARIANTS = [preset('ED', seed=1), preset('TP', seed=2), preset('AT', seed=3),
            preset('DT', seed=4, f_0=-0.5)]


@pytest.mark.parametrize('integrator', ['euler', 'rk4'])
@pytest.mark.parametrize('k', range(len(VARIANTS)))
def test_trajectory_agrees_with_the_reference_over_500_steps(k, integrator):
    params = VARIANTS[k].replace(integrator=integrator)
    ref, fast = _pair(params, 500, hist_bins=40, trace_every=7, trace_rows=100)
    assert np.max(np.abs(fast.arm - ref.arm)) < 1e-9
    assert np.max(np.abs(fast.diss - ref.diss)) < 1e-9
    assert np.max(np.abs(fast.bias - ref.bias)) < 1e-9
    assert np.array_equal(fast.stats, ref.stats)
    # the fast kernel writes its own histogram and trace rows: same bins, same columns
    assert np.array_equal(fast.hist, ref.hist) and fast.hist.sum() == 500 * params.n_targets
    assert fast.trace.shape == ref.trace.shape
    assert np.max(np.abs(fast.trace - ref.trace)) < 1e-9


@pytest.mark.parametrize('motion', ['M-PV', 'M-CV'])
def test_objects_and_random_numbers_exactly_as_the_reference(motion):
    """Fast objects (v_max = 1 m/s: many reflections, many segments) are bit-identical to
    objects.move_objects, and the random numbers are consumed in the same order."""
    params = preset('ED', seed=5, target_motion=motion, v_max=1.0, t_max=2.0)
    ref, fast = _pair(params, 20_000)
    for name in ('tx', 'ty', 'vx', 'vy', 'left', 'cursor'):
        assert np.array_equal(getattr(fast, name), getattr(ref, name)), name
    assert np.array_equal(fast.rand, ref.rand)


def test_an_arm_gives_the_same_bits_in_any_block_and_lane():
    plist = [preset(v, seed=s, integrator='euler') for s, v in
             enumerate(['ED', 'TP', 'AT', 'DT', 'ED', 'TP', 'AT', 'ED', 'TP', 'AT', 'ED'])]
    plist[3] = plist[3].replace(f_0=-0.5)
    assert len(plist) > BLOCK                      # a full block and a padded one
    opts = dict(hist_bins=16, trace_every=97, trace_rows=50)
    ens = Ensemble(plist, **opts)
    ens.advance(5_000)
    rev = Ensemble(plist[::-1], **opts)
    rev.advance(5_000)
    together, backwards = ens.results(), rev.results()[::-1]
    for prm, a, b in zip(plist, together, backwards):
        alone = run(prm, 5_000, **opts)
        for other in (b, alone):
            assert np.array_equal(a.final_arm, other.final_arm), prm.variant
            assert np.array_equal(a.final_diss, other.final_diss)
            assert np.array_equal(a.stats, other.stats)
            assert np.array_equal(a.episodes, other.episodes)
            assert np.array_equal(a.hist, other.hist)
            assert np.array_equal(a.trace, other.trace)


def test_rk4_ensemble_equals_single():
    plist = [preset('ED', seed=s, integrator='rk4') for s in range(3)]
    ens = Ensemble(plist)
    ens.advance(3_000)
    for prm, res in zip(plist, ens.results()):
        assert np.array_equal(res.final_arm, run(prm, 3_000).final_arm)


def test_subnormal_mode_is_restored_after_a_run():
    run(preset('ED', n_targets=1, target_motion='fixed', target_positions=[0.75, 0.75]), 2_000)
    assert np.float64(1e-300) * np.float64(1e-10) != 0.0


def test_long_run_statistics_agree_with_the_reference_kernel():
    """Both kernels over 4 seeds x 2e5 steps per paper variant (they share the objects but the
    arm trajectories part after some hundred seconds, chaos): mean P_close within 0.08 (about
    3 sigma of the difference of two such means; seed spread of P_close ~0.05 at 2e5 steps) and
    the mean episode counts within 20 %."""
    for v in ('ED', 'TP', 'AT'):
        plist = [preset(v, seed=s) for s in range(4)]
        res = {}
        for kernel in ('reference', 'fast'):
            ens = Ensemble(plist, kernel=kernel)
            ens.advance(200_000)
            out = ens.results()
            res[kernel] = (np.mean([r.p_close for r in out]), np.mean([r.n_episodes for r in out]))
        (pc_r, ne_r), (pc_f, ne_f) = res['reference'], res['fast']
        assert abs(pc_f - pc_r) < 0.08, (v, pc_f, pc_r)
        assert abs(ne_f - ne_r) < 0.2 * ne_r, (v, ne_f, ne_r)
        assert math.isfinite(pc_f)
