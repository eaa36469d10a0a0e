"""The controller's inputs, checked (:mod:`arm_selforg.graph.inputs`) and held until their
step is due (:mod:`arm_selforg.graph.pacing`): the targets (geometry_msgs/PoseArray in the
suite's base frame: points of the objects' disc, :mod:`arm_selforg.graph.joints`) and, for an
external arm, its measured joint_states (read by name: any order, other joints ignored). Bad
input is ignored with a throttled warning naming the field."""
from __future__ import annotations

import math
import time

import numpy as np
from geometry_msgs.msg import PoseArray
from rclpy.exceptions import InvalidHandle
from rclpy.serialization import deserialize_message
from sensor_msgs.msg import JointState

from ..graph import topics as T
from ..graph.inputs import (InputError, as_floats, joint_positions, pose_array_from_cdr,
                            target_positions)
from ..graph.pacing import MAX_AHEAD, LatestTargets, LockstepArm, LockstepQueue, MeasuredArm
from .clocks import ns_of
from .qos import qos_latched, qos_lossless, qos_stream

PLANE_TOLERANCE = 1e-6
"""m: targets farther than this from the plane of the objects' disc are warned about."""


class ControllerInputs:
    """The inputs of ``node`` (the controller: its params, cfg, frame, arm, joints, dt_ns,
    steady clock, lockstep and external flags). Lockstep: ``queue`` holds the targets and
    ``by_step`` the measured joint positions (the model's coordinates) by step, and
    ``on_ready()`` is called when one came in that may complete a step; real time:
    ``targets`` and ``measured`` hold the latest."""

    def __init__(self, node, on_ready):
        self.node, self.on_ready = node, on_ready
        self.queue = LockstepQueue(node.params.dt)
        self.targets = LatestTargets(node.params.n_targets)
        self.measured = MeasuredArm()
        self.by_step = LockstepArm()
        self.ahead_seen = 0
        """Lockstep: the most steps a targets message was ahead of the last /clock we sent."""
        # raw: the positions are read from the CDR bytes (pose_array_from_cdr), not from a
        # Python object per pose (that conversion was a quarter of a lockstep step)
        self.sub_targets = node.create_subscription(PoseArray, T.TOPIC_TARGETS, self.on_targets,
                                                    qos_latched(1000), raw=True)
        if node.external:
            node.create_subscription(JointState, T.TOPIC_JOINT_STATES, self.on_joint_states,
                                     qos_lossless() if node.lockstep else qos_stream(10))

    def on_targets(self, msg):
        if self.put_targets(msg):
            self.on_ready()

    def take_pending(self, step: int) -> None:
        """Lockstep: take the targets messages already delivered to us, without a round
        through the executor, until those of ``step`` are in (or none is left). The
        controller steps through them in one go and tells /clock only when it really waits
        (a /clock per step cost a fifth of its time and woke the targets and metrics nodes
        every step)."""
        sub = self.sub_targets
        try:
            with sub.handle:
                while not self.queue.ready(step):
                    got = sub.handle.take_message(sub.msg_type, sub.raw)
                    if got is None:
                        return
                    self.put_targets(got[0])
        except InvalidHandle:       # shutting down
            return

    def put_targets(self, raw: bytes) -> bool:
        """Check and keep one targets message (serialized PoseArray); True when it is a
        lockstep step's (the controller may step), False when ignored or in real time."""
        node = self.node
        try:
            try:
                frame, ns, xs, ys, zs = pose_array_from_cdr(raw)
            except ValueError as exc:
                if isinstance(exc, InputError):
                    raise
                try:                    # another encapsulation: the slow way
                    msg = deserialize_message(raw, PoseArray)
                except Exception:
                    raise InputError('targets message is not a PoseArray (CDR)',
                                     'cdr') from None
                frame, ns = msg.header.frame_id, ns_of(msg.header.stamp)
                xs, ys, zs = ([getattr(p.position, c) for p in msg.poses] for c in 'xyz')
            if frame != node.frame:
                node.warn('targets frame ' + frame, f'targets in frame {frame!r} '
                          f'(header.frame_id): ignored, allowed only {node.frame!r} (the arm '
                          'has no TF lookup)')
                return False
            tx, ty = target_positions(xs, ys, node.params.n_targets)
        except InputError as exc:
            node.warn(exc.key, f'{exc}: ignored')
            return False
        x0, y0, z0 = node.joints.origin      # base frame -> the disc's (x, y)
        tx, ty = [x - x0 for x in tx], [y - y0 for y in ty]
        if any(abs(z - z0) > PLANE_TOLERANCE for z in as_floats(zs)):
            node.warn('targets z', f'targets off the objects\' plane z = {z0:.6g} m '
                      '(poses[i].position.z): used as their projection onto it', 5.0)
        reach = node.params.r_area + node.params.L
        if any(math.hypot(x, y) > reach for x, y in zip(tx, ty)):
            node.warn('targets far', f'targets out of the workspace (beyond r_area + L = '
                      f'{reach:.3g} m): used, the arm cannot reach them', 5.0)
        tx, ty = np.array(tx), np.array(ty)
        if node.lockstep:
            step, rest = divmod(ns, node.dt_ns)
            if rest:
                node.warn('targets stamp', f'targets stamped {ns} ns, not a multiple of dt: '
                          'ignored')
                return False
            verdict = self.queue.put(step, tx, ty, node.arm.step)
            if verdict == 'ok':     # how far ahead of our /clock the targets node publishes
                self.ahead_seen = max(self.ahead_seen, step - node.clock_step)
            if verdict == 'ahead':
                node.warn('targets ahead', f'targets header.stamp is step {step}, more than '
                          f'{MAX_AHEAD} steps ahead of the arm (step {node.arm.step}): ignored')
            return verdict == 'ok'
        if not self.targets.put(tx, ty, ns):
            node.warn('targets back', 'targets header.stamp jumped back: taken, the object '
                      'velocity estimate restarts from it')
        return False

    def on_joint_states(self, msg):
        node = self.node
        try:
            arm = node.joints
            q = arm.coordinates(joint_positions(msg.name, msg.position, arm.names))
            if node.lockstep:           # the driver's state at the start of step k
                step, rest = divmod(ns_of(msg.header.stamp), node.dt_ns)
                if rest:
                    return node.warn('js stamp', 'joint_states stamp is not a multiple of dt: '
                                     'ignored')
                verdict = self.by_step.put(step, q, node.arm.step)
                if verdict == 'ahead':
                    return node.warn('js ahead', f'joint_states header.stamp is step {step}, '
                                     f'more than {MAX_AHEAD} steps ahead of the arm: ignored')
                if verdict == 'ok':
                    self.on_ready()
                return
            now = time.monotonic_ns()       # the steady clock (CLOCK_MONOTONIC)
            verdict = self.measured.put(q, ns_of(msg.header.stamp), now)
            if verdict != 'held':
                node.on_measurement(now)
            if verdict != 'ok':
                node.warn('js jump', 'joint_states stamp jumped by more than 1 s: ' + (
                    'ignored unless the next one continues from it' if verdict == 'held'
                    else 'the next one did: a new time base, taken'), 5.0)
        except InputError as exc:
            self.measured.forget()        # zero velocity until a good one arrives
            node.warn(exc.key, f'{exc}: ignored')
