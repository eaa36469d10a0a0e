"""The ROS-free parts the nodes are built from: FollowingMonitor (Eq. (9) from internals
messages, shared with the bag analyser), ArmSim/TargetsSim equal to the engine, and the
parameter descriptors built from the Spec tables."""
import math

import numpy as np
import pytest

from arm_selforg.core.engine import run as engine_run
from arm_selforg.core.params import SPECS
from arm_selforg.core.presets import preset
from arm_selforg.metrics_logic import FollowingMonitor, format_summary
from arm_selforg.nodes.controller import ArmSim
from arm_selforg.nodes.specs import CONTROLLER_SPECS, DRIVER_SPECS, METRICS_SPECS, TARGETS_SPECS
from arm_selforg.nodes.targets import TargetsSim
from arm_selforg.topics import INTERNALS_FIELDS

LABEL = ','.join(list(INTERNALS_FIELDS) + ['R_0', 'R_1', 'R_2'])


def internals_stream(params, steps):
    """(data, label) per step, as the controller builds them, from the core objects."""
    arm, objs = ArmSim(params), TargetsSim(params)
    out = []
    zero = np.zeros(params.n_targets)
    for k in range(steps):
        d0, d1 = arm.diss
        rx, ry = arm.hand()
        u, f, speed, nearest = arm.advance(objs.tx, objs.ty, zero, zero)
        out.append([k * params.dt, k, u, f, speed, d0, d1, nearest,
                    *np.hypot(rx - objs.tx, ry - objs.ty)])
        objs.advance()
    return out


def test_monitor_gives_the_engine_numbers():
    params = preset('ED')
    steps = 6000
    mon = FollowingMonitor(params)
    events = [mon.update(d, LABEL) for d in internals_stream(params, steps)]
    mon.finish()
    ref = engine_run(params, steps)
    s = mon.summary()
    assert s['steps'] == steps and s['episodes'] == ref.n_episodes > 3
    assert abs(s['p_close'] - ref.p_close) <= 2.0 / steps
    starts = sum(1 for e in events if e.event == 'start')
    assert starts == s['episodes']
    assert 'P_close' in format_summary(s)


def test_monitor_ignores_repeats_counts_gaps_and_rejects_bad_messages():
    params = preset('ED')
    rows = internals_stream(params, 50)
    mon = FollowingMonitor(params)
    assert mon.update(rows[0], LABEL) is not None
    assert mon.update(rows[0], LABEL) is None                 # repeated step
    assert mon.update(rows[5], LABEL).step == 5               # 4 steps missed
    assert mon.update(rows[6][:-1], LABEL) is None            # wrong length
    assert mon.update([math.nan] * len(rows[6]), LABEL) is None
    assert mon.update(rows[6], LABEL.replace('U,', 'X,')) is None
    bad_nearest = list(rows[6])
    bad_nearest[INTERNALS_FIELDS.index('nearest')] = 7
    assert mon.update(bad_nearest, LABEL) is None
    # a reordered label is read by name
    names = LABEL.split(',')
    order = [names.index(n) for n in reversed(names)]
    assert mon.update([rows[6][i] for i in order], ','.join(reversed(names))).step == 6
    s = mon.summary()
    assert (s['steps'], s['missed_steps'], s['out_of_order'], s['rejected']) == (3, 4, 1, 4)
    assert math.isnan(s['p_new'])                             # < 2 episodes: undefined


def test_arm_and_targets_stepping_equal_the_engine():
    params = preset('TP', seed=5)
    steps = 2000
    ref = engine_run(params, steps, trace_every=1, trace_rows=steps)
    arm, objs = ArmSim(params), TargetsSim(params)
    zero = np.zeros(3)
    for k in range(steps):
        assert arm.arm[0] == pytest.approx(ref.trace[k, 1], abs=1e-9)
        assert objs.tx[0] == pytest.approx(ref.trace[k, 12], abs=1e-12)
        arm.advance(objs.tx, objs.ty, zero, zero)
        objs.advance()


def test_every_parameter_has_a_descriptor_with_unit_and_range():
    from arm_selforg.nodes.common import descriptor
    for table in (SPECS, CONTROLLER_SPECS, TARGETS_SPECS, METRICS_SPECS, DRIVER_SPECS):
        for spec in table.values():
            d = descriptor(spec, read_only=False)
            assert d.name == spec.name and spec.description in d.description
            if spec.unit:
                assert f'[{spec.unit}]' in d.description
            if spec.kind is float:
                assert d.floating_point_range[0].to_value >= d.floating_point_range[0].from_value
            if spec.kind is int:
                assert d.integer_range[0].from_value == spec.lo
