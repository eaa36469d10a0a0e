"""``mujoco_arm_driver``: a physical arm in MuJoCo that speaks what a ros2_control arm speaks.

Takes ``forward_velocity_controller/commands`` (one velocity per joint in ``joints`` order,
rad/s; :class:`~arm_selforg.nodes.arm_driver.ArmDriver` handles them), advances the MuJoCo arm
of the model's URDF (:mod:`arm_selforg.plant.mujoco_arm`: ``urdf/arm.urdf`` for the paper's
arm, a chain's ``robot_description``; velocity actuators with ``actuator_gain`` and the URDF's
effort limits (``torque_limit`` where it has none), gravity compensated through them, joint
damping and friction, ``sensor_noise``, ``command_latency``) by one
period at ``rate`` in real time (steady clock) and publishes ``joint_states`` with position,
velocity and effort, like ``joint_state_broadcaster``. No command for ``command_timeout``, or a
malformed one (wrong length, NaN/inf: ignored with a throttled warning): zero velocity, as a
safe driver holds. A MuJoCo step that goes unstable: zero velocity, the arm reset to the last
finite state, an error naming the parameters to change.

``time_mode: lockstep`` (with the controller in lockstep): each command advances the arm by one
model step dt and the joint_states of the next step are published stamped (k + 1) * dt, the
first (k = 0) until a command comes; nothing runs on the wall clock, so a run through the
physical arm is deterministic and as fast as the graph (equal to the headless
``simulate --set plant=mujoco`` run, a test).
"""
from __future__ import annotations

from ..plant.loop import plant_of
from ..plant.mujoco_arm import PlantConfig, PlantError
from .arm_driver import ArmDriver
from .entry import StartupError, run


class MujocoArmDriver(ArmDriver):
    def __init__(self):
        super().__init__('mujoco_arm_driver')
        self.plant_cfg = PlantConfig.from_settings(self.cfg)
        try:
            self.plant = plant_of(self.params, self.plant_cfg, self.period,
                                  q0=self.cfg['initial_positions'], joints=self.joints)
        except PlantError as exc:
            raise StartupError(str(exc)) from None
        self.start()
        self.get_logger().info(
            f'MuJoCo arm: joints {self.joints}, {self.cfg["rate"]} Hz, gain '
            f'{self.plant_cfg.actuator_gain} N m s/rad ({self.plant.bandwidth_hz:.1f} Hz '
            f'stretched), torque limit {self.plant_cfg.torque_limit} N m, latency '
            f'{self.plant_cfg.command_latency} s')

    def fill(self, stamp) -> None:
        """The joint_states message of the arm's state now (one measurement: one noise
        draw), stamped ``stamp``."""
        q, v, effort = self.plant.measured()
        self.msg.header.stamp = stamp
        self.msg.position, self.msg.velocity, self.msg.effort = list(q), list(v), list(effort)

    def advance(self, cmd, now_ns) -> bool:
        """One period of the arm under ``cmd``; False (zero velocity, the last finite state
        kept, a warning) when MuJoCo's step went unstable."""
        data = self.plant.data
        saved = data.qpos.copy(), data.qvel.copy()
        try:
            self.plant.step(cmd)
        except PlantError as exc:
            data.qpos[:], data.qvel[:] = saved
            self.cmd, self.last_cmd_ns = self.zero(), None
            self.warn('unstable', f'{exc}: commanding zero velocity', 5.0)
            return False
        return True


def main(args=None) -> int:
    return run('mujoco_arm_driver', MujocoArmDriver, args)


if __name__ == '__main__':
    raise SystemExit(main())
