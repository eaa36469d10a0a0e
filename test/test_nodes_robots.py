"""The suite on real robots' chains (a UR5: 6 joints, a Panda: 7): ``arm_selforg up --config
config/<robot>.yaml`` in lockstep, recorded. The bag alone gives the URDF's joint names in its
order, positions inside the URDF's limits, speeds under its velocity limits, the hand and the
objects in 3D, and the engine's trajectory bit for bit."""
import math
import os
import subprocess
import sys

import numpy as np
import pytest

from arm_selforg.analysis import analyze, stored_configuration
from arm_selforg.bag.reader import BagReader
from arm_selforg.core.engine import run as engine_run
from arm_selforg.graph.internals import Decoder
from arm_selforg.graph.joints import joints_of
from arm_selforg.graph.topics import TOPIC_HAND, TOPIC_INTERNALS, TOPIC_JOINT_STATES, TOPIC_TARGETS
from arm_selforg.nodes.bag_ros import deserialize

from nodes_helpers import CONFIG

pytestmark = pytest.mark.ros

STEPS = 1500


def read(bag: str, topic: str, msg_type: str) -> list:
    reader = BagReader(bag)
    return [deserialize(m.data, msg_type) for m in reader.messages(topics={'/' + topic})]


@pytest.mark.parametrize('robot', ['ur5', 'panda'])
def test_a_robot_runs_through_the_graph_inside_its_limits(ros_env, tmp_path, robot):
    bag = str(tmp_path / 'bag')
    res = subprocess.run(
        [sys.executable, '-m', 'arm_selforg', 'up', '--config',
         os.path.join(CONFIG, f'{robot}.yaml'),
         '--set', 'time_mode=lockstep', '--set', f'max_steps={STEPS}',
         '--set', 'wait_for_subscribers=2', '--record', bag, '--duration', '300'],
        env=ros_env, capture_output=True, text=True, timeout=600)
    assert res.returncode == 0, res.stderr[-3000:]
    assert f'max_steps {STEPS} reached metrics' in res.stderr
    # everything below comes from the bag: its stored parameters give the robot
    stored = stored_configuration(BagReader(bag).custom_data()['arm_selforg.params'])
    params = stored.params
    assert params.arm == 'chain' and params.robot_description == robot
    arm = joints_of(params)
    assert arm.n == {'ur5': 6, 'panda': 7}[robot]

    js = read(bag, TOPIC_JOINT_STATES, 'sensor_msgs/msg/JointState')
    assert len(js) == STEPS
    assert {tuple(m.name) for m in js} == {arm.names}
    q = np.array([m.position for m in js])
    v = np.array([m.velocity for m in js])
    assert (q >= np.array(arm.lower)).all() and (q <= np.array(arm.upper)).all()
    assert (np.abs(v) <= np.array(arm.velocity)).all()
    assert np.abs(v).max() > 0.1                    # the arm moved
    # lockstep: stamps k * dt and the engine's joint positions bit for bit
    ref = engine_run(params, STEPS, trace_every=1, trace_rows=STEPS)
    col = ref.columns
    steps = [round((m.header.stamp.sec + m.header.stamp.nanosec * 1e-9) / params.dt) for m in js]
    assert steps == list(range(STEPS))
    for i, name in enumerate(arm.names):
        assert list(q[:, i]) == list(ref.trace[:, col[name]]), name

    # the hand in 3D: internals and the hand topic agree, and it stays above the table
    rows = [Decoder().decode(m.data, m.layout.dim[0].label)
            for m in read(bag, TOPIC_INTERNALS, 'std_msgs/msg/Float64MultiArray')]
    hand = [(m.point.x, m.point.y, m.point.z)
            for m in read(bag, TOPIC_HAND, 'geometry_msgs/msg/PointStamped')]
    assert len(rows) == len(hand) == STEPS
    assert [r.hand for r in rows] == hand
    z = np.array(hand)[:, 2]
    assert z.min() > params.floor_z and np.ptp(z) > 0.01
    # the objects on their disc, in the base frame, where the engine has them
    targets = read(bag, TOPIC_TARGETS, 'geometry_msgs/msg/PoseArray')
    by_step = {round((m.header.stamp.sec + m.header.stamp.nanosec * 1e-9) / params.dt): m
               for m in targets}
    for k in (0, STEPS // 2, STEPS - 1):
        for i, p in enumerate(by_step[k].poses):
            assert (p.position.x, p.position.y, p.position.z) == tuple(
                ref.trace[k, col[f'{c}_{i}']] for c in 'xyz')
            assert math.hypot(p.position.x - params.disc_x,
                              p.position.y - params.disc_y) <= params.r_area
    # and the bag analyses as the engine does
    summary = analyze(BagReader(bag), keep_series=False)
    assert summary['steps'] == STEPS and summary['p_close'] == ref.p_close
