"""The model's pieces against their definitions: Eqs. (1)-(5) and the moving objects."""
import math

import numpy as np
import pytest

from arm_selforg.core import equations as eq
from arm_selforg.core.arms.planar import hand
from arm_selforg.core.config import preset
from arm_selforg.core.engine import Ensemble, run, run_many
from arm_selforg.core.following import FollowingTracker
from arm_selforg.core.kernels import evaluate
from arm_selforg.core.objects import ObjectStream, initial_objects


def _potential(params, alpha, beta, tx, ty, bias=None):
    """(U, dU/dalpha, dU/dbeta, nearest) through the kernels' right-hand side."""
    r = evaluate(params, [alpha, beta, 0.0, 0.0], [0.0], tx, ty, bias)
    return r['U'], r['dU_alpha'], r['dU_beta'], r['nearest']


def hand_position(a, b, l1=1.0, l2=1.0):
    return hand(a, b, l1, l2)[:2]


@pytest.mark.parametrize('n', [1, 3, 8])
def test_gradient_matches_central_differences(n):
    rng = np.random.default_rng(11)
    params = preset('ED', n_targets=n)
    for _ in range(50):
        a, b = rng.uniform(-math.pi, math.pi, 2)
        tx, ty = rng.uniform(-1.4, 1.4, (2, n))
        bias = rng.uniform(0.0, 0.5, n) if n > 1 else np.zeros(n)
        u, ga, gb, _ = _potential(params, a, b, tx, ty, bias)
        h = 1e-6
        fa = (_potential(params, a + h, b, tx, ty, bias)[0] -
              _potential(params, a - h, b, tx, ty, bias)[0]) / (2 * h)
        fb = (_potential(params, a, b + h, tx, ty, bias)[0] -
              _potential(params, a, b - h, tx, ty, bias)[0]) / (2 * h)
        scale = max(1.0, abs(fa), abs(fb))
        assert abs(ga - fa) < 1e-6 * scale and abs(gb - fb) < 1e-6 * scale, (a, b, ga, fa, gb, fb)


def test_gradient_is_finite_and_exact_with_hand_on_a_target():
    params = preset('ED')
    a, b = 0.3, 1.9
    rx, ry = hand_position(a, b)
    tx, ty = [rx, 0.5, -1.0], [ry, -0.8, 0.2]          # object 0 exactly under the hand
    u, ga, gb, nearest = _potential(params, a, b, tx, ty)
    assert u == 0.0 and nearest == 0
    assert math.isfinite(ga) and math.isfinite(gb)
    # the well of object 0 is quadratic (U ~ R^2): its gradient vanishes at the bottom
    assert ga == 0.0 and gb == 0.0
    # a little away from the bottom the analytic gradient still matches differences
    h = 1e-6
    a2 = a + 1e-4
    _, ga2, gb2, _ = _potential(params, a2, b, tx, ty)
    fa = (_potential(params, a2 + h, b, tx, ty)[0]
          - _potential(params, a2 - h, b, tx, ty)[0]) / (2 * h)
    fb = (_potential(params, a2, b + h, tx, ty)[0]
          - _potential(params, a2, b - h, tx, ty)[0]) / (2 * h)
    assert ga2 == pytest.approx(fa, rel=1e-5, abs=1e-12)
    assert gb2 == pytest.approx(fb, rel=1e-5, abs=1e-12)


def test_potential_is_Um_times_product_of_squashed_distances():
    params = preset('ED')
    a, b = 1.1, 2.5
    tx, ty = [0.2, -0.7, 1.3], [0.9, 0.1, -0.4]
    rx, ry = hand_position(a, b)
    expected = 17.0 * np.prod([math.tanh(math.hypot(rx - x, ry - y) / params.s_R) ** 2
                               for x, y in zip(tx, ty)])
    assert _potential(params, a, b, tx, ty)[0] == pytest.approx(expected, rel=1e-13)


def test_reach_and_kinematics():
    rng = np.random.default_rng(3)
    for a, b in rng.uniform(-10, 10, (1000, 2)):
        rx, ry = hand_position(a, b)
        assert math.hypot(rx, ry) <= 2.0 + 1e-12
        # Eqs. (1)-(2) as written in the paper
        assert (rx, ry) == pytest.approx((math.cos(a) - math.cos(b - a),
                                          math.sin(a) + math.sin(b - a)), abs=1e-14)
    # beta = pi is the straight arm: reach L along alpha
    rx, ry = hand_position(0.7, math.pi)
    assert (rx, ry) == pytest.approx((2 * math.cos(0.7), 2 * math.sin(0.7)))
    # beta = 0 folds the forearm back onto the upper arm
    assert hand_position(0.7, 0.0) == pytest.approx((0.0, 0.0), abs=1e-15)
    # the Jacobian is the derivative of the hand position
    a, b, h = 0.4, 2.2, 1e-7
    j = hand(a, b, 1.0, 1.0)[2:]
    hp = hand_position
    da = np.subtract(hp(a + h, b), hp(a - h, b)) / (2 * h)
    db = np.subtract(hp(a, b + h), hp(a, b - h)) / (2 * h)
    assert j == pytest.approx((da[0], da[1], db[0], db[1]), abs=1e-8)


