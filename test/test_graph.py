"""The graph's ROS-free contract: the internals row (one writer, one reader), the Eq. (9)
monitor that metrics and analyze run, real-time pacing, input checks, and the parameter
descriptors every node builds from the Spec tables."""
import math
import re

import numpy as np
import pytest

from arm_selforg.core.config import preset
from arm_selforg.core.engine import run as engine_run
from arm_selforg.core.params import COMMON
from arm_selforg.core.stability import limit_of
from arm_selforg.core.variants import all_parameters
from arm_selforg.graph import internals
from arm_selforg.graph.inputs import InputError, joint_positions, target_positions
from arm_selforg.graph.monitor import FollowingMonitor, format_summary
from arm_selforg.graph.pacing import MAX_AHEAD, LatestTargets, LockstepArm, LockstepQueue, \
    RealtimePacer
from arm_selforg.graph.parameters import SETTINGS, check_suite, model_names

from common import internals_stream


def test_the_row_reads_back_what_was_written():
    params = preset('TP')
    data, label = internals_stream(params, 3)[2]
    assert label.split(',') == ['t', 'step', 'U', 'f', 'v_arm', 'E_t', 'v_tar_max', 'nearest',
                                'f_limit', 'hand_x', 'hand_y', 'hand_z', 'f_TP', 'U_T', 'R_0',
                                'R_1', 'R_2']
    row = internals.Decoder().decode(data, label)
    assert row.step == 2 and row.t == pytest.approx(0.02)
    assert row.hand[2] == 0.0 and math.hypot(*row.hand[:2]) <= params.L
    assert (row.E_t, row.v_tar_max) == (params.E_t, params.v_tar_max)
    assert row.f_limit == limit_of(params) == -2 * params.s_v / (params.kappa_v * params.dt)
    assert len(row.state) == 2 and len(row.distances) == 3


def test_rows_recorded_before_the_hand_and_f_limit_keep_their_fields():
    """A row of an older bag (no hand; no f_limit either) decodes with NaN for what it lacks,
    the rest at its place."""
    params = preset('TP')
    data, label = internals_stream(params, 3)[2]
    new = internals.Decoder().decode(data, label)
    names = label.split(',')
    for cut in (9, 8):
        old = names[:cut] + names[12:]
        row = internals.Decoder().decode(list(data[:cut]) + list(data[12:]), ','.join(old))
        assert row.state == new.state and row.distances == new.distances
        assert all(math.isnan(h) for h in row.hand)
        assert math.isnan(row.f_limit) == (cut == 8)


def test_monitor_gives_the_engine_numbers_exactly():
    params = preset('ED')
    steps = 6000
    mon = FollowingMonitor()
    events = [mon.update(d, lab) for d, lab in internals_stream(params, steps)]
    mon.finish()
    ref = engine_run(params, steps)          # the engine's objects move with their velocity:
    s = mon.summary()                        # Euler does not use it, so the steps are equal
    assert s['steps'] == steps and s['episodes'] == ref.n_episodes > 3
    assert s['p_close'] == ref.p_close and s['p_new'] == ref.p_new
    assert np.array_equal(mon.episodes, ref.episodes)
    assert sum(1 for e in events if e.event == 'start') == s['episodes']
    assert (s['E_t'], s['v_tar_max']) == (params.E_t, params.v_tar_max)
    assert 'P_close' in format_summary(s)


def test_monitor_ignores_repeats_counts_gaps_and_rejects_bad_rows():
    rows = internals_stream(preset('ED'), 50)
    label = rows[0][1]
    mon = FollowingMonitor()
    assert mon.update(*rows[0]) is not None
    assert mon.update(*rows[0]) is None                       # repeated step
    assert mon.update(*rows[5]).step == 5                     # 4 steps missed
    data = rows[6][0]
    assert mon.update(data[:-1], label) is None               # wrong length
    assert mon.update([math.nan] * len(data), label) is None
    assert mon.update(data, label.replace('U,', 'X,')) is None
    bad_nearest = list(data)
    bad_nearest[internals.FIXED.index('nearest')] = 7
    assert mon.update(bad_nearest, label) is None
    assert 'nearest object 7' in mon.last_reject_reason
    assert mon.update(data, label).step == 6
    s = mon.summary()
    assert (s['steps'], s['missed_steps'], s['out_of_order'], s['rejected']) == (3, 4, 1, 4)
    assert math.isnan(s['p_new'])                             # < 2 episodes: undefined


