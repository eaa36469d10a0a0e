"""What every arm driver does, whatever its plant: :class:`ArmDriver`.

A driver takes ``forward_velocity_controller/commands`` (std_msgs/Float64MultiArray, one
velocity per joint in the order of ``joints``, rad/s) as a ros2_control
``forward_command_controller`` would and publishes ``joint_states`` as a
``joint_state_broadcaster`` would. A command of the wrong length or with NaN/inf is ignored
with a throttled warning; the last good command is held, or, when none came for
``command_timeout`` s (> 0; 0: held for ever), zero velocity with a warning. In real time it
advances its plant by one period at ``rate`` (steady clock) and publishes the state stamped
from the node clock. In lockstep (``time_mode`` of a driver that has it) each command advances
the plant by one model step dt and the state of the next step is published stamped
(k + 1) * dt, the first (k = 0) until a command comes, on keep-all QoS.

A driver module holds only its plant: :meth:`ArmDriver.advance` and :meth:`ArmDriver.fill`.
"""
from __future__ import annotations

from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

from ..graph import topics as T
from ..graph.inputs import InputError, joint_command
from .clocks import dt_ns, stamp_ns, steady_clock
from .qos import history_depth, qos_lossless, qos_stream
from .suite_node import SuiteNode

FIRST_STATE_S = 0.2
"""Lockstep: the state of step 0 is offered every this many seconds until a command comes."""


class ArmDriver(SuiteNode):
    """The command side of a driver named ``name`` (see the module docstring); a subclass
    builds its plant and then calls :meth:`start`."""

    def __init__(self, name: str):
        super().__init__(name)
        self.joints = list(self.cfg['joints'])
        self.lockstep = self.cfg.get('time_mode') == 'lockstep'
        self.period = self.params.dt if self.lockstep else 1.0 / self.cfg['rate']
        """The time one :meth:`advance` covers (s)."""
        self.cmd = self.zero()
        self.steady = steady_clock()
        self.last_cmd_ns = None
        qos = qos_lossless() if self.lockstep else qos_stream(10)
        self.pub = self.create_publisher(JointState, T.TOPIC_JOINT_STATES, qos if self.lockstep
                                         else qos_stream(history_depth(self.cfg['rate'])))
        self.create_subscription(Float64MultiArray, T.TOPIC_COMMANDS, self.on_command, qos)
        self.msg = JointState(name=self.joints)
        self.k = 0
        """Lockstep: the step of the state in ``self.msg``."""

    def start(self) -> None:
        """Start publishing, once the plant is there."""
        if self.lockstep:
            self.dt_ns = dt_ns(self.params.dt)
            self.fill(stamp_ns(0))
            self.create_timer(FIRST_STATE_S, self.offer_first, clock=self.steady)
        else:
            self.create_timer(self.period, self.on_timer, clock=self.steady)

    def zero(self) -> list:
        """Zero velocity, one per joint (rad/s)."""
        return [0.0] * len(self.joints)

    # --- the plant (a subclass) ---------------------------------------------------------------
    def advance(self, cmd: list, now_ns: int) -> bool:
        """Move the plant by one period under ``cmd`` (rad/s) at steady time ``now_ns``; False
        when it could not (then nothing is published)."""
        raise NotImplementedError

    def fill(self, stamp) -> None:
        """Write the plant's state now into ``self.msg``, stamped ``stamp``."""
        raise NotImplementedError

    # --- commands -----------------------------------------------------------------------------
    def on_command(self, msg):
        try:
            self.cmd = joint_command(msg.data, self.joints)
        except InputError as exc:
            return self.warn(exc.key, str(exc))
        self.last_cmd_ns = now = self.steady.now().nanoseconds
        if self.lockstep:         # one command, one step: the state of step k + 1 follows
            self.advance(self.cmd, now)
            self.k += 1
            self.fill(stamp_ns(self.k * self.dt_ns))
            self.publish_waiting(self.pub, self.msg)

    def offer_first(self):
        """Lockstep: the state of step 0 until the first command (the controller may join
        late; it ignores repeats)."""
        if self.k == 0:
            self.publish_waiting(self.pub, self.msg)

    def command_at(self, now_ns: int) -> list:
        """The velocity to apply at steady time ``now_ns``: the last good command, or zero
        when none came for command_timeout (> 0) s."""
        timeout = self.cfg['command_timeout']
        if timeout > 0 and (self.last_cmd_ns is None or
                            now_ns - self.last_cmd_ns > timeout * 1e9):
            if self.last_cmd_ns is not None:
                self.warn('stale', f'no command for {timeout} s: holding zero velocity', 5.0)
            return self.zero()
        return self.cmd

    def on_timer(self):
        now = self.steady.now().nanoseconds
        if self.advance(self.command_at(now), now):
            self.fill(self.get_clock().now().to_msg())
            self.pub.publish(self.msg)
