"""``mock_arm_driver``: a velocity-controlled arm as ros2_control would present it.

Like a ``forward_command_controller`` for the velocity interface: subscribes
``forward_velocity_controller/commands`` (std_msgs/Float64MultiArray, one value per joint in
the order of ``joints``), clamps each to ``max_velocity``, integrates the positions at ``rate``
(measured steady time between ticks) and publishes ``joint_states`` (position, velocity) stamped
from the node clock. A command of the wrong length or with NaN/inf is ignored with a throttled
warning; the last good command is held (``command_timeout`` > 0 zeroes it after that long).
"""
from __future__ import annotations

from ..topics import TOPIC_COMMANDS, TOPIC_JOINT_STATES
from . import common
from .specs import DRIVER_SPECS


def make_node():
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Float64MultiArray

    base = common.selforg_node()

    class MockArmDriver(base):
        def __init__(self):
            super().__init__('mock_arm_driver', DRIVER_SPECS, model=False,
                             live=('max_velocity', 'command_timeout'))
            self.joints = list(self.cfg['joints'])
            q0 = list(self.cfg['initial_positions'])
            if len(q0) != len(self.joints):
                raise common.StartupError(
                    f"parameter 'initial_positions' has {len(q0)} numbers: allowed exactly "
                    f"one per joint ({len(self.joints)})")
            self.q = q0
            self.cmd = [0.0] * len(self.joints)
            self.applied = [0.0] * len(self.joints)
            self.steady = common.steady_clock()
            self.last_cmd_ns = None
            self.last_tick = self.steady.now().nanoseconds
            self.period = 1.0 / self.cfg['rate']
            self.pub = self.create_publisher(JointState, TOPIC_JOINT_STATES,
                                             common.qos_stream(10))
            self.create_subscription(Float64MultiArray, TOPIC_COMMANDS, self.on_command,
                                     common.qos_stream(10))
            self.msg = JointState()
            self.msg.name = self.joints
            self.create_timer(self.period, self.on_timer, clock=self.steady)
            self.get_logger().info(f'joints {self.joints}, {self.cfg["rate"]} Hz, |v| <= '
                                   f'{self.cfg["max_velocity"]} rad/s')

        def on_command(self, msg):
            if len(msg.data) != len(self.joints):
                self.get_logger().warning(
                    f'command with {len(msg.data)} values ignored: expected one per joint '
                    f'{self.joints}', throttle_duration_sec=2.0)
                return
            if not common.all_finite(msg.data):
                self.get_logger().warning('command with NaN/inf ignored',
                                          throttle_duration_sec=2.0)
                return
            self.cmd = [float(v) for v in msg.data]
            self.last_cmd_ns = self.steady.now().nanoseconds

        def on_timer(self):
            now = self.steady.now().nanoseconds
            h = min(max((now - self.last_tick) * 1e-9, 0.0), 5 * self.period)
            self.last_tick = now
            timeout = self.cfg['command_timeout']
            cmd = self.cmd
            if timeout > 0 and (self.last_cmd_ns is None or
                                now - self.last_cmd_ns > timeout * 1e9):
                cmd = [0.0] * len(self.joints)
            vmax = self.cfg['max_velocity']
            self.applied = [min(max(v, -vmax), vmax) for v in cmd]
            self.q = [q + h * v for q, v in zip(self.q, self.applied)]
            self.msg.header.stamp = self.get_clock().now().to_msg()
            self.msg.position = self.q
            self.msg.velocity = self.applied
            self.pub.publish(self.msg)

    return MockArmDriver()


def main(args=None) -> int:
    return common.run('mock_arm_driver', make_node, args)


if __name__ == '__main__':
    raise SystemExit(main())
