"""Bad input never makes a node publish NaN or stop: NaN/inf/empty/wrong-count targets,
targets outside the workspace, malformed internals, a JointState of the wrong length or with
unknown names, a /clock that jumps back. Each gives a warning in the node's log."""
import math

import pytest

from arm_selforg.graph.topics import (TOPIC_CLOCK, TOPIC_COMMANDS, TOPIC_HAND,
                                      TOPIC_INTERNALS, TOPIC_JOINT_STATES, TOPIC_P_CLOSE,
                                      TOPIC_TARGETS)

from common import wait_for
from nodes_helpers import Probe, log_text, start_node, stop

pytestmark = pytest.mark.ros


def pose_array(points, stamp_ns=0):
    from geometry_msgs.msg import Pose, PoseArray
    from arm_selforg.nodes.clocks import stamp_ns as to_stamp
    msg = PoseArray()
    msg.header.frame_id = 'base_link'
    msg.header.stamp = to_stamp(stamp_ns)
    for x, y in points:
        p = Pose()
        p.position.x, p.position.y = x, y
        p.orientation.w = 1.0
        msg.poses.append(p)
    return msg


def finite_everywhere(probe):
    for m in probe.messages(TOPIC_JOINT_STATES):
        assert all(math.isfinite(v) for v in list(m.position) + list(m.velocity))
    for m in probe.messages(TOPIC_HAND):
        assert math.isfinite(m.point.x) and math.isfinite(m.point.y)
    for m in probe.messages(TOPIC_INTERNALS):
        assert all(math.isfinite(v) for v in m.data)


