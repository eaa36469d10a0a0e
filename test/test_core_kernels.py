"""The two loops of core/kernels.py compute the same bits; so does plain Python.

Both loops (the readable per-arm one and the SIMD block one) call the same equations with the
same transcendentals (core/mathfn.py). Here: those transcendentals against ``math``; the two
loops bit for bit over every variant and both integrators (trajectories, statistics, traces,
histograms, objects and random numbers, long runs); an arm's bits in any block and lane; the
stepper the nodes use; and the same numbers from ``NUMBA_DISABLE_JIT=1``.
"""
import os
import pickle
import subprocess
import sys

import numpy as np
import pytest
from numba import njit

from arm_selforg.core import mathfn as mf
from arm_selforg.core import noise
from arm_selforg.core.config import preset
from arm_selforg.core.engine import Ensemble, run
from arm_selforg.core.kernels import BLOCK
from arm_selforg.core.objects import ObjectStream
from arm_selforg.core.stepper import Stepper

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


@njit(error_model='numpy')
def _mf_eval(x, out):
    for j in range(x.shape[0]):
        out[0, j] = mf.exp(x[j])
        out[1, j] = mf.expm1(x[j])
        out[2, j] = mf.tanh(x[j])
        out[3, j], out[4, j] = mf.sincos(x[j])


@pytest.mark.parametrize('lo,hi', [(-1e-12, 1e-12), (-1.0, 1.0), (-30.0, 30.0),
                                   (-700.0, 700.0), (-1e4, 1e4)])
def test_transcendentals_within_a_few_ulp_of_math(lo, hi):
    x = np.random.default_rng(1).uniform(lo, hi, 50_000)
    out = np.empty((5, x.size))
    _mf_eval(x, out)
    with np.errstate(over='ignore'):
        refs = [np.exp(x), np.expm1(x), np.tanh(x), np.sin(x), np.cos(x)]
    for name, got, ref in zip(('exp', 'expm1', 'tanh', 'sin', 'cos'), out, refs):
        if name in ('sin', 'cos') and hi > 100:       # absolute error after reduction
            assert np.max(np.abs(got - ref)) < 4e-16, name
            continue
        ok = np.abs(x) <= 708.0 if name in ('exp', 'expm1') else np.isfinite(ref)  # clamped
        ulp = np.abs(got[ok] - ref[ok]) / np.spacing(np.maximum(np.abs(ref[ok]), 1e-300))
        assert ulp.max() <= 4.0, (name, ulp.max())


def test_transcendental_edges():
    x = np.array([0.0, -0.0, 1e-300, -1e-300, 5e-324, 1e3, -1e3, 20.0, 25.0, -25.0])
    out = np.empty((5, x.size))
    _mf_eval(x, out)
    assert np.all(np.isfinite(out))
    assert out[2, 0] == 0.0 and out[2, 2] == 1e-300 and out[2, 8] == 1.0 and out[2, 9] == -1.0
    assert out[0, 0] == 1.0 and out[3, 0] == 0.0 and out[4, 0] == 1.0


@njit(error_model='numpy')
def _log_eval(x, out):
    for j in range(x.shape[0]):
        out[j] = mf.log(x[j])


def test_log_within_a_few_ulp_of_math():
    """mathfn.log (Box-Muller's, core/noise.py) over (0, 1] and beyond, against numpy."""
    rng = np.random.default_rng(2)
    x = np.concatenate([rng.uniform(0, 1, 50_000), 2.0 ** -rng.uniform(0, 60, 20_000),
                        rng.uniform(0.9, 1.1, 20_000), rng.uniform(1, 1e6, 10_000),
                        [1.0, 0.5, 2.0, 2.0 ** -53, 1.0 - 2.0 ** -53]])
    x = x[x > 0]
    out = np.empty(x.size)
    _log_eval(x, out)
    ref = np.log(x)
    ulp = np.abs(out - ref) / np.spacing(np.maximum(np.abs(ref), 1e-300))
    assert ulp.max() <= 4.0, ulp.max()
    assert out[-5] == 0.0


