"""One stray message costs at most itself; a real restart costs one message (graph/sequence.py
and its users: the metrics monitor)."""
import pytest

from arm_selforg.core.config import preset
from arm_selforg.graph import internals
from arm_selforg.graph.monitor import FollowingMonitor
from arm_selforg.graph.sequence import HELD, OK, SEGMENT, SequenceGuard


def test_a_stray_jump_is_dropped_and_the_stream_goes_on():
    g = SequenceGuard(100)
    assert [g.check(v) for v in (0, 1, 2)] == [OK] * 3
    assert g.check(10**12) == HELD                 # forward stray
    assert g.check(3) == OK and g.strays == 1 and g.last_stray == 10**12
    assert g.check(-10**9) == HELD                 # backward stray
    assert g.check(4) == OK and g.strays == 2 and g.segments == 0
    assert g.check(3) == OK                        # a small repeat: the caller's rules decide


def test_a_confirmed_jump_is_a_new_segment():
    g = SequenceGuard(100, max_back=0)
    for v in range(50, 60):
        g.check(v)
    assert g.check(0) == HELD                      # a restart: back to 0 ...
    assert g.check(1) == SEGMENT and g.last == 1   # ... confirmed by the next value
    assert g.check(2) == OK and g.segments == 1 and g.strays == 0
    assert g.check(10**6) == HELD and g.check(10**6 + 1) == SEGMENT   # a forward gap, real
    assert g.check(10**6 + 1) == OK               # a repeat is the caller's to judge
    assert g.check(10**6 - 5) == HELD and g.check(10**6 + 2) == OK    # one step back: a stray
    assert g.strays == 1 and g.segments == 2


def rows(params, steps, start=0):
    lab = ','.join(internals.labels(('f0',), params.n_targets))
    out = []
    for k in range(start, start + steps):
        following = (k // 50) % 2 == 0
        out.append((internals.encode(k * params.dt, k, 0.1 if following else 5.0, -1.0,
                                     0.0, params.E_t, params.v_tar_max, k // 100 % 3, (-1.0,),
                                     (0.1, 1.0, 1.0), f_limit=-70.0,
                                     hand=(0.0, 0.0, 0.0)), lab))
    return out


def test_the_monitor_survives_a_stray_step_and_counts_a_restart_as_a_segment():
    p = preset('ED')
    mon = FollowingMonitor()
    stream = rows(p, 300)
    bad = list(stream[150][0])
    bad[internals.FIXED.index('step')] = 150 + 10**12
    for data, lab in stream[:150] + [(bad, stream[150][1])] + stream[150:]:
        mon.update(data, lab)
    s = mon.summary()
    assert s['steps'] == 300 and s['missed_steps'] == 0 and s['stray_rows'] == 1
    ref = FollowingMonitor()
    for data, lab in stream:
        ref.update(data, lab)
    assert (s['p_close'], s['episodes']) == (ref.summary()['p_close'], ref.summary()['episodes'])
    # the controller restarts: steps begin again at 0
    for data, lab in rows(p, 200):
        mon.update(data, lab)
    s = mon.summary()
    assert s['segments'] == 2 and s['steps'] == 300 + 199       # the first row of it held
    assert s['missed_steps'] == 0 and s['rejected'] == 0
    assert s['last_step'] == 199


@pytest.mark.parametrize('jump', [10**6, -10**6])
def test_the_monitor_ignores_one_far_row_either_way(jump):
    p = preset('ED')
    mon = FollowingMonitor()
    stream = rows(p, 100, start=10**7)
    bad = list(stream[50][0])
    bad[internals.FIXED.index('step')] += jump
    for data, lab in stream[:50] + [(bad, stream[50][1])] + stream[50:]:
        mon.update(data, lab)
    s = mon.summary()
    assert s['steps'] == 100 and s['segments'] == 1 and s['missed_steps'] == 0
    # ahead: a stray; behind: out of order (a step back is never taken)
    assert (s['stray_rows'], s['out_of_order']) == ((1, 0) if jump > 0 else (0, 1))
