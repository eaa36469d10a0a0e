"""The metrics' following criterion (core/following.py, equations.criterion_holds): eq9 is
the paper's Eq. (9) bit for bit; hysteresis and gap do what docs/CHOICES.md says, give the
same bits in both kernel loops and in the metrics' monitor, and are parameters of simulate,
analyze and the metrics node with one-line errors."""
import math

import numpy as np
import pytest

from arm_selforg.cli import main
from arm_selforg.core import equations as eq
from arm_selforg.core import following as fl
from arm_selforg.core.config import preset
from arm_selforg.core.engine import Ensemble, run as engine_run
from arm_selforg.core.following import FollowingTracker, criterion_of
from arm_selforg.core.params import ParameterError
from arm_selforg.graph.monitor import FollowingMonitor

from common import internals_stream


def old_rule(following, nearest, n):
    """The tracker before the criterion existed: maximal runs of following steps, target the
    most often nearest (ties low), written out in Python."""
    eps, start = [], None
    for k, f in enumerate(list(following) + [False]):
        if f and start is None:
            start = k
        elif not f and start is not None:
            c = np.bincount(nearest[start:k], minlength=n)
            eps.append([start, k, int(np.argmax(c))])
            start = None
    return eps


def test_gap_merging_on_a_series():
    """G = 3: a gap of 2 steps is merged (and counted as following), one of 3 ends the
    episode at its first step, 3 steps late; an open gap at the end is not merged."""
    following = np.array([1, 1, 0, 0, 1, 1, 0, 0, 0, 1, 1, 0], bool)
    nearest = np.array([0, 0, 2, 2, 1, 1, 1, 1, 1, 2, 2, 2])
    tr = FollowingTracker(3, G=3)
    changes = [tr.update(f, k) for f, k in zip(following, nearest)]
    assert changes == [1, 0, 0, 0, 0, 0, 0, 0, -1, 1, 0, 0]
    assert tr.following                              # in a gap of 1 < G: still following
    tr.finish()
    assert tr.episodes.tolist() == [[0, 6, 0], [9, 11, 2]]   # tie 0/1 in the first: low
    assert tr.stats[fl.N_CLOSE] == 2 + 2 + 2 + 2 and tr.p_close == pytest.approx(8 / 12)
    assert tr.p_new == 1.0


@pytest.mark.parametrize('G', [0, 1])
def test_no_merging_is_the_old_rule(G):
    rng = np.random.default_rng(4)
    f, k = rng.random(4000) < 0.55, rng.integers(0, 3, 4000)
    tr = FollowingTracker(3, G=G)
    tr.update_series(f, k)
    tr.finish()
    assert tr.episodes.tolist() == old_rule(f, k, 3)
    assert tr.stats[fl.N_CLOSE] == f.sum()


def test_hysteresis_widens_the_thresholds_only_while_it_holds():
    E_t, v = 0.85, 0.1
    assert eq.criterion_holds(0.9, -1.0, 0.05, E_t, v, 0.5, True)       # inside the band
    assert not eq.criterion_holds(0.9, -1.0, 0.05, E_t, v, 0.5, False)  # entering: Eq. (9)
    assert not eq.criterion_holds(0.9, 0.1, 0.05, E_t, v, 0.5, True)    # f < 0 unchanged
    assert not eq.criterion_holds(0.86, -1.0, 0.05, E_t, v, 0.0, True)  # band 0: Eq. (9)
    tr = FollowingTracker(2, band=0.5)
    seq = [(0.9, 0.05), (0.8, 0.05), (0.9, 0.14), (1.3, 0.05), (0.9, 0.05)]
    held = [tr.observe(U, -1.0, va, 0, E_t, v)[1] for U, va in seq]
    assert held == [False, True, True, False, False]


CRITERIA = [dict(criterion='hysteresis'), dict(criterion='gap'),
            dict(criterion='gap', tau_gap=0.3), dict(criterion='hysteresis', criterion_band=2.0)]


@pytest.mark.parametrize('integrator', ['euler', 'rk4'])
def test_both_loops_give_the_same_bits_with_every_criterion(integrator):
    """Arms of every criterion side by side in one ensemble: the two loops bit for bit, each
    arm as alone; the trajectories do not depend on the criterion (it is a metric)."""
    plist = [preset('ED', seed=s, integrator=integrator, **c) for s in (1, 2) for c in
             [{}] + CRITERIA]
    out = []
    for kernel in ('reference', 'fast'):
        ens = Ensemble(plist, kernel=kernel)
        ens.advance(20_000)
        out.append(ens)
    ref, fast = out
    for name in ('arm', 'stats', 'counts', 'episodes'):
        assert np.array_equal(getattr(ref, name), getattr(fast, name)), name
    for j, prm in enumerate(plist):
        alone = engine_run(prm, 20_000)
        assert np.array_equal(alone.final_arm, ref.arm[j])
        assert np.array_equal(ref.arm[j], ref.arm[0 if prm.seed == 1 else 5])
    eps = ref.stats[:, fl.N_EPISODES]
    assert eps[0] > eps[2] > 0 and eps[0] > eps[1] > 0   # gap and hysteresis: fewer episodes
    assert ref.stats[2, fl.N_CLOSE] >= ref.stats[0, fl.N_CLOSE]   # merged gaps count


