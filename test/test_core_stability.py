"""The runaway record (core/stability.py) and the error bars (stats.py)."""
import math

import numpy as np
import pytest

from arm_selforg.core import following as fl
from arm_selforg.core.config import preset
from arm_selforg.core.engine import Ensemble, run, run_many
from arm_selforg.core.stability import RK4_INTERVAL, STABILITY_INTERVAL, limit_of
from arm_selforg.stats import batch_means, poisson_rate, seed_spread
from arm_selforg.graph import internals
from arm_selforg.graph.monitor import FollowingMonitor


def test_the_limit_is_where_the_linear_velocity_mode_turns_unstable():
    """dv/dt = f T(v), T(v) = kappa_v tanh(v / s_v): integrated with the scheme's own update,
    a small velocity decays just above f_limit and grows just below it."""
    for integrator in ('euler', 'rk4'):
        p = preset('TP', integrator=integrator)
        lim = limit_of(p)
        assert lim == pytest.approx(-STABILITY_INTERVAL[integrator] * p.s_v /
                                    (p.kappa_v * p.dt))

        def grows(f):
            lam, h, v = f * p.kappa_v / p.s_v, p.dt, 1e-9
            for _ in range(200):
                if integrator == 'euler':
                    v = v * (1 + h * lam)
                else:
                    z = h * lam
                    v = v * (1 + z + z * z / 2 + z ** 3 / 6 + z ** 4 / 24)
            return abs(v) > 1e-9
        assert not grows(lim * 0.999) and grows(lim * 1.001), integrator
    assert 1 + -RK4_INTERVAL + RK4_INTERVAL ** 2 / 2 - RK4_INTERVAL ** 3 / 6 + \
        RK4_INTERVAL ** 4 / 24 == pytest.approx(1.0, abs=1e-12)


def test_the_engine_flags_the_first_step_past_the_limit_and_counts_them():
    """TP with s_v = 0.01 puts f_limit at -0.47 1/s: the trace (every step) and the record
    agree on the first step below the limit and on how many steps are below; in both loops."""
    p = preset('TP', seed=3, s_v=0.01)
    lim = limit_of(p)
    steps = 20_000
    res = run(p, steps, trace_every=1, trace_rows=steps)
    f = res.trace[:, res.columns['f']]
    below = f < lim
    assert below.any() and not below.all()
    assert res.runaway
    assert res.runaway_t == pytest.approx(np.argmax(below) * p.dt)
    assert res.stats[fl.RUNAWAY_STEPS] == below.sum()
    assert res.runaway_share == pytest.approx(below.mean())
    plist = [p.replace(seed=s) for s in range(3)] + [preset('TP', seed=9)]
    rows = []
    for kernel in ('reference', 'fast'):
        ens = Ensemble(plist, kernel=kernel)
        ens.advance(steps)
        rows.append(ens.stats.copy())
    assert np.array_equal(rows[0], rows[1])
    assert rows[0][:3, fl.RUNAWAY_AT].min() > 0 and rows[0][3, fl.RUNAWAY_AT] == 0


def test_the_presets_do_not_run_away_in_a_short_run():
    for res in run_many([preset(v, seed=0) for v in ('ED', 'TP', 'AT')], 200_000):
        assert not res.runaway and math.isnan(res.runaway_t), res.params.variant
        assert res.summary()['runaway'] is False


def test_the_monitor_flags_rows_below_their_limit_and_reads_old_rows():
    lab = ','.join(internals.labels(('f0',), 1))
    mon = FollowingMonitor()
    for k, f in enumerate([-1.0, -5.0, -1.0, -6.0]):
        mon.update(internals.encode(k * 0.01, k, 0.1, f, 0.0, 0.85, 0.1, 0, (f,), (0.1,),
                                    f_limit=-4.0, hand=(0.0, 0.0, 0.0)), lab)
    s = mon.summary()
    assert s['runaway'] and s['runaway_step'] == 1 and s['runaway_t'] == pytest.approx(0.01)
    assert s['runaway_rows'] == 2
    old = ','.join(internals.EARLIER[1] + ('f0', 'R_0'))
    row = internals.Decoder().decode([0.0, 0, 0.1, -9e9, 0.0, 0.85, 0.1, 0, -9e9, 0.1], old)
    assert math.isnan(row.f_limit) and row.f == -9e9 and row.distances == (0.1,)
    mon = FollowingMonitor()
    mon.update([0.0, 0, 0.1, -9e9, 0.0, 0.85, 0.1, 0, -9e9, 0.1], old)
    assert not mon.summary()['runaway'] and mon.steps == 1


