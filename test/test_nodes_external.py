"""The seam for a real arm: controller (arm_interface external) + mock_arm_driver + targets +
metrics close the loop through joint_states and forward_velocity_controller/commands, and
following episodes happen; when the driver goes away the controller commands zero velocity."""
import json
import re

import pytest

from arm_selforg.graph.topics import JOINT_NAMES, TOPIC_COMMANDS, TOPIC_EPISODES, TOPIC_JOINT_STATES

from common import wait_for
from nodes_helpers import CONFIG, Probe, log_text, mujoco_lockstep, start_node, stop, write_yaml

pytestmark = pytest.mark.ros


def test_external_driver_loop_has_episodes_then_stale_gives_zero_velocity(ros_env, tmp_path):
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Float64MultiArray, String
    from arm_selforg.nodes.qos import qos_latched
    overlay = f'{CONFIG}/external.yaml'
    probe = Probe(ros_env)
    probe.subscribe(JointState, TOPIC_JOINT_STATES)
    probe.subscribe(Float64MultiArray, TOPIC_COMMANDS)
    probe.subscribe(String, TOPIC_EPISODES, qos_latched(100))
    driver = start_node('mock_arm_driver', ros_env, tmp_path, extra_files=[overlay])
    others = [start_node(n, ros_env, tmp_path, extra_files=[overlay])
              for n in ('metrics', 'targets', 'controller')]
    controller = others[-1]
    try:
        def events():
            return [json.loads(m.data) for m in probe.messages(TOPIC_EPISODES)]
        ok = wait_for(lambda: any(e['event'] == 'end' for e in events())
                      and len(probe.messages(TOPIC_COMMANDS)) > 100, timeout=120)
        assert ok, [log_text(p)[-1500:] for p in [driver] + others]
        ev = events()
        assert ev[0]['event'] == 'start' and 0 <= ev[0]['target'] < 3
        end = next(e for e in ev if e['event'] == 'end')
        assert end['end'] > end['start'] and end['duration'] > 0
        # the loop really ran through the driver: its joint_states moved with the commands
        js = probe.messages(TOPIC_JOINT_STATES)
        assert list(js[-1].name) == list(JOINT_NAMES)
        moved = abs(js[-1].position[0] - js[0].position[0]) + \
            abs(js[-1].position[1] - js[0].position[1])
        assert moved > 0.05
        cmds = probe.messages(TOPIC_COMMANDS)
        assert len(cmds) > 100 and any(abs(v) > 1e-3 for c in cmds for v in c.data)
        # the driver goes away: joint_states go stale, the controller commands zero
        assert stop(driver) == [0]
        n = len(probe.messages(TOPIC_COMMANDS))
        assert wait_for(lambda: len(probe.messages(TOPIC_COMMANDS)) >= n + 50, timeout=30)
        tail = probe.messages(TOPIC_COMMANDS)[-20:]
        assert all(list(c.data) == [0.0, 0.0] for c in tail)
        assert controller.poll() is None
        assert 'stale' in log_text(controller)
    finally:
        codes = stop(*others)
        stop(driver)
        probe.close()
    assert codes == [0, 0, 0], [log_text(p)[-1500:] for p in others]


def test_joint_states_faster_than_1_over_dt_each_get_a_command_at_real_time_steps(
        ros_env, tmp_path):
    """A driver reading at twice 1 / dt (here the probe: joint_states every 5 ms, dt 10 ms):
    the model still takes one step per dt of real time, and every joint_states gets a
    command, the one already sent when the model is a whole step ahead (held), as a
    ros2_control controller writes one after each read. Before, those went unanswered
    (bench_external.py counted 17 of 3,995 at 500 Hz)."""
    import time
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Float64MultiArray
    from arm_selforg.nodes.qos import qos_stream
    overlay = f'{CONFIG}/external.yaml'
    probe = Probe(ros_env)
    probe.subscribe(Float64MultiArray, TOPIC_COMMANDS)
    pub = probe.node.create_publisher(JointState, TOPIC_JOINT_STATES, qos_stream(10))
    nodes = [start_node(n, ros_env, tmp_path, extra_files=[overlay])
             for n in ('targets', 'controller')]
    msg = JointState(name=list(JOINT_NAMES), position=[0.5, 1.0], velocity=[0.0, 0.0])

    def send(count: int, period: float = 0.005) -> None:
        t = time.monotonic()
        for _ in range(count):
            msg.header.stamp = probe.node.get_clock().now().to_msg()
            pub.publish(msg)
            t += period
            time.sleep(max(0.0, t - time.monotonic()))
    try:
        def stepping():         # a non-zero command: the model steps (targets came)
            send(10)
            return any(abs(v) > 1e-9 for c in probe.messages(TOPIC_COMMANDS) for v in c.data)
        assert wait_for(stepping, timeout=60), [log_text(p)[-1500:] for p in nodes]
        time.sleep(0.05)            # the last answers in (stale only after 0.2 s)
        before = len(probe.messages(TOPIC_COMMANDS))
        send(400)                                       # 2 s at 200 Hz
        # 400 answers, none of them the zero velocity of stale joint_states (which would
        # follow 0.2 s after the last message, whatever came before)
        assert wait_for(lambda: len(probe.messages(TOPIC_COMMANDS)) >= before + 400,
                        timeout=10), f'{len(probe.messages(TOPIC_COMMANDS)) - before} answers'
        answers = probe.messages(TOPIC_COMMANDS)[before:before + 400]
    finally:
        codes = stop(nodes[1], nodes[0])
        probe.close()
    assert codes == [0, 0], [log_text(p)[-1500:] for p in nodes]
    zero = [i for i, c in enumerate(answers) if not any(abs(v) > 1e-9 for v in c.data)]
    assert not zero, f'answers {zero} are zero velocity: those joint_states went unanswered'
    line = next(ln for ln in log_text(nodes[1]).splitlines() if ln.startswith('controller: '))
    steps, held = (int(x) for x in re.search(
        r'controller: (\d+) steps.* (\d+) joint_states answered with the held', line).groups())
    assert 150 <= held and steps + held >= 400, line     # about half of them held
    assert steps <= held + 60, line                     # one step per dt, not per message


