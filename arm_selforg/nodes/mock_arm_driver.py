"""``mock_arm_driver``: a velocity-controlled arm as ros2_control would present it.

Like a ``forward_command_controller`` for the velocity interface in front of ideal joints
(:class:`~arm_selforg.nodes.arm_driver.ArmDriver` handles the commands): clamps each velocity
to ``max_velocity``, integrates the positions at ``rate`` (measured steady time between ticks)
and publishes ``joint_states`` (position, velocity) stamped from the node clock.
"""
from __future__ import annotations

from .arm_driver import ArmDriver
from .entry import run


class MockArmDriver(ArmDriver):
    def __init__(self):
        super().__init__('mock_arm_driver')
        self.q = list(self.cfg['initial_positions'])
        self.applied = self.zero()
        self.last_tick = self.steady.now().nanoseconds
        self.start()
        self.get_logger().info(f'joints {self.joints}, {self.cfg["rate"]} Hz, |v| <= '
                               f'{self.cfg["max_velocity"]} rad/s')

    def advance(self, cmd, now_ns):
        """Ideal joints: the clamped command integrated over the measured time since the last
        tick (at most 5 periods)."""
        h = min(max((now_ns - self.last_tick) * 1e-9, 0.0), 5 * self.period)
        self.last_tick = now_ns
        vmax = self.cfg['max_velocity']
        self.applied = [min(max(v, -vmax), vmax) for v in cmd]
        self.q = [q + h * v for q, v in zip(self.q, self.applied)]
        return True

    def fill(self, stamp):
        self.msg.header.stamp = stamp
        self.msg.position = self.q
        self.msg.velocity = self.applied


def main(args=None) -> int:
    return run('mock_arm_driver', MockArmDriver, args)


if __name__ == '__main__':
    raise SystemExit(main())