def test_bad_targets_and_internals(ros_env, tmp_path):
    from geometry_msgs.msg import PointStamped
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Float64, Float64MultiArray, MultiArrayDimension
    from arm_selforg.nodes.qos import qos_latched, qos_stream
    probe = Probe(ros_env)
    probe.subscribe(JointState, TOPIC_JOINT_STATES)
    probe.subscribe(PointStamped, TOPIC_HAND)
    probe.subscribe(Float64MultiArray, TOPIC_INTERNALS)
    probe.subscribe(Float64, TOPIC_P_CLOSE)
    pub = probe.node.create_publisher(type(pose_array([])), TOPIC_TARGETS, qos_latched(10))
    # metrics listens to the probe only, so that its own subscription sees just the controller
    pub_int = probe.node.create_publisher(Float64MultiArray, 'probe/internals', qos_stream(10))
    controller = start_node('controller', ros_env, tmp_path)
    metrics = start_node('metrics', ros_env, tmp_path,
                         remaps={TOPIC_INTERNALS: 'probe/internals'})
    try:
        assert wait_for(lambda: pub.get_subscription_count() >= 1 and
                        pub_int.get_subscription_count() >= 1, timeout=60)
        nan, inf = float('nan'), float('inf')
        for bad in ([(nan, 0.0), (0.5, 0.5), (1.0, 0.0)], [(inf, 0.0), (0.5, 0.5), (1.0, 0.0)],
                    [], [(0.5, 0.5), (1.0, 0.0)]):
            pub.publish(pose_array(bad))
        # the controller has seen them (its warnings) and took no step on them
        assert wait_for(lambda: 'NaN/inf' in log_text(controller) and
                        'expected n_targets = 3' in log_text(controller), timeout=30)
        assert probe.messages(TOPIC_JOINT_STATES) == []    # no valid targets: no step
        # good positions in another frame or none (issue 11: accepted silently): ignored
        for frame in ('world', ''):
            msg = pose_array([(0.5, 0.5), (-1.0, 0.2), (0.3, -1.2)])
            msg.header.frame_id = frame
            pub.publish(msg)
        assert wait_for(lambda: "targets in frame 'world' (header.frame_id): ignored" in
                        log_text(controller) and "targets in frame ''" in log_text(controller),
                        timeout=30), log_text(controller)[-2000:]
        assert probe.messages(TOPIC_JOINT_STATES) == []
        # far outside the workspace: used (the arm cannot reach them), warned, finite
        pub.publish(pose_array([(1e6, 0.0), (0.0, -1e6), (-1e6, 1e6)]))
        assert wait_for(lambda: len(probe.messages(TOPIC_JOINT_STATES)) >= 50, timeout=30)
        assert wait_for(lambda: 'workspace' in log_text(controller), timeout=10)
        # off the objects' plane (z = 0 here): used as their projection, warned
        off = pose_array([(0.5, 0.5), (-1.0, 0.2), (0.3, -1.2)])
        off.poses[1].position.z = 0.25
        pub.publish(off)
        assert wait_for(lambda: "off the objects' plane z = 0 m" in log_text(controller),
                        timeout=10), log_text(controller)[-2000:]
        pub.publish(pose_array([(0.5, 0.5), (-1.0, 0.2), (0.3, -1.2)]))
        # malformed internals into metrics: wrong length, NaN, a label without U
        good = list(probe.messages(TOPIC_INTERNALS)[-1].data)
        label = probe.messages(TOPIC_INTERNALS)[-1].layout.dim[0].label
        for data, lab in ((good[:-1], label), ([nan] * len(good), label),
                          (good, label.replace('U,', 'X,'))):
            msg = Float64MultiArray(data=data)
            msg.layout.dim = [MultiArrayDimension(label=lab, size=len(data), stride=len(data))]
            pub_int.publish(msg)
        for m in probe.messages(TOPIC_INTERNALS)[-20:]:     # then good ones: counted
            pub_int.publish(m)
        n = len(probe.messages(TOPIC_JOINT_STATES))
        assert wait_for(lambda: len(probe.messages(TOPIC_JOINT_STATES)) >= n + 100,
                        timeout=30)
        assert wait_for(lambda: 'internals message ignored' in log_text(metrics), timeout=10)
        assert wait_for(lambda: len(probe.messages(TOPIC_P_CLOSE)) >= 3, timeout=10)
        assert all(math.isfinite(m.data) for m in probe.messages(TOPIC_P_CLOSE))
        finite_everywhere(probe)
        assert controller.poll() is None and metrics.poll() is None
    finally:
        codes = stop(controller, metrics)
        probe.close()
    assert codes == [0, 0], [log_text(p)[-2000:] for p in (controller, metrics)]
    assert 'rejected messages' in log_text(metrics)    # the summary on shutdown