def test_the_driver_starts_where_the_resolved_model_starts(ros_env, tmp_path):
    """initial_positions unset: the driver's first joint_states are the model's alpha0, beta0
    as resolved for this run (here given in a file), not config/model.yaml's."""
    import math
    from sensor_msgs.msg import JointState
    overlay = write_yaml(tmp_path / 'start.yaml', alpha0=1.0, beta0=2.0)
    probe = Probe(ros_env)
    probe.subscribe(JointState, TOPIC_JOINT_STATES)
    driver = start_node('mock_arm_driver', ros_env, tmp_path,
                        extra_files=[f'{CONFIG}/external.yaml', overlay])
    try:
        assert wait_for(lambda: len(probe.messages(TOPIC_JOINT_STATES)) > 0, timeout=60), \
            log_text(driver)[-1500:]
        first = probe.messages(TOPIC_JOINT_STATES)[0]
        assert list(first.position) == [1.0, math.pi - 2.0]
    finally:
        assert stop(driver) == [0]
        probe.close()


def test_the_suite_runs_through_the_mujoco_arm_and_the_driver_stops_safely(ros_env, tmp_path):
    """config/mujoco.yaml: the controller drives mujoco_arm_driver; joint_states carry
    position, velocity and effort; episodes happen; a malformed command is ignored; without
    commands the physical arm comes to rest (zero velocity held)."""
    pytest.importorskip('mujoco')
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Float64MultiArray, String
    from arm_selforg.nodes.qos import qos_latched, qos_stream
    overlay = f'{CONFIG}/mujoco.yaml'
    probe = Probe(ros_env)
    probe.subscribe(JointState, TOPIC_JOINT_STATES)
    probe.subscribe(String, TOPIC_EPISODES, qos_latched(100))
    driver = start_node('mujoco_arm_driver', ros_env, tmp_path, extra_files=[overlay])
    others = [start_node(n, ros_env, tmp_path, extra_files=[overlay])
              for n in ('metrics', 'targets', 'controller')]
    bad = probe.node.create_publisher(Float64MultiArray, TOPIC_COMMANDS, qos_stream(10))
    try:
        ok = wait_for(lambda: any(json.loads(m.data)['event'] == 'end'
                                  for m in probe.messages(TOPIC_EPISODES)), timeout=120)
        assert ok, [log_text(p)[-1500:] for p in [driver] + others]
        js = probe.messages(TOPIC_JOINT_STATES)[-1]
        assert list(js.name) == list(JOINT_NAMES) and len(js.effort) == 2
        assert any(abs(e) > 0 for m in probe.messages(TOPIC_JOINT_STATES) for e in m.effort)
        bad.publish(Float64MultiArray(data=[1.0, 2.0, 3.0]))
        assert wait_for(lambda: 'values ignored' in log_text(driver), timeout=30)
        assert stop(*others) == [0, 0, 0]
        n = len(probe.messages(TOPIC_JOINT_STATES))
        assert wait_for(lambda: len(probe.messages(TOPIC_JOINT_STATES)) > n + 100, timeout=30)
        last = probe.messages(TOPIC_JOINT_STATES)[-1]
        assert max(abs(v) for v in last.velocity) < 0.05, list(last.velocity)
        assert driver.poll() is None
    finally:
        stop(*others)
        codes = stop(driver)
        probe.close()
    assert codes == [0], log_text(driver)[-1500:]


def test_lockstep_through_the_mujoco_arm_is_the_headless_plant_run(ros_env, tmp_path):
    """time_mode lockstep with the MuJoCo driver: the graph steps on the driver's joint_states
    stamped k * dt, and its joint angles equal the headless run_plant's bit for bit."""
    pytest.importorskip('mujoco')
    import math
    from arm_selforg.core.config import preset
    from arm_selforg.graph.parameters import HEADLESS_SETTINGS
    from arm_selforg.plant.loop import run_plant
    from arm_selforg.plant.mujoco_arm import PlantConfig
    steps = 400
    got = mujoco_lockstep(ros_env, tmp_path, steps)
    cfg = PlantConfig.from_settings({k: s.default for k, s in HEADLESS_SETTINGS.items()})
    ref = run_plant(preset('ED'), cfg, steps, keep_angles=True)['angles']
    assert [got[k][1][0] for k in range(steps)] == list(ref[:, 0])
    assert [math.pi - got[k][1][1] for k in range(steps)] == list(ref[:, 1])