def test_squashing_function():
    assert eq.squash(0.0, 2.8, 1.0) == 0.0
    assert eq.squash(50.0, 2.8, 1.0) == pytest.approx(2.8)
    assert eq.squash(-0.1, 4.0, 2.0) == pytest.approx(4.0 * math.tanh(-0.05), rel=1e-15)
    # one object's well: T^2 and its slope g = d(T^2)/dR / R, finite at R = 0 (the well
    # takes the squared distance |r - m|^2)
    t2, g = eq.well(0.0, 0.0, 1.0, 1.0)
    assert t2 == 0.0 and g == 2.0
    R = 0.3
    t2, g = eq.well(R * R, 0.0, 1.0, 1.0)
    assert t2 == pytest.approx(math.tanh(R) ** 2, rel=1e-15)
    assert g * R == pytest.approx(2 * math.tanh(R) * (1 - math.tanh(R) ** 2), rel=1e-14)
    # Eq. (10): the bias enters as R -> sqrt(R^2 + b^2)
    assert eq.well(0.3 ** 2, 0.4, 1.0, 1.0)[0] == pytest.approx(math.tanh(0.5) ** 2, rel=1e-15)


@pytest.mark.parametrize('motion', ['M-PV', 'M-CV'])
def test_objects_never_leave_the_disc_and_respect_the_speed(motion):
    params = preset('ED', target_motion=motion, n_targets=8, v_max=0.5, t_max=2.0)
    objects = ObjectStream(params)
    worst, fastest, draws = 0.0, 0.0, 0
    for _ in range(100_000):
        before = objects.cursor
        objects.advance()
        draws += objects.cursor != before
        worst = max(worst, float(np.max(np.hypot(objects.tx, objects.ty))))
        fastest = max(fastest, float(np.max(np.hypot(objects.vx, objects.vy))))
    assert worst <= params.r_area
    assert worst > 0.95 * params.r_area        # they do reach the boundary and come back
    assert fastest <= params.v_tar_max + 1e-12
    assert draws > 1000                        # segments were redrawn (mean t_max / 2 = 1 s)


def test_initial_objects_are_spread_over_the_disc():
    params = preset('ED', n_targets=1)
    pts = np.array([initial_objects(params, np.random.default_rng(s))[:2] for s in range(4000)])
    r = np.hypot(pts[:, 0, 0], pts[:, 1, 0])
    assert r.max() <= 2.0
    # uniform in area: P(r < L/2) = 1/4; 4000 draws, tolerance 5 sigma (sigma = 0.0068)
    assert abs(np.mean(r < 1.0) - 0.25) < 0.035


def _constant_dissipation(alpha0, beta0):
    """One resting object, f = f_0 = -1 constant (DT variant with no bias)."""
    return preset('DT', f_0=-1.0, b_max=0.0, n_targets=1, target_motion='fixed',
                  target_positions=[0.75, 0.75], alpha0=alpha0, beta0=beta0)


def test_constant_negative_dissipation_comes_to_rest_in_a_bend_fixpoint():
    ends = []
    for alpha0, beta0 in [(0.0, 1.5707963267948966), (1.5707963267948966, 4.71238898038469),
                          (-1.0, 0.5), (2.5, 5.5)]:
        res = run(_constant_dissipation(alpha0, beta0), 20_000, trace_every=100, trace_rows=200)
        a, b, va, vb = res.final_arm
        assert abs(va) < 1e-6 and abs(vb) < 1e-6
        rx, ry = hand_position(a, b)
        assert math.hypot(rx - 0.75, ry - 0.75) < 1e-6       # the hand rests on the object
        ends.append(math.sin(b))                              # sign of sin(beta): bend side
    # both bends occur: left (sin beta > 0) and right (sin beta < 0), as experiments/fixed.py
    assert min(ends) < -0.1 and max(ends) > 0.1


def test_ed_with_one_resting_object_settles_into_a_recurrent_cycle():
    params = preset('ED', n_targets=1, target_motion='fixed', target_positions=[0.75, 0.75])
    res = run(params, 400_000, trace_every=10, trace_rows=40_000)
    tr, col = res.trace, res.columns
    t, f, u = tr[:, col['t']], tr[:, col['f']], tr[:, col['U']]
    rest = u < params.E_t
    # escapes: f turns positive while resting at the object, then the hand leaves (U > E_t)
    ups = np.nonzero((f[1:] > 0) & (f[:-1] <= 0))[0]
    late = ups[t[ups] > 1000.0]                          # after a transient of 1000 s
    assert len(late) >= 5
    periods = np.diff(t[late])
    # bounded, not assumed strictly periodic: every cycle between 0.5x and 2x the median
    med = np.median(periods)
    assert 0.5 * med < periods.min() and periods.max() < 2.0 * med
    # each cycle rests near a bend fixpoint and escapes from it: at rest on the object
    # (U < E_t, |v_arm| < 0.01 m/s) for at least a quarter of the cycle (measured: 0.61), the
    # arm bent while it rests (|sin beta| > 0.5; measured >= 0.9), and away from it (U > E_t)
    speed, beta = tr[:, col['v_arm']], tr[:, col['beta']]
    for k0, k1 in zip(late[:-1], late[1:]):
        still = rest[k0:k1] & (speed[k0:k1] < 0.01)
        assert still.mean() > 0.25 and (~rest[k0:k1]).any()
        assert np.abs(np.sin(beta[k0:k1][still])).min() > 0.5


