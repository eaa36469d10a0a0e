"""What the controller publishes for one step of the arm (topics: :mod:`arm_selforg.graph.topics`).

``joint_states`` (simulated arm only; position (alpha, pi - beta) rad, velocity
(T(v_alpha), -T(v_beta)) rad/s at the start of the step), ``hand`` (m, base frame),
``controller/internals`` (:mod:`arm_selforg.graph.internals`) and, for an external arm,
``forward_velocity_controller/commands`` (joint velocities in ``joints`` order, rad/s, for a
ros2_control velocity controller). Messages are built once and refilled each step, in place.
A topic without a matched reader is not published (all of them are volatile: a reader that
matches later would not get the message either), so the cost of a step is that of the topics
someone reads (:meth:`ArmOutputs.wanted`).
"""
from __future__ import annotations

from array import array

from geometry_msgs.msg import PointStamped
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray, MultiArrayDimension

from ..graph import internals
from ..graph import topics as T
from .qos import history_depth, qos_lossless, qos_stream
from .suite_node import SuiteNode


class ArmOutputs:
    """The publishers of one arm. ``lossless``: keep-all streams and publishing that waits for
    every reader (lockstep); else keep-last :data:`~.qos.STALL_S` seconds at ``rate_hz`` (steps
    per wall second), which never waits. ``external``: commands instead of joint_states."""

    def __init__(self, node: SuiteNode, *, lossless: bool, external: bool,
                 joints: list[str], state_names: list[str], n_targets: int, rate_hz: float):
        stream = qos_lossless() if lossless else qos_stream(history_depth(rate_hz))
        pub = node.create_publisher
        self.send = node.publish_waiting if lossless else (lambda p, m: p.publish(m))
        self.pub_js = None if external else pub(JointState, T.TOPIC_JOINT_STATES, stream)
        self.pub_cmd = pub(Float64MultiArray, T.TOPIC_COMMANDS,
                           stream if lossless else qos_stream(10)) if external else None
        self.pub_hand = pub(PointStamped, T.TOPIC_HAND, stream)
        self.pub_int = pub(Float64MultiArray, T.TOPIC_INTERNALS, stream)
        self.js = JointState(name=list(joints))
        self.js.position = array('d', (0.0, 0.0))      # refilled in place each step
        self.js.velocity = array('d', (0.0, 0.0))
        self.cmd = Float64MultiArray(data=array('d', (0.0, 0.0)))
        self.hand_msg = PointStamped()
        self.hand_msg.header.frame_id = node.frame
        label = internals.labels(state_names, n_targets)
        self.int_msg = Float64MultiArray()
        self.int_msg.layout.dim = [MultiArrayDimension(label=','.join(label), size=len(label),
                                                       stride=len(label))]

    def wanted(self) -> tuple[bool, bool, bool]:
        """Which of joint_states, hand and internals have a matched reader now (about 2 us
        each): the controller computes and publishes only those."""
        return (self.pub_js is not None and self.pub_js.get_subscription_count() > 0,
                self.pub_hand.get_subscription_count() > 0,
                self.pub_int.get_subscription_count() > 0)

    def publish(self, stamp, k: int, angles, rates, hand, obs, state, params,
                wanted=(True, True, True)) -> None:
        """Step ``k``: joint ``angles`` (alpha, beta) rad and squashed ``rates`` (rad/s) at its
        start, ``hand`` (x, y) m, the Stepper's observation ``obs`` and pre-step ``state``;
        ``wanted`` (from :meth:`wanted`) says which of joint_states, hand and internals to
        publish (the values of the others may be None). Commands go out for every step."""
        js, to_hand, to_int = wanted
        velocities = T.joint_velocities_from_rates(*rates) if rates is not None else None
        if js:
            self.js.header.stamp = stamp
            self.js.position[0], self.js.position[1] = T.joint_positions_from_angles(*angles)
            self.js.velocity[0], self.js.velocity[1] = velocities
            self.send(self.pub_js, self.js)
        if self.pub_cmd is not None:
            self.cmd.data[0], self.cmd.data[1] = velocities
            self.send(self.pub_cmd, self.cmd)
        if to_hand:
            self.hand_msg.header.stamp = stamp
            self.hand_msg.point.x, self.hand_msg.point.y = hand
            self.send(self.pub_hand, self.hand_msg)
        if to_int:
            self.int_msg.data = array('d', internals.encode(
                stamp.sec + stamp.nanosec * 1e-9, k, obs.U, obs.f, obs.v_arm, params.E_t,
                params.v_tar_max, obs.nearest, state, obs.distances, f_limit=obs.f_limit))
            self.send(self.pub_int, self.int_msg)

    def command_zero(self) -> None:
        """Zero joint velocity to the external arm."""
        self.pub_cmd.publish(Float64MultiArray(data=array('d', (0.0, 0.0))))

    def readers(self) -> int:
        """Subscribers of the internals topic (lockstep waits for enough of them)."""
        return self.pub_int.get_subscription_count()