@njit(error_model='numpy')
def _normals(key, steps, pairs, out):
    for k in range(steps):
        for c in range(pairs):
            out[k, 2 * c], out[k, 2 * c + 1] = noise.normal_pair(key, k, c)


def test_counter_based_normals_are_standard_and_independent():
    """2e5 steps x 4 pairs of one key, and two keys: mean 0 and variance 1 within 5 standard
    errors, no correlation between components, steps (lag 1) or keys beyond 5 / sqrt(N), and
    the tails of N(0, 1) (P(|z| > 3) = 0.0027 within 5 s.e.). Seeded: keys 1 and 2."""
    N = 200_000
    a, b = np.empty((N, 8)), np.empty((N, 8))
    _normals(int(noise.noise_key(0, 1)), N, 4, a)
    _normals(int(noise.noise_key(0, 2)), N, 4, b)
    assert np.isfinite(a).all()
    assert np.abs(a.mean(axis=0)).max() < 5 / np.sqrt(N)
    assert np.abs(a.var(axis=0) - 1).max() < 5 * np.sqrt(2 / N)
    lim = 5 / np.sqrt(N)
    c = np.corrcoef(np.hstack([a, np.roll(a, -1, axis=0), b]).T)     # lag 1 and another key
    off = c - np.eye(c.shape[0])
    assert np.abs(off).max() < lim, np.abs(off).max()
    tail = np.mean(np.abs(a) > 3.0)
    assert abs(tail - 0.0027) < 5 * np.sqrt(0.0027 / a.size)
    assert noise.noise_key(0, 1) != noise.noise_key(1, 0) and noise.noise_key(3, 4) < 2 ** 53


def test_euler_maruyama_scaling_of_the_velocity_noise():
    """One step with and without sigma_v from the same state: the difference in v_alpha,
    v_beta is exactly langevin_increment = sigma_v sqrt(dt) z; over 400 keys its s.d. is
    sigma_v sqrt(dt) within 15 % (800 samples: the s.d.'s s.e. is 2.5 %), for two dt."""
    for dt in (0.01, 0.0025):
        diffs = []
        for key in range(400):
            params = preset('ED', seed=3, dt=dt, sigma_v=0.8, noise_seed=key)
            noisy, clean = Stepper(params), Stepper(params.replace(sigma_v=0.0))
            tx, ty = np.array([0.5, -0.3, 0.2]), np.array([0.1, 0.4, -0.6])
            z = np.zeros(3)
            noisy.advance(tx, ty, z, z)
            clean.advance(tx, ty, z, z)
            diffs += list(noisy.arm[2:] - clean.arm[2:])
            assert np.array_equal(noisy.arm[:2], clean.arm[:2])
        assert np.std(diffs) == pytest.approx(0.8 * np.sqrt(dt), rel=0.15)


def test_noise_off_by_default_and_sigma_zero_changes_nothing():
    """The presets carry no noise; sigma = 0 with another noise_seed gives the same bits
    (no draw happens), and a noisy arm in a block leaves a noise-free neighbour unchanged."""
    params = preset('ED', seed=2)
    assert (params.sigma_v, params.sigma_x) == (0.0, 0.0)
    a = run(params, 3_000, trace_every=10, trace_rows=300)
    b = run(params.replace(noise_seed=99), 3_000, trace_every=10, trace_rows=300)
    assert np.array_equal(a.trace, b.trace)
    ens = Ensemble([params.replace(sigma_v=0.5, sigma_x=0.05, seed=5), params],
                   trace_every=10, trace_rows=300)
    ens.advance(3_000)
    assert np.array_equal(ens.results()[1].trace, a.trace)
    assert not np.array_equal(ens.results()[0].final_arm, run(params.replace(seed=5),
                                                              3_000).final_arm)


NOISY = [preset('ED', seed=1, sigma_v=0.3, sigma_x=0.03, noise_seed=7),
         preset('TP', seed=2, sigma_v=0.1, integrator='rk4'),
         preset('DT', seed=4, f_0=-0.5, sigma_x=0.05)]