def test_bad_joint_states_and_clock_jumping_back(ros_env, tmp_path):
    from geometry_msgs.msg import PoseArray
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Float64MultiArray
    from arm_selforg.nodes.clocks import stamp_ns
    from arm_selforg.nodes.qos import qos_latched, qos_stream
    probe = Probe(ros_env)
    probe.subscribe(Float64MultiArray, TOPIC_COMMANDS)
    probe.subscribe(PoseArray, TOPIC_TARGETS, qos_latched(1000))
    pub_js = probe.node.create_publisher(JointState, TOPIC_JOINT_STATES, qos_stream(10))
    pub_clock = probe.node.create_publisher(Clock, TOPIC_CLOCK, qos_stream(10))
    controller = start_node('controller', ros_env, tmp_path,
                            params={'arm_interface': 'external', 'publish_clock': 'false'})
    targets = start_node('targets', ros_env, tmp_path,
                         params={'time_mode': 'lockstep', 'lockstep_window': 5,
                                 'use_sim_time': 'true'})
    try:
        assert wait_for(lambda: pub_js.get_subscription_count() >= 1 and
                        pub_clock.get_subscription_count() >= 2, timeout=60)

        def stamps():
            return [m.header.stamp.sec * 10**9 + m.header.stamp.nanosec
                    for m in probe.messages(TOPIC_TARGETS)]
        # /clock 0, then one stray far ahead (issue 11: it froze the node publishing towards
        # it): ignored with a warning, no burst; then a real step within the window is followed
        pub_clock.publish(Clock(clock=stamp_ns(0)))
        assert wait_for(lambda: 5 * 10_000_000 in stamps(), timeout=30), stamps()[-5:]
        pub_clock.publish(Clock(clock=stamp_ns(100_000 * 10**9)))
        assert wait_for(lambda: 'beyond the objects published' in log_text(targets), timeout=30)
        pub_clock.publish(Clock(clock=stamp_ns(5 * 10_000_000)))
        assert wait_for(lambda: 10 * 10_000_000 in stamps(), timeout=30), stamps()[-5:]
        # then back to step 2 once: held with a warning, nothing published beyond the window
        pub_clock.publish(Clock(clock=stamp_ns(2 * 10_000_000)))
        assert wait_for(lambda: 'went back to step 2' in log_text(targets), timeout=30)
        assert stamps() == sorted(stamps()) and max(stamps()) == 10 * 10_000_000
        # joint_states of the wrong length, unknown names, NaN: zero velocity, warnings
        bad = [JointState(name=['shoulder_joint', 'elbow_joint'], position=[0.1]),
               JointState(name=['a', 'b'], position=[0.1, 0.2]),
               JointState(name=['shoulder_joint', 'elbow_joint'], position=[float('nan'), 0.1])]

        def warned():
            for msg in bad:
                pub_js.publish(msg)
            return all(w in log_text(controller) for w in (
                'positions: ignored', 'without joints', 'NaN/inf'))
        assert wait_for(warned, timeout=30), log_text(controller)[-2000:]
        assert wait_for(lambda: len(probe.messages(TOPIC_COMMANDS)) > 20, timeout=30)
        assert all(list(c.data) == [0.0, 0.0] for c in probe.messages(TOPIC_COMMANDS))
        # good joint_states (never stale: long timeout) move the arm; one malformed message
        # then stops it: zero velocity until the next good one
        assert probe.set_parameters('controller', joint_states_timeout=30.0)[0].successful
        good = JointState(name=['shoulder_joint', 'elbow_joint'], position=[0.3, 1.2])

        def moving():
            pub_js.publish(good)
            return any(list(c.data) != [0.0, 0.0] for c in probe.messages(TOPIC_COMMANDS)[-5:])
        assert wait_for(moving, timeout=20)
        # one joint_states stamped far in the future (issue 11: every later command was zero
        # until a restart): held and dropped, the good ones after it keep the arm moving
        future = JointState(name=['shoulder_joint', 'elbow_joint'], position=[0.3, 1.2])
        future.header.stamp.sec = 10**6
        pub_js.publish(future)
        assert wait_for(lambda: 'jumped by more than 1 s' in log_text(controller), timeout=10)
        n = len(probe.messages(TOPIC_COMMANDS))

        def moving_after():
            pub_js.publish(good)
            return any(list(c.data) != [0.0, 0.0]
                       for c in probe.messages(TOPIC_COMMANDS)[n + 20:])
        assert wait_for(moving_after, timeout=20)
        pub_js.publish(bad[1])
        assert wait_for(lambda: list(probe.messages(TOPIC_COMMANDS)[-1].data) == [0.0, 0.0],
                        timeout=10)
        n = len(probe.messages(TOPIC_COMMANDS))
        assert wait_for(lambda: len(probe.messages(TOPIC_COMMANDS)) >= n + 20, timeout=10)
        assert all(list(c.data) == [0.0, 0.0] for c in probe.messages(TOPIC_COMMANDS)[n:])
        assert controller.poll() is None and targets.poll() is None
    finally:
        codes = stop(controller, targets)
        probe.close()
    assert codes == [0, 0], [log_text(p)[-2000:] for p in (controller, targets)]