def test_thresholds_come_with_each_row():
    """A live change of E_t on the controller reaches the monitor with the next row."""
    rows = internals_stream(preset('ED'), 400)
    mon = FollowingMonitor()
    follows = []
    for k, (data, label) in enumerate(rows):
        data = list(data)
        if k >= 200:
            data[internals.FIXED.index('E_t')] = -1.0      # nothing is below: no following
        follows.append(mon.update(data, label).following)
    assert not any(follows[200:])
    assert mon.summary()['E_t'] == -1.0


def test_realtime_pacer_takes_the_due_steps_and_resyncs_after_a_stall():
    pacer = RealtimePacer(dt=0.01, real_time_factor=1.0, period=0.01, max_burst=10)
    pacer.reanchor(0, 0)
    assert pacer.due(5_000_000, 0) == 0
    assert pacer.due(30_000_000, 0) == 3           # 30 ms: steps 1, 2, 3 are due
    assert pacer.due(30_000_000, 3) == 0
    assert pacer.due(2_030_000_000, 3) == 1        # a 2 s stall: one step, not 200 at once
    assert pacer.skipped == 199
    assert pacer.due(2_040_000_000, 4) == 1        # then on time again from the new anchor
    assert RealtimePacer(0.01, 2.0, 0.005).due(100_000_000, 0) == 0   # anchors on first call
    # faster than the timer: rtf 200 with a 1 ms timer means 20 steps per tick, not a stall
    fast = RealtimePacer(dt=0.01, real_time_factor=200.0, period=0.001, max_burst=10)
    fast.reanchor(0, 0)
    taken = 0
    for tick in range(1, 101):
        taken += fast.due(tick * 1_000_000, taken)
    assert taken == 2000 and fast.skipped == 0     # 0.1 s of wall time = 20 s simulated


def test_lockstep_queue_hands_out_steps_with_the_object_velocity():
    q = LockstepQueue(dt=0.5)
    assert q.put(0, np.array([1.0]), np.array([0.0]), current=1) == 'late'   # taken already
    # a stray far-future stamp is dropped, not kept for ever (issue 11)
    assert q.put(1 + MAX_AHEAD + 1, np.array([1.0]), np.array([0.0]), current=1) == 'ahead'
    assert not q.buf
    assert q.put(1, np.array([1.0]), np.array([0.0]), current=1) == 'ok'
    q.put(2, np.array([2.0]), np.array([1.0]), current=1)
    assert q.ready(1) and not q.ready(3)
    tx, ty, vx, vy = q.take(1)               # no step before it: the objects at rest
    assert (tx[0], vx[0], vy[0]) == (1.0, 0.0, 0.0)
    tx, ty, vx, vy = q.take(2)               # (positions of step 2 - step 1) / dt
    assert (vx[0], vy[0]) == (2.0, 2.0) and not q.ready(2)
    arm = LockstepArm()
    assert arm.put(10**12, (0.1, 0.2), current=5) == 'ahead' and not arm.buf
    assert arm.put(4, (0.1, 0.2), current=5) == 'late'
    assert arm.put(5, (0.1, 0.2, 0.3), current=5) == 'ok' and arm.take(5) == (0.1, 0.2, 0.3)


def test_latest_targets_estimate_the_object_velocity_from_the_last_two():
    t = LatestTargets(1)
    assert t.get() is None                      # before the first message
    assert t.put(np.array([1.0]), np.array([0.0]), 10**9)
    tx, ty, vx, vy = t.get()                    # one message: the objects at rest
    assert (tx[0], vx[0], vy[0]) == (1.0, 0.0, 0.0)
    t.put(np.array([1.5]), np.array([-1.0]), 10**9 + 500_000_000)
    assert [a[0] for a in t.get()] == [1.5, -1.0, 1.0, -2.0]     # (m - m') / 0.5 s
    assert [a[0] for a in t.get()] == [1.5, -1.0, 1.0, -2.0]     # the same for every step
    assert not t.put(np.array([3.0]), np.array([0.0]), 10**9)    # back in time: reset
    assert [a[0] for a in t.get()] == [3.0, 0.0, 0.0, 0.0]