@pytest.mark.parametrize('k', range(len(NOISY)))
def test_the_two_loops_give_the_same_bits_with_noise(k):
    """Noise on: 3 arms (one of them noise-free) x 3000 steps, every array bit for bit."""
    base = NOISY[k]
    plist = [base.replace(seed=base.seed + s) for s in range(2)] + \
        [base.replace(sigma_v=0.0, sigma_x=0.0)]
    ref, fast = _both(plist, 3_000, hist_bins=40, trace_every=7, trace_rows=500)
    for name in STATE:
        assert np.array_equal(getattr(fast, name), getattr(ref, name)), name


def _both(plist, steps, **options):
    out = []
    for kernel in ('reference', 'fast'):
        ens = Ensemble(plist, kernel=kernel, **options)
        ens.advance(steps)
        out.append(ens)
    return out


VARIANTS = [preset('ED', seed=1), preset('TP', seed=2), preset('AT', seed=3),
            preset('DT', seed=4, f_0=-0.5)]
STATE = ('arm', 'state', 'bias', 'stats', 'counts', 'episodes', 'hist', 'trace', 'tx', 'ty',
         'vx', 'vy', 'left', 'cursor', 'rand', 'done')


@pytest.mark.parametrize('integrator', ['euler', 'rk4'])
@pytest.mark.parametrize('k', range(len(VARIANTS)))
def test_the_two_loops_give_the_same_bits(k, integrator):
    """3 arms x 3000 steps, histogram and trace on: every array of the engine bit for bit."""
    base = VARIANTS[k].replace(integrator=integrator)
    plist = [base.replace(seed=base.seed + s) for s in range(3)]
    ref, fast = _both(plist, 3_000, hist_bins=40, trace_every=7, trace_rows=500)
    for name in STATE:
        assert np.array_equal(getattr(fast, name), getattr(ref, name)), name
    assert fast.hist.sum() == 3 * 3_000 * base.n_targets
    assert ref.stats[:, 2].sum() > 0            # episodes happened: the tracker was exercised


@pytest.mark.parametrize('motion', ['M-PV', 'M-CV'])
def test_objects_and_random_numbers_bit_for_bit(motion):
    """Fast objects (v_max = 1 m/s: many reflections, many segments) in both loops and in the
    targets node's ObjectStream: the same positions and the same random numbers used."""
    params = preset('ED', seed=5, target_motion=motion, v_max=1.0, t_max=2.0)
    ref, fast = _both([params], 20_000)
    stream = ObjectStream(params)
    for _ in range(20_000):
        stream.advance()
    for name in ('tx', 'ty', 'vx', 'vy', 'left'):
        assert np.array_equal(getattr(fast, name)[0], getattr(ref, name)[0]), name
        assert np.array_equal(getattr(stream, name), getattr(ref, name)[0]), name


def test_an_arm_gives_the_same_bits_in_any_block_and_lane():
    plist = [preset('ED', seed=s, U_m=15.0 + s) for s in range(11)]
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
            for name in ('final_arm', 'final_state', 'stats', 'episodes', 'hist', 'trace'):
                assert np.array_equal(getattr(a, name), getattr(other, name)), name


@pytest.mark.parametrize('kernel', ['reference', 'fast'])
def test_a_non_finite_arm_counts_in_its_own_histogram_only(kernel):
    """A distance R_i that is NaN (an arm state gone non-finite, e.g. written by a caller as
    the Lyapunov runs do) falls in the last bin of its own arm's rho(R_i): int(NaN) is
    INT64_MIN, which (wrapped around) once indexed the next arm's row, and past the end of the
    histogram for the last arm (a heap write). Arm 0 NaN, arm 1 healthy; 200 steps."""
    p = preset('ED', seed=3)
    n, steps, bins = p.n_targets, 200, 6
    ens = Ensemble([p, p], hist_bins=bins, kernel=kernel)
    ens.arm[0] = np.nan
    ens.advance(steps)
    healthy = run(p, steps, hist_bins=bins).hist
    assert np.array_equal(ens.hist[1], healthy)
    assert ens.hist[0, -1] == steps * n and ens.hist[0, :-1].sum() == 0


