"""``mock_arm_driver``: a velocity-controlled arm as ros2_control would present it.

Like a ``forward_command_controller`` for the velocity interface: subscribes
``forward_velocity_controller/commands`` (std_msgs/Float64MultiArray, one value per joint in
the order of ``joints``), clamps each to ``max_velocity``, integrates the positions at ``rate``
(measured steady time between ticks) and publishes ``joint_states`` (position, velocity) stamped
from the node clock. A command of the wrong length or with NaN/inf is ignored with a throttled
warning; the last good command is held (``command_timeout`` > 0 zeroes it after that long).
"""
from __future__ import annotations

from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

from ..graph import topics as T
from ..graph.inputs import InputError, joint_command
from . import base


class MockArmDriver(base.SuiteNode):
    def __init__(self):
        super().__init__('mock_arm_driver')
        self.joints = list(self.cfg['joints'])
        self.q = list(self.cfg['initial_positions'])
        self.cmd = [0.0] * len(self.joints)
        self.applied = [0.0] * len(self.joints)
        self.steady = base.steady_clock()
        self.last_cmd_ns = None
        self.last_tick = self.steady.now().nanoseconds
        self.period = 1.0 / self.cfg['rate']
        self.pub = self.create_publisher(JointState, T.TOPIC_JOINT_STATES,
                                         base.qos_stream(base.history_depth(self.cfg['rate'])))
        self.create_subscription(Float64MultiArray, T.TOPIC_COMMANDS, self.on_command,
                                 base.qos_stream(10))
        self.msg = JointState(name=self.joints)
        self.create_timer(self.period, self.on_timer, clock=self.steady)
        self.get_logger().info(f'joints {self.joints}, {self.cfg["rate"]} Hz, |v| <= '
                               f'{self.cfg["max_velocity"]} rad/s')

    def on_command(self, msg):
        try:
            self.cmd = joint_command(msg.data, self.joints)
        except InputError as exc:
            return self.warn(exc.key, str(exc))
        self.last_cmd_ns = self.steady.now().nanoseconds

    def on_timer(self):
        now = self.steady.now().nanoseconds
        h = min(max((now - self.last_tick) * 1e-9, 0.0), 5 * self.period)
        self.last_tick = now
        timeout = self.cfg['command_timeout']
        cmd = self.cmd
        if timeout > 0 and (self.last_cmd_ns is None or now - self.last_cmd_ns > timeout * 1e9):
            cmd = [0.0] * len(self.joints)
        vmax = self.cfg['max_velocity']
        self.applied = [min(max(v, -vmax), vmax) for v in cmd]
        self.q = [q + h * v for q, v in zip(self.q, self.applied)]
        self.msg.header.stamp = self.get_clock().now().to_msg()
        self.msg.position = self.q
        self.msg.velocity = self.applied
        self.pub.publish(self.msg)


def main(args=None) -> int:
    return base.run('mock_arm_driver', MockArmDriver, args)


if __name__ == '__main__':
    raise SystemExit(main())
