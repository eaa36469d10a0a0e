"""The suite on real robots' chains (a UR5: 6 joints, a Panda: 7): ``arm_selforg up --config
config/<robot>.yaml`` in lockstep, recorded. The bag alone gives the URDF's joint names in its
order, positions inside the URDF's limits, speeds under its velocity limits, the hand and the
objects in 3D, and the engine's trajectory bit for bit."""
import math
import os
import subprocess
import sys
import time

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
    assert f'controller: {STEPS} steps, ' in res.stderr and 'started in a limit zone' in \
        res.stderr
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
    # lockstep: stamps k * dt and the engine's joint positions bit for bit (its block loop,
    # as test_arms runs these robots; a single arm would take the per-arm loop, whose bits are
    # the block loop's, test_arms, and whose compile for the Panda took 66 s of this file's 70)
    ref = engine_run(params, STEPS, kernel='fast', trace_every=1, trace_rows=STEPS)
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
    # stamped in the arm's base frame, the root of its TF tree (UR5: world, Panda: panda_link0)
    assert {m.header.frame_id for m in targets} == {arm.base} == {
        {'ur5': 'world', 'panda': 'panda_link0'}[robot]}
    for k in (0, STEPS // 2, STEPS - 1):
        for i, p in enumerate(by_step[k].poses):
            assert (p.position.x, p.position.y, p.position.z) == tuple(
                ref.trace[k, col[f'{c}_{i}']] for c in 'xyz')
            assert math.hypot(p.position.x - params.disc_x,
                              p.position.y - params.disc_y) <= params.r_area
    # and the bag analyses as the engine does, and draws the chain where the hand was
    summary = analyze(BagReader(bag), keep_series=False)
    assert summary['steps'] == STEPS and summary['p_close'] == ref.p_close
    import argparse
    from arm_selforg.commands.animate import movie_from_bag
    movie = movie_from_bag(argparse.Namespace(bag=bag, start=0.0, duration=10.0, speed=1.0,
                                              fps=10))
    assert not movie.planar and movie.points.shape[1:] == (arm.n + 2, 3)
    k = round(movie.t[5] / params.dt)            # the frame's joint_states step (+- 1: time
    assert any(np.allclose(movie.points[5, -1], rows[j].hand, rtol=0, atol=1e-12)   # grid)
               for j in (k - 1, k, k + 1))


def test_the_seam_on_a_ur5_takes_joints_by_name_and_commands_in_the_drivers_order(
        ros_env, tmp_path):
    """External mode on the UR5 preset with mock_arm_driver whose command order is the
    chain's reversed: the loop closes (the hand starts following an object: with the
    velocities on the wrong joints it would not settle), every command reaches the driver whole,
    positions stay inside the limits; then, with the driver gone, joint_states with a gripper
    joint and the arm's in another order are taken, and one without a joint of the arm is
    refused with one line and zero velocity, the controller running on."""
    import json
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Float64MultiArray, String
    from arm_selforg.core.config import command_line
    from arm_selforg.graph.topics import TOPIC_EPISODES
    from arm_selforg.nodes.qos import qos_latched
    from nodes_helpers import Probe, log_text, start_node, stop, write_yaml
    from common import wait_for
    files = [os.path.join(CONFIG, 'ur5.yaml'), os.path.join(CONFIG, 'external.yaml')]
    arm = joints_of(command_line(files[:1]).params)
    order = list(arm.names[::-1])
    extra = write_yaml(tmp_path / 'order.yaml', joints=order)
    probe = Probe(ros_env)
    probe.subscribe(JointState, TOPIC_JOINT_STATES)
    probe.subscribe(Float64MultiArray, 'forward_velocity_controller/commands')
    probe.subscribe(String, TOPIC_EPISODES, qos_latched(100))
    driver = start_node('mock_arm_driver', ros_env, tmp_path, config='ur5.yaml',
                        extra_files=[files[1], extra])
    nodes = [start_node(n, ros_env, tmp_path, config='ur5.yaml', extra_files=[files[1], extra])
             for n in ('metrics', 'targets', 'controller')]
    controller = nodes[-1]
    try:
        def following():
            return [json.loads(m.data) for m in probe.messages(TOPIC_EPISODES)
                    if json.loads(m.data)['event'] == 'start']
        assert wait_for(lambda: following() and len(probe.messages(TOPIC_JOINT_STATES)) > 300,
                        timeout=180), [log_text(p)[-1500:] for p in [driver] + nodes]
        cmds = [tuple(c.data) for c in probe.messages('forward_velocity_controller/commands')]
        assert {len(c) for c in cmds} == {6}
        js = probe.messages(TOPIC_JOINT_STATES)
        assert {tuple(m.name) for m in js} == {tuple(order)}
        q = np.array([m.position for m in js])
        assert (q >= np.array(arm.lower)[::-1]).all() and (q <= np.array(arm.upper)[::-1]).all()
        # the driver applies the latest command whole: its velocities are one of those sent
        sent = set(cmds)
        matched = [tuple(m.velocity) in sent for m in js[-200:] if any(m.velocity)]
        assert len(matched) > 50 and sum(matched) / len(matched) > 0.9, sum(matched)
        # no driver: the probe speaks for the arm
        assert stop(driver) == [0]
        pub = probe.node.create_publisher(JointState, TOPIC_JOINT_STATES, 10)
        shuffled = ['gripper_joint'] + list(arm.names[1::2]) + list(arm.names[0::2])
        q0 = dict(zip(arm.names, command_line(files[:1]).params.q0))
        good = JointState(name=shuffled, position=[0.0] + [q0[n] for n in shuffled[1:]])
        n = len(probe.messages('forward_velocity_controller/commands'))
        for _ in range(100):
            good.header.stamp = probe.node.get_clock().now().to_msg()
            pub.publish(good)
            time.sleep(0.01)
        taken = probe.messages('forward_velocity_controller/commands')[n:]
        assert any(any(abs(v) > 1e-6 for v in c.data) for c in taken)     # it stepped on them
        n = len(probe.messages('forward_velocity_controller/commands'))
        bad = JointState(name=list(arm.names[:5]), position=[q0[j] for j in arm.names[:5]])
        for _ in range(100):
            bad.header.stamp = probe.node.get_clock().now().to_msg()
            pub.publish(bad)
            time.sleep(0.01)
        assert wait_for(lambda: 'without joint wrist_3_joint of the arm' in log_text(controller),
                        timeout=30)
        tail = probe.messages('forward_velocity_controller/commands')[n:][-20:]
        assert tail and all(c.data.tolist() == [0.0] * 6 for c in tail)
        assert controller.poll() is None and 'commanding zero velocity' in log_text(controller)
    finally:
        codes = stop(*nodes)
        stop(driver)
        probe.close()
    assert codes == [0, 0, 0], [log_text(p)[-1500:] for p in nodes]


def test_lockstep_through_a_mujoco_ur5_is_the_headless_plant_run(ros_env, tmp_path):
    """The UR5 preset through mujoco_arm_driver (its URDF compiled by MuJoCo, gravity
    compensated) in lockstep: the graph's joint positions equal the headless run_plant's bit
    for bit, inside the URDF's limits."""
    pytest.importorskip('mujoco')
    from arm_selforg.core.config import command_line
    from arm_selforg.graph.parameters import HEADLESS_SETTINGS
    from arm_selforg.plant.loop import run_plant
    from arm_selforg.plant.mujoco_arm import PlantConfig
    from nodes_helpers import mujoco_lockstep
    steps = 300
    got = mujoco_lockstep(ros_env, tmp_path, steps, config='ur5.yaml')
    params = command_line([os.path.join(CONFIG, 'ur5.yaml')]).params
    arm = joints_of(params)
    cfg = PlantConfig.from_settings({k: s.default for k, s in HEADLESS_SETTINGS.items()})
    ref = run_plant(params, cfg, steps, keep_angles=True)['angles']
    assert {got[k][0] for k in range(steps)} == {arm.names}
    q = np.array([got[k][1] for k in range(steps)])
    assert q.tolist() == ref.tolist()
    assert (q >= np.array(arm.lower)).all() and (q <= np.array(arm.upper)).all()
    assert np.abs(q[-1] - q[0]).max() > 0.01            # it moved