def test_the_nodes_stepper_gives_the_engines_bits():
    """Stepper (one entry call per step, as the controller) with the objects of ObjectStream
    (as the targets node) equals the engine's run, step by step for RK4 too; the hand and
    joint speeds the step returns are those of the Python path (Stepper.hand and
    joint_speeds: the arm kind's functions called from Python) before it, bit for bit."""
    for params in (preset('TP', seed=9), preset('AT', seed=2, integrator='rk4'),
                   preset('DT', seed=3), preset('ED', seed=4, sigma_v=0.3, sigma_x=0.03),
                   preset('AT', seed=5, integrator='rk4', sigma_v=0.2, sigma_x=0.02)):
        steps = 2_000
        res = run(params, steps, trace_every=1, trace_rows=steps)
        arm, objects = Stepper(params), ObjectStream(params)
        prev = None
        for k in range(steps):
            tx, ty = objects.tx.copy(), objects.ty.copy()
            vx = (tx - prev[0]) / params.dt if prev is not None else np.zeros_like(tx)
            vy = (ty - prev[1]) / params.dt if prev is not None else np.zeros_like(ty)
            if params.integrator == 'rk4':      # the engine knows the true object velocity
                vx, vy = objects.vx.copy(), objects.vy.copy()
            hand, speeds = arm.hand(), arm.joint_speeds()
            obs = arm.advance(tx, ty, vx, vy)
            assert (obs.hand, obs.joint_speeds) == (hand, speeds), k
            row = res.trace[k]
            col = res.columns
            assert (obs.U, obs.f, obs.v_arm) == (row[col['U']], row[col['f']],
                                                 row[col['v_arm']]), k
            assert obs.distances == tuple(row[col[f'R_{i}']] for i in range(params.n_targets))
            prev = (tx, ty)
            objects.advance()
        assert np.array_equal(arm.arm, res.final_arm)
        assert np.array_equal(arm.state, res.final_state)


def test_subnormal_mode_is_restored_after_a_run():
    run(preset('ED', n_targets=1, target_motion='fixed', target_positions=[0.75, 0.75]), 2_000)
    assert np.float64(1e-300) * np.float64(1e-10) != 0.0


def test_long_runs_give_the_same_numbers_in_both_loops():
    """4 seeds x 2e5 steps per paper variant: the chaotic trajectories do not part, since both
    loops compute the same bits; P_close, P_new and the episode lists are equal."""
    for v in ('ED', 'TP', 'AT'):
        plist = [preset(v, seed=s) for s in range(4)]
        ref, fast = _both(plist, 200_000)
        for a, b in zip(ref.results(), fast.results()):
            assert (a.p_close, a.n_episodes) == (b.p_close, b.n_episodes)
            assert np.array_equal(a.episodes, b.episodes)


SCRIPT = '''
import pickle, sys
from arm_selforg.core.config import preset
from arm_selforg.core.engine import run
out = []
for v, integ, sigma in (('ED', 'euler', 0.0), ('TP', 'rk4', 0.0), ('DT', 'euler', 0.0),
                        ('AT', 'rk4', 0.2)):
    for kernel in ('reference', 'fast'):
        r = run(preset(v, seed=4, integrator=integ, sigma_v=sigma, sigma_x=sigma / 10), 60,
                trace_every=1, trace_rows=60, kernel=kernel)
        out.append(r.trace)
sys.stdout.buffer.write(pickle.dumps(out))
'''


def test_plain_python_gives_the_same_bits():
    """NUMBA_DISABLE_JIT=1 (every compiled function as Python, the fma and bit casts of
    mathfn too) against the compiled loops: 60 steps of four variants (one with noise: the
    counter hash's int64 arithmetic wraps in Python as compiled), traces bit for bit. (60, not
    150: both loops run the block code, whose plain-Python lanes are slow; every step of
    Euler and RK4 with and without noise is still compared.)"""
    def traces(disable):
        env = dict(os.environ, NUMBA_DISABLE_JIT='1' if disable else '0')
        out = subprocess.run([sys.executable, '-c', SCRIPT], env=env, cwd=ROOT,
                             capture_output=True, timeout=600, check=True)
        return pickle.loads(out.stdout)
    jit, python = traces(False), traces(True)
    assert len(jit) == len(python) == 8
    for a, b in zip(jit, python):
        assert a.shape == (60, a.shape[1]) and np.array_equal(a, b)
