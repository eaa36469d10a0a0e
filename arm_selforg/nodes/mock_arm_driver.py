"""``mock_arm_driver``: a velocity-controlled arm as ros2_control would present it.

Like a ``forward_command_controller`` for the velocity interface in front of ideal joints
(:class:`~arm_selforg.nodes.arm_driver.ArmDriver` handles the commands) for any number of
joints: clamps each velocity to ``max_velocity`` and the URDF's velocity limit, integrates the
positions at ``rate`` (measured steady time between ticks), holds them inside the URDF's
position limits (a joint at its limit stands, as a real arm's hardware stops it) and publishes
``joint_states`` (position, velocity) stamped from the node clock.
"""
from __future__ import annotations

from ..graph.joints import joints_of
from .arm_driver import ArmDriver
from .entry import run


class MockArmDriver(ArmDriver):
    def __init__(self):
        super().__init__('mock_arm_driver')
        self.q = list(self.cfg['initial_positions'])
        arm = joints_of(self.params)
        at = [arm.names.index(j) for j in self.joints]     # command order -> the arm's
        self.lower, self.upper = [arm.lower[i] for i in at], [arm.upper[i] for i in at]
        self.urdf_vmax = [arm.velocity[i] for i in at]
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
        top = self.cfg['max_velocity']
        applied, q = [], []
        for i, v in enumerate(cmd):
            m = min(top, self.urdf_vmax[i])
            v = min(max(v, -m), m)
            moved = self.q[i] + h * v
            held = min(max(moved, self.lower[i]), self.upper[i])
            applied.append(v if held == moved else 0.0)     # stopped at a limit
            q.append(held)
        self.applied, self.q = applied, q
        return True

    def fill(self, stamp):
        self.msg.header.stamp = stamp
        self.msg.position = self.q
        self.msg.velocity = self.applied


def main(args=None) -> int:
    return run('mock_arm_driver', MockArmDriver, args)


if __name__ == '__main__':
    raise SystemExit(main())
