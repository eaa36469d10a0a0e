"""What the controller publishes for one step of the arm (topics: :mod:`arm_selforg.graph.topics`).

``joint_states`` (simulated arm only; the arm's joints by their URDF names in the model's
order, positions and Eq. (5)'s joint velocities at the start of the step: for the paper's arm
(alpha, pi - beta) rad and (T(v_alpha), -T(v_beta)) rad/s, :mod:`arm_selforg.graph.joints`),
``hand`` (m, base frame, 3D), ``controller/internals`` (:mod:`arm_selforg.graph.internals`)
and, for an external arm, ``forward_velocity_controller/commands`` (joint velocities in the
order of ``joints``, rad/s, for a ros2_control velocity controller), each clamped last to the
URDF's limits (:meth:`~arm_selforg.graph.joints.Joints.clamp`, counted and warned about).
Messages are built once and refilled each step, in place.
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
    per wall second), which never waits. ``external``: commands instead of joint_states.
    ``arm``: the :class:`~arm_selforg.graph.joints.Joints`; ``order``: the index in it of
    each command's joint (:meth:`~arm_selforg.graph.joints.Joints.order`)."""

    def __init__(self, node: SuiteNode, *, lossless: bool, external: bool, arm, order,
                 state_names: list[str], n_targets: int, rate_hz: float):
        self.node = node
        self.clamps = 0
        """External arm: steps whose command the last guard clamped (Joints.clamp)."""
        stream = qos_lossless() if lossless else qos_stream(history_depth(rate_hz))
        pub = node.create_publisher
        self.send = node.publish_waiting if lossless else (lambda p, m: p.publish(m))
        self.pub_js = None if external else pub(JointState, T.TOPIC_JOINT_STATES, stream)
        self.pub_cmd = pub(Float64MultiArray, T.TOPIC_COMMANDS,
                           stream if lossless else qos_stream(10)) if external else None
        self.pub_hand = pub(PointStamped, T.TOPIC_HAND, stream)
        self.pub_int = pub(Float64MultiArray, T.TOPIC_INTERNALS, stream)
        self.arm, self.order = arm, tuple(order)
        zeros = (0.0,) * arm.n
        self.js = JointState(name=list(arm.names))
        self.js.position = array('d', zeros)      # refilled in place each step
        self.js.velocity = array('d', zeros)
        self.cmd = Float64MultiArray(data=array('d', zeros))
        self.zero_cmd = Float64MultiArray(data=array('d', zeros))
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

    def publish(self, stamp, k: int, q, rates, hand, obs, state, params,
                wanted=(True, True, True)) -> None:
        """Step ``k``: the model's coordinates ``q`` (rad) and Eq. (5)'s ``rates`` (rad/s) at
        its start, the ``hand`` (the model's DIM coordinates, m), the Stepper's observation
        ``obs`` and pre-step ``state``; ``wanted`` (from :meth:`wanted`) says which of
        joint_states, hand and internals to publish (the values of the others may be None;
        ``hand`` is needed for either of the last two). Commands go out for every step."""
        js, to_hand, to_int = wanted
        arm = self.arm
        velocities = arm.velocities(rates) if rates is not None else None
        if js:
            self.js.header.stamp = stamp
            self.js.position[:] = array('d', arm.positions(q))
            self.js.velocity[:] = array('d', velocities)
            self.send(self.pub_js, self.js)
        if self.pub_cmd is not None:
            sent, clamped = arm.clamp(arm.positions(q), velocities, params.dt)
            if clamped:
                self.clamps += 1
                which = ', '.join(arm.names[i] for i in clamped)
                self.node.warn('clamp', f'step {k}: the command of {which} was clamped at a '
                               'position or velocity limit of the URDF (the last guard; '
                               f'{self.clamps} steps so far)', 5.0)
            self.cmd.data[:] = array('d', [sent[i] for i in self.order])
            self.send(self.pub_cmd, self.cmd)
        point = arm.hand_point(hand) if hand is not None else None
        if to_hand:
            self.hand_msg.header.stamp = stamp
            p = self.hand_msg.point
            p.x, p.y, p.z = point
            self.send(self.pub_hand, self.hand_msg)
        if to_int:
            self.int_msg.data = array('d', internals.encode(
                stamp.sec + stamp.nanosec * 1e-9, k, obs.U, obs.f, obs.v_arm, params.E_t,
                params.v_tar_max, obs.nearest, state, obs.distances, f_limit=obs.f_limit,
                hand=point))
            self.send(self.pub_int, self.int_msg)

    def command_hold(self) -> None:
        """The command already sent, again (zero velocity before the first step)."""
        self.send(self.pub_cmd, self.cmd)

    def command_zero(self) -> None:
        """Zero joint velocity to the external arm."""
        self.pub_cmd.publish(self.zero_cmd)

    def readers(self) -> int:
        """Subscribers of the internals topic (lockstep waits for enough of them)."""
        return self.pub_int.get_subscription_count()

    def all_matched(self) -> bool:
        """Every subscription the graph shows on our topics is matched to our publisher (a
        recorder subscribes to each topic on its own discovery: lockstep waits for all of them,
        or the first steps of joint_states would go to no one)."""
        return all(self.node.count_subscribers(p.topic_name) <= p.get_subscription_count()
                   for p in (self.pub_js, self.pub_cmd, self.pub_hand, self.pub_int)
                   if p is not None)