def test_same_seed_gives_bit_identical_runs_and_other_seeds_differ():
    a = run(preset('AT', seed=7), 50_000, trace_every=50, trace_rows=1000)
    b = run(preset('AT', seed=7), 50_000, trace_every=50, trace_rows=1000)
    c = run(preset('AT', seed=8), 50_000, trace_every=50, trace_rows=1000)
    assert np.array_equal(a.trace, b.trace) and np.array_equal(a.stats, b.stats)
    assert not np.array_equal(a.trace, c.trace)


def test_advancing_in_chunks_equals_one_go():
    params = preset('TP', seed=3)
    one = Ensemble([params])
    one.advance(30_000)
    many = Ensemble([params])
    for _ in range(30):
        many.advance(1_000)
    assert np.array_equal(one.arm, many.arm) and np.array_equal(one.stats, many.stats)
    assert np.array_equal(one.tx, many.tx)


def test_ensemble_equals_single_runs():
    """An arm's numbers do not depend on the arms beside it: one ensemble of differently
    parametrised ED arms, and run_many across variants, equal the runs one at a time."""
    same = [preset('ED', seed=1), preset('ED', seed=3, U_m=20.0), preset('ED', seed=4, v_max=0.5),
            preset('ED', seed=5, target_motion='M-CV')]
    ens = Ensemble(same, hist_bins=40)
    ens.advance(40_000)
    mixed = [preset('TP', seed=2), preset('AT', seed=3), preset('DT', seed=6, f_0=-0.5)]
    for prm, res in zip(same + mixed, ens.results() + run_many(mixed, 40_000, hist_bins=40)):
        alone = run(prm, 40_000, hist_bins=40)
        assert np.array_equal(res.stats, alone.stats), prm.variant
        assert np.array_equal(res.episodes, alone.episodes)
        assert np.array_equal(res.final_arm, alone.final_arm)
        assert np.array_equal(res.hist, alone.hist)


def test_integrators_converge_at_their_order():
    """Over 2 s from rest: RK4 at dt = 0.01 already sits on the converged trajectory; Euler's
    error falls tenfold per tenfold smaller step (first order)."""
    objects = dict(seed=2, target_motion='fixed', target_positions=[0.5, 0.5, -1.0, 0.3, 0.2, -1.2])

    def final(integrator, dt):
        res = run(preset('ED', integrator=integrator, dt=dt, **objects), int(round(2.0 / dt)))
        return np.concatenate([res.final_arm, res.final_state[:1]])

    ref = final('rk4', 0.0005)
    assert np.max(np.abs(final('rk4', 0.01) - ref)) < 1e-5
    err = [np.max(np.abs(final('euler', dt) - ref)) for dt in (1e-3, 1e-4)]
    assert 7.0 < err[0] / err[1] < 13.0


def test_following_tracker_episodes_targets_and_p_new():
    """The episode rule of core/following.py: maximal following runs, target = most often
    nearest (ties to the lower index), P_new over consecutive episodes; a series at once
    gives what the steps one by one give."""
    following = np.array([0, 1, 1, 0, 1, 1, 1, 0, 1, 1], bool)
    nearest = np.array([2, 1, 1, 0, 0, 1, 1, 2, 2, 0])
    one = FollowingTracker(3)
    changes = [one.update(f, k) for f, k in zip(following, nearest)]
    assert changes == [0, 1, 0, -1, 1, 0, 0, -1, 1, 0]
    assert one.following and one.current_target == 0       # tie 2 vs 0: the lower index
    one.finish()
    assert one.episodes.tolist() == [[1, 3, 1], [4, 7, 1], [8, 10, 0]]
    assert one.p_close == pytest.approx(0.7) and one.p_new == pytest.approx(0.5)
    rng = np.random.default_rng(5)
    f, k = rng.random(5000) < 0.6, rng.integers(0, 4, 5000)
    a, b = FollowingTracker(4), FollowingTracker(4)
    for x, y in zip(f, k):
        a.update(x, y)
    b.update_series(f, k)
    a.finish()
    b.finish()
    assert np.array_equal(a.episodes, b.episodes) and np.array_equal(a.stats, b.stats)
    with pytest.raises(ValueError, match='following'):
        b.update_series(f, k[:-1])