@pytest.mark.parametrize('changes', [{}] + CRITERIA)
def test_the_monitor_gives_the_engine_numbers_with_every_criterion(changes):
    """The metrics node's monitor on the controller's rows (no ROS) equals the engine."""
    params = preset('ED', **changes)
    steps = 6000
    mon = FollowingMonitor(criterion=criterion_of(params))
    for d, lab in internals_stream(params, steps):
        mon.update(d, lab)
    mon.finish()
    ref = engine_run(params, steps)
    s = mon.summary()
    assert s['episodes'] == ref.n_episodes > 1
    assert s['p_close'] == ref.p_close and s['following_steps'] == ref.stats[fl.N_CLOSE]
    assert s['p_new'] == ref.p_new or (math.isnan(s['p_new']) and math.isnan(ref.p_new))
    assert np.array_equal(mon.episodes, ref.episodes)


def test_criterion_parameters_and_their_errors():
    assert criterion_of(preset('ED')) == (0.0, 0)
    assert criterion_of(preset('ED', criterion='gap')) == (0.0, 100)          # 1 s / 0.01 s
    assert criterion_of(preset('ED', criterion='gap', dt=0.001)) == (0.0, 1000)
    assert criterion_of(preset('ED', criterion='hysteresis')) == (0.5, 0)
    switched = preset('ED', criterion='gap').replace(criterion='hysteresis')
    assert criterion_of(switched) == (0.5, 0)          # derived values follow the name
    for bad, match in (({'criterion': 'eq10'}, "'criterion' = 'eq10': allowed one of eq9"),
                       ({'tau_gap': 1.0}, "'tau_gap' = 1.0 needs 'criterion' = 'gap'"),
                       ({'criterion': 'gap', 'tau_gap': 0.0}, "'tau_gap' = 0.0 with"),
                       ({'criterion': 'gap', 'tau_gap': -1.0}, "'tau_gap' = -1.0 is out"),
                       ({'criterion_band': 0.5}, "'criterion_band' = 0.5 needs")):
        with pytest.raises(ParameterError, match=match):
            preset('ED', **bad)


def test_simulate_takes_the_criterion_and_rejects_bad_names(tmp_path, capsys):
    import json
    out = tmp_path / 's.json'
    assert main(['simulate', '--steps', '20000', '--set', 'criterion=gap', '--json',
                 str(out)]) == 0
    doc = json.loads(out.read_text())
    ref = engine_run(preset('ED', criterion='gap'), 20_000)
    assert doc['params']['tau_gap'] == 1.0 and doc['episodes'] == ref.n_episodes
    capsys.readouterr()
    assert main(['simulate', '--steps', '100', '--set', 'criterion=nonsense']) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "parameter 'criterion'" in err[0] and 'eq9' in err[0]


def test_analyze_recomputes_with_a_criterion(tmp_path, capsys):
    """analyze: the stored parameters' criterion by default, --set another; errors in one
    line, exit 2."""
    from arm_selforg.analysis import analyze
    from arm_selforg.bag.reader import BagReader
    from arm_selforg.core.config import as_parameter_file
    from bag_helpers import write_internals_bag
    params = preset('ED', criterion='gap')
    stream = internals_stream(params, 4000)
    bag = tmp_path / 'run'
    write_internals_bag(str(bag), [d for d, _ in stream], label=stream[0][1],
                        custom_data={'arm_selforg.params': as_parameter_file(params.public())})
    ref = {c: engine_run(params if c == 'gap' else preset('ED'), 4000) for c in ('gap', 'eq9')}
    stored = analyze(BagReader(str(bag)), keep_series=False)
    assert stored['criterion']['criterion'] == 'gap' and stored['gap_steps'] == 100
    assert stored['episodes'] == ref['gap'].n_episodes and \
        stored['p_close'] == ref['gap'].p_close
    plain = analyze(BagReader(str(bag)), keep_series=False, sets=['criterion=eq9'])
    assert plain['episodes'] == ref['eq9'].n_episodes > stored['episodes']
    capsys.readouterr()
    assert main(['analyze', str(bag), '--set', 'criterion=eq9']) == 0
    assert 'criterion eq9' in capsys.readouterr().out
    for item, what in (('criterion=foo', "parameter 'criterion'"),
                       ('U_m=3.0', '--set U_m: analyze takes only'),
                       ('tau_gap=-2.0', "parameter 'tau_gap'")):
        assert main(['analyze', str(bag), '--set', item]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and what in err[0], err