def test_inputs_are_checked_with_a_reason_naming_the_field():
    with pytest.raises(InputError, match='expected n_targets = 3'):
        target_positions([0.0, 1.0], [0.0, 1.0], 3)
    with pytest.raises(InputError, match='NaN'):
        target_positions([0.0, math.nan, 1.0], [0.0, 1.0, 2.0], 3)
    # by name: any order, a gripper's joint ignored
    assert joint_positions(['elbow_joint', 'gripper', 'shoulder_joint'], [0.5, 9.0, 0.25],
                           ['shoulder_joint', 'elbow_joint']) == [0.25, 0.5]
    with pytest.raises(InputError, match='without joint elbow_joint of the arm'):
        joint_positions(['shoulder_joint'], [0.0], ['shoulder_joint', 'elbow_joint'])
    with pytest.raises(InputError, match='without joints shoulder_joint, elbow_joint'):
        joint_positions(['a'], [0.0], ['shoulder_joint', 'elbow_joint'])
    with pytest.raises(InputError, match='2 names but 1 positions'):
        joint_positions(['shoulder_joint', 'elbow_joint'], [0.0],
                        ['shoulder_joint', 'elbow_joint'])


def test_suite_rules_are_checked_before_start():
    params = preset('ED')
    for driver in ('none', 'mock'):
        with pytest.raises(ValueError, match="'arm_driver' = 'mujoco'"):
            check_suite(params, {'time_mode': 'lockstep', 'arm_interface': 'external',
                                 'arm_driver': driver})
    check_suite(params, {'time_mode': 'lockstep', 'arm_interface': 'external',
                         'arm_driver': 'mujoco'})
    with pytest.raises(ValueError, match="needs 'arm_interface' = 'external'"):
        check_suite(params, {'arm_driver': 'mujoco'})
    with pytest.raises(ValueError, match="'publish_clock' = true"):
        check_suite(params, {'time_mode': 'lockstep', 'publish_clock': False})
    with pytest.raises(ValueError, match="'joints' = .*missing shoulder_joint, elbow_joint; "
                       "not joints of the arm: a, b, c"):
        check_suite(params, {'joints': ['a', 'b', 'c']})
    with pytest.raises(ValueError, match='missing shoulder_joint; given twice: elbow_joint'):
        check_suite(params, {'joints': ['elbow_joint', 'elbow_joint']})
    check_suite(params, {'joints': ['elbow_joint', 'shoulder_joint']})      # command order
    with pytest.raises(ValueError, match='allowed exactly one per joint'):
        check_suite(params, {'initial_positions': [0.0, 0.1, 0.2]})
    check_suite(params, {'time_mode': 'lockstep'})


def test_each_node_declares_only_what_it_uses():
    v = preset('TP').variant_module
    assert set(model_names('targets', v)) == {'seed', 'dt', 'n_targets', 'target_motion',
                                              'v_max', 't_max', 'r_area', 'target_positions'}
    ctrl = set(model_names('controller', v))
    assert {'kappa_v', 'tau_f', 'tau_T', 'U_m', 'v_tar_max', 'r_area'} <= ctrl
    assert {'seed', 'noise_seed', 'sigma_v', 'sigma_x'} <= ctrl     # the noise's (core/noise.py)
    assert not ctrl & {'v_max', 'mu_U_m', 'criterion', 'criterion_band', 'tau_gap'}
    assert model_names('metrics', v) == ('dt', 'criterion', 'criterion_band', 'tau_gap')


def test_every_parameter_has_a_descriptor_with_unit_and_range():
    pytest.importorskip('rclpy')
    from arm_selforg.nodes.parameter_bridge import descriptor
    for table in (COMMON, all_parameters(), *SETTINGS.values()):
        for spec in table.values():
            d = descriptor(spec, read_only=False)
            assert d.name == spec.name and spec.description in d.description
            assert spec.source in d.description and d.additional_constraints
            # every value cites the paper (an equation, table, figure, section) or our choices
            assert re.match(r'(Eqs?\. \(\d+\)|Table \d|Fig\. \d|Parameters|section "|'
                            r'docs/CHOICES\.md)', spec.source), (spec.name, spec.source)
            if spec.unit:
                assert f'[{spec.unit}]' in d.description
            if spec.kind == 'float':
                r = d.floating_point_range[0]
                assert r.to_value >= r.from_value
                if spec.lo_open:       # an exclusive bound, as ROS's inclusive range
                    assert r.from_value > spec.lo and r.from_value == math.nextafter(
                        spec.lo, math.inf)
            if spec.kind == 'int':
                assert d.integer_range[0].from_value == spec.lo
