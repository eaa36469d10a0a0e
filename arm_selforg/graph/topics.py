"""Names shared by the nodes, the recorder and the analysers: topics, frames, joints.

Joint angles: the paper's alpha is the shoulder angle; its beta is the angle between the
forearm and the upper arm's extension such that beta = pi is a straight arm. With the usual
serial-chain convention (hand = l1 e(q1) + l2 e(q1 + q2)) this is

    shoulder_joint = alpha,            elbow_joint = pi - beta
    shoulder velocity = d alpha / dt,  elbow velocity = - d beta / dt

(see :func:`joint_positions_from_angles`).
"""
from __future__ import annotations

import math
import re

BASE_FRAME = 'base_link'
JOINT_NAMES = ('shoulder_joint', 'elbow_joint')

TOPIC_TARGETS = 'targets'                  # geometry_msgs/PoseArray, BASE_FRAME
TOPIC_TARGET_MARKERS = 'targets/markers'   # visualization_msgs/MarkerArray
TOPIC_JOINT_STATES = 'joint_states'        # sensor_msgs/JointState
TOPIC_HAND = 'hand'                        # geometry_msgs/PointStamped, BASE_FRAME
TOPIC_INTERNALS = 'controller/internals'   # std_msgs/Float64MultiArray, graph.internals
TOPIC_COMMANDS = 'forward_velocity_controller/commands'  # std_msgs/Float64MultiArray
TOPIC_CLOCK = 'clock'                      # rosgraph_msgs/Clock: /clock, or <ns>/clock
# metrics node outputs (Eq. (9), arm_selforg.graph.monitor)
TOPIC_P_CLOSE = 'metrics/p_close'          # std_msgs/Float64, at metrics' publish_rate
TOPIC_P_NEW = 'metrics/p_new'              # std_msgs/Float64, only once >= 2 episodes (no NaN)
TOPIC_PHASE = 'metrics/phase'              # std_msgs/String 'following' | 'exploring', latched
TOPIC_TARGET = 'metrics/target'            # std_msgs/Int32 followed object, -1 exploring, latched
TOPIC_EPISODES = 'metrics/episodes'        # std_msgs/String, one JSON object per event:
# {"event": "start", "step": k, "t": s, "target": i} or
# {"event": "end", "start": k0, "end": k1, "t": s, "target": i, "duration": s} or, once,
# {"event": "runaway", "step": k, "t": s, "f": 1/s, "f_limit": 1/s} (core.stability)
TOPIC_RUNAWAY = 'metrics/runaway'          # std_msgs/Bool, latched: f passed the stability limit


def frame(namespace: str, name: str = BASE_FRAME) -> str:
    """The frame id of a suite in ``namespace``: 'base_link' at the root, 'a/base_link' in
    /a (robot_state_publisher's frame_prefix convention)."""
    prefix = namespace.strip('/')
    return f'{prefix}/{name}' if prefix else name


NAMESPACE_TOKEN = re.compile(r'[A-Za-z_][A-Za-z0-9_]*')


def namespace(text: str) -> str:
    """``text`` as an absolute ROS namespace ('a', '/a/', '/a/b' -> '/a', '/a/b'; '' or '/'
    -> '/'); ValueError naming the rule for anything ROS would refuse."""
    tokens = text.strip().strip('/').split('/') if text.strip().strip('/') else []
    bad = [t for t in tokens if not NAMESPACE_TOKEN.fullmatch(t)]
    if bad:
        raise ValueError(f'namespace {text!r}: each part between slashes must be a letter or _ '
                         f'followed by letters, digits or _ (not {bad[0]!r})')
    return '/' + '/'.join(tokens)


def namespace_from_args(argv, node: str) -> str:
    """The namespace that ``-r __ns:=/a`` (or ``-r <node>:__ns:=/a``, as launch_ros passes
    it) gives the node, from its command line; '/' without one. A node follows it with its
    topics (relative names), its frames and its clock (``<ns>/clock``)."""
    ns, ros, args = '/', False, list(argv)
    for i, a in enumerate(args):
        if a == '--ros-args':
            ros = True
        elif a == '--':
            ros = False
        elif ros and a in ('-r', '--remap') and i + 1 < len(args):
            lhs, sep, rhs = args[i + 1].partition(':=')
            if sep and lhs in ('__ns', f'{node}:__ns'):
                ns = rhs
    return '/' + ns.strip('/') if ns.strip('/') else '/'


MESSAGE_TYPES = {
    TOPIC_TARGETS: 'geometry_msgs/msg/PoseArray',
    TOPIC_TARGET_MARKERS: 'visualization_msgs/msg/MarkerArray',
    TOPIC_JOINT_STATES: 'sensor_msgs/msg/JointState',
    TOPIC_HAND: 'geometry_msgs/msg/PointStamped',
    TOPIC_INTERNALS: 'std_msgs/msg/Float64MultiArray',
    TOPIC_COMMANDS: 'std_msgs/msg/Float64MultiArray',
    TOPIC_CLOCK: 'rosgraph_msgs/msg/Clock',
    TOPIC_P_CLOSE: 'std_msgs/msg/Float64',
    TOPIC_P_NEW: 'std_msgs/msg/Float64',
    TOPIC_PHASE: 'std_msgs/msg/String',
    TOPIC_TARGET: 'std_msgs/msg/Int32',
    TOPIC_EPISODES: 'std_msgs/msg/String',
    TOPIC_RUNAWAY: 'std_msgs/msg/Bool',
}
"""The message type of every topic above (the viewer layouts are checked against it, and it
against a running suite: test/test_viewers.py)."""


def absolute(name: str, namespace: str = '/') -> str:
    """A topic name resolved in ``namespace`` (controller/internals -> /controller/internals,
    in /a -> /a/controller/internals); an absolute name stays as it is."""
    if name.startswith('/'):
        return name
    return namespace.rstrip('/') + '/' + name


def joint_positions_from_angles(alpha: float, beta: float) -> tuple[float, float]:
    """(shoulder_joint, elbow_joint) in rad from the paper's (alpha, beta)."""
    return alpha, math.pi - beta


def angles_from_joint_positions(shoulder: float, elbow: float) -> tuple[float, float]:
    """The paper's (alpha, beta) in rad from (shoulder_joint, elbow_joint)."""
    return shoulder, math.pi - elbow


def joint_velocities_from_rates(d_alpha: float, d_beta: float) -> tuple[float, float]:
    """(shoulder_joint, elbow_joint) velocities in rad/s from d alpha/dt, d beta/dt."""
    return d_alpha, -d_beta