def _stats_rows(following: np.ndarray, batches: int) -> np.ndarray:
    """Cumulative stats rows at the ends of ``batches`` equal batches of a 0/1 series."""
    n = len(following)
    ends = [n * (b + 1) // batches for b in range(batches)]
    rows = np.zeros((batches, fl.N_STATS), np.int64)
    for b, e in enumerate(ends):
        rows[b, fl.N_STEPS], rows[b, fl.N_CLOSE] = e, following[:e].sum()
    return rows


def test_batch_means_match_the_binomial_error_for_independent_steps():
    """Independent steps with P = 0.4 (seed 0): the batch-means standard error equals the
    binomial sqrt(P (1 - P) / N) within 25 % (the spread of a 40-batch estimate is ~11 %)."""
    rng = np.random.default_rng(0)
    x = rng.random(400_000) < 0.4
    bm = batch_means([_stats_rows(x, 40)], dt=0.1)
    assert bm['p_close'] == pytest.approx(x.mean())
    assert bm['p_close_se'] == pytest.approx(math.sqrt(0.24 / len(x)), rel=0.25)


def test_batch_means_see_the_correlation_that_a_naive_error_misses():
    """Runs of 1,000 equal steps (seed 1): the error is sqrt(1000) ~ 32x the naive binomial
    one; batch means find it within 30 %, and seeds pooled give one error for all."""
    rng = np.random.default_rng(1)
    x = np.repeat(rng.random(400) < 0.4, 1000)
    bm = batch_means([_stats_rows(x, 40)], dt=0.1)
    p = x.mean()
    assert bm['p_close_se'] == pytest.approx(math.sqrt(p * (1 - p) / 400), rel=0.3)
    two = batch_means([_stats_rows(x, 40), _stats_rows(x[::-1].copy(), 40)], dt=0.1)
    assert two['batches'] == 80 and two['p_close_se'] < bm['p_close_se']


def test_short_batches_give_no_error_rather_than_a_wrong_one():
    x = np.ones(10_000, bool)
    bm = batch_means([_stats_rows(x, 20)], dt=0.01)       # 5 s batches
    assert math.isnan(bm['p_close_se']) and bm['p_close'] == 1.0


def test_p_new_error_is_the_ratio_estimators():
    """Batches with s_b switches out of e_b episodes drawn binomially (P = 0.2, seed 2): the
    delta-method error matches sqrt(P (1 - P) / sum e) within 25 %."""
    rng = np.random.default_rng(2)
    e = rng.integers(50, 150, size=60)
    s = rng.binomial(e, 0.2)
    rows = np.zeros((60, fl.N_STATS), np.int64)
    rows[:, fl.N_STEPS] = np.cumsum(np.full(60, 100_000))
    rows[:, fl.N_EPISODES], rows[:, fl.N_SWITCH] = np.cumsum(e), np.cumsum(s)
    bm = batch_means([rows], dt=0.01)
    assert bm['p_new'] == pytest.approx(s.sum() / (e.sum() - 1))   # pairs: one fewer
    assert bm['p_new_se'] == pytest.approx(math.sqrt(0.16 / e.sum()), rel=0.25)


def test_engine_batches_are_cumulative_and_end_at_the_run():
    res = run_many([preset('ED', seed=0)], 100_000, batches=7)[0]
    assert res.batch_stats.shape == (7, fl.N_STATS)
    assert res.batch_stats[-1, fl.N_STEPS] == 100_000
    assert (np.diff(res.batch_stats[:, fl.N_STEPS]) > 0).all()
    assert res.batch_stats[-1, fl.N_CLOSE] == res.stats[fl.N_CLOSE]


def test_poisson_interval_matches_the_chi_square_tables():
    """Garwood's 95 % interval against the chi-square tables (4-5 digits): k = 0 gives
    [0, 3.6889] / T, k = 2 [0.24221, 7.2247] / T, k = 10 [4.7954, 18.390] / T."""
    r0 = poisson_rate(0, 100.0)
    assert r0['lo'] == 0.0 and r0['hi'] == pytest.approx(3.6889 / 100, rel=1e-4)
    r2 = poisson_rate(2, 1.0)
    assert (r2['lo'], r2['hi']) == (pytest.approx(0.24221, rel=1e-4),
                                    pytest.approx(7.2247, rel=1e-4))
    r10 = poisson_rate(10, 1000.0)
    assert r10['rate'] == 0.01
    assert r10['lo'] == pytest.approx(4.7954e-3, rel=1e-4)
    assert r10['hi'] == pytest.approx(18.390e-3, rel=1e-4)


def test_range_quantile_is_the_studentized_range_for_known_sigma():
    """95 % range of k standard normals (tables: k = 2: 2.77, k = 8: 4.29), seeded MC."""
    from arm_selforg.stats import range_quantile
    assert range_quantile(2) == pytest.approx(2.77, abs=0.02)
    assert range_quantile(8) == pytest.approx(4.29, abs=0.02)


def test_seed_spread():
    s = seed_spread([1.0, 2.0, 3.0, float('nan')])
    assert s['n'] == 3 and s['mean'] == 2.0 and s['sd'] == 1.0
    assert s['se'] == pytest.approx(1 / math.sqrt(3))