def test_a_restarted_controller_is_a_new_segment_that_metrics_counts(ros_env, tmp_path):
    """Issue 11: after a controller restart metrics dropped every row silently; now the steps
    starting again from 0 are a new segment: warned, announced on metrics/episodes, counted."""
    import json
    from std_msgs.msg import String
    from arm_selforg.graph.topics import TOPIC_EPISODES
    from arm_selforg.nodes.qos import qos_latched
    probe = Probe(ros_env)
    probe.subscribe(String, TOPIC_EPISODES, qos_latched(100))
    summary = tmp_path / 'metrics.json'
    first, second = tmp_path / 'first', tmp_path / 'second'
    first.mkdir()
    second.mkdir()

    def steps():
        try:
            return json.loads(summary.read_text())['steps']
        except (OSError, ValueError):
            return 0
    metrics = start_node('metrics', ros_env, tmp_path, params={'summary_file': str(summary)})
    targets = start_node('targets', ros_env, tmp_path)
    controller = start_node('controller', ros_env, first)
    try:
        assert wait_for(lambda: steps() >= 200, timeout=90), log_text(metrics)[-2000:]
        assert stop(controller) == [0]
        before = steps()
        controller = start_node('controller', ros_env, second)
        assert wait_for(lambda: 'a new segment begins' in log_text(metrics), timeout=90), \
            log_text(metrics)[-2000:]
        assert wait_for(lambda: steps() >= before + 200, timeout=60)   # its rows count
        events = [json.loads(m.data) for m in probe.messages(TOPIC_EPISODES)]
        assert {'event': 'segment', 'segments': 2} in [
            {k: e[k] for k in ('event', 'segments') if k in e} for e in events], events
        assert json.loads(summary.read_text())['segments'] == 2
    finally:
        codes = stop(controller, targets, metrics)
        probe.close()
    assert codes == [0, 0, 0], [log_text(p)[-2000:] for p in (controller, targets, metrics)]
    assert 'segments 2 (the controller restarted)' in log_text(metrics)   # its summary line


@pytest.mark.parametrize('mode', ['lockstep', 'realtime'])
def test_a_targets_stamp_far_ahead_or_back_costs_one_message(ros_env, tmp_path, mode):
    """One PoseArray on targets stamped 10^6 s ahead, then one stamped 0, in the middle of a
    run: the controller warns naming header.stamp and keeps stepping on the targets node's
    messages (lockstep: the stray is not kept waiting; real time: the estimate restarts)."""
    import json
    from arm_selforg.nodes.qos import qos_latched
    probe = Probe(ros_env)
    pub = probe.node.create_publisher(type(pose_array([])), TOPIC_TARGETS, qos_latched(10))
    summary = tmp_path / 'metrics.json'

    def steps():
        try:
            return json.loads(summary.read_text())['steps']
        except (OSError, ValueError):
            return 0
    common = {'time_mode': mode}
    procs = [start_node('targets', ros_env, tmp_path, params={**common, 'use_sim_time': 'true'}),
             start_node('metrics', ros_env, tmp_path, params={'summary_file': str(summary)}),
             start_node('controller', ros_env, tmp_path, params=common)]
    try:
        assert wait_for(lambda: steps() >= 300, timeout=90), log_text(procs[2])[-2000:]
        points = [(0.5, 0.5), (-1.0, 0.2), (0.3, -1.2)]
        pub.publish(pose_array(points, stamp_ns=10**15))
        pub.publish(pose_array(points, stamp_ns=0))
        expected = 'steps ahead of the arm' if mode == 'lockstep' else 'header.stamp jumped back'
        assert wait_for(lambda: expected in log_text(procs[2]), timeout=30), \
            log_text(procs[2])[-2000:]
        before = steps()
        assert wait_for(lambda: steps() >= before + 300, timeout=60)
        s = json.loads(summary.read_text())
        assert s['missed_steps'] == 0 and s['segments'] == 1, s
        assert all(p.poll() is None for p in procs)
    finally:
        codes = stop(*procs)
        probe.close()
    assert codes == [0, 0, 0], [log_text(p)[-2000:] for p in procs]
