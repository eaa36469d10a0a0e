"""``mujoco_arm_driver``: a physical arm in MuJoCo that speaks what a ros2_control arm speaks.

Subscribes ``forward_velocity_controller/commands`` (std_msgs/Float64MultiArray, one velocity
per joint in ``joints`` order, rad/s), advances the MuJoCo arm of ``urdf/arm.urdf``
(:mod:`arm_selforg.plant.mujoco_arm`: velocity actuators with ``actuator_gain`` and
``torque_limit``, joint damping and friction, ``sensor_noise``, ``command_latency``) by one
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

from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

from ..graph import topics as T
from ..graph.inputs import InputError, joint_command
from ..plant.mujoco_arm import MujocoArm, PlantConfig, PlantError
from . import base


class MujocoArmDriver(base.SuiteNode):
    def __init__(self):
        super().__init__('mujoco_arm_driver')
        self.joints = list(self.cfg['joints'])
        self.lockstep = self.cfg['time_mode'] == 'lockstep'
        self.period = self.params.dt if self.lockstep else 1.0 / self.cfg['rate']
        self.plant_cfg = PlantConfig.from_settings(self.cfg)
        try:
            self.plant = MujocoArm(self.plant_cfg, self.cfg['initial_positions'], self.period,
                                   seed=self.params.seed)
        except PlantError as exc:
            raise base.StartupError(str(exc)) from None
        self.cmd = [0.0] * len(self.joints)
        self.steady = base.steady_clock()
        self.last_cmd_ns = None
        qos = base.qos_lossless() if self.lockstep else base.qos_stream(10)
        self.pub = self.create_publisher(JointState, T.TOPIC_JOINT_STATES, qos if self.lockstep
                                         else base.qos_stream(base.history_depth(self.cfg['rate'])))
        self.create_subscription(Float64MultiArray, T.TOPIC_COMMANDS, self.on_command, qos)
        self.msg = JointState(name=self.joints)
        self.k = 0
        if self.lockstep:
            self.dt_ns = base.dt_ns(self.params.dt)
            self.fill(base.stamp_ns(0))
            self.create_timer(0.2, self.offer_first, clock=self.steady)
        else:
            self.create_timer(self.period, self.on_timer, clock=self.steady)
        self.get_logger().info(
            f'MuJoCo arm: joints {self.joints}, {self.cfg["rate"]} Hz, gain '
            f'{self.plant_cfg.actuator_gain} N m s/rad ({self.plant.bandwidth_hz:.1f} Hz '
            f'stretched), torque limit {self.plant_cfg.torque_limit} N m, latency '
            f'{self.plant_cfg.command_latency} s')

    def on_command(self, msg):
        try:
            self.cmd = joint_command(msg.data, self.joints)
        except InputError as exc:
            return self.warn(exc.key, str(exc))
        self.last_cmd_ns = self.steady.now().nanoseconds
        if self.lockstep:         # one command, one step: the state of step k + 1 follows
            self.advance(self.cmd)
            self.k += 1
            self.fill(base.stamp_ns(self.k * self.dt_ns))
            self.publish_waiting(self.pub, self.msg)

    def offer_first(self):
        """Lockstep: the state of step 0 until the first command (the controller may join
        late; it ignores repeats)."""
        if self.k == 0:
            self.publish_waiting(self.pub, self.msg)

    def fill(self, stamp) -> None:
        """The joint_states message of the arm's state now (one measurement: one noise
        draw), stamped ``stamp``."""
        q, v, effort = self.plant.measured()
        self.msg.header.stamp = stamp
        self.msg.position, self.msg.velocity, self.msg.effort = list(q), list(v), list(effort)

    def advance(self, cmd) -> bool:
        """One period of the arm under ``cmd``; False (zero velocity, the last finite state
        kept, a warning) when MuJoCo's step went unstable."""
        data = self.plant.data
        saved = data.qpos.copy(), data.qvel.copy()
        try:
            self.plant.step(cmd)
        except PlantError as exc:
            data.qpos[:], data.qvel[:] = saved
            self.cmd, self.last_cmd_ns = [0.0, 0.0], None
            self.warn('unstable', f'{exc}: commanding zero velocity', 5.0)
            return False
        return True

    def on_timer(self):
        now = self.steady.now().nanoseconds
        stale = self.last_cmd_ns is None or \
            now - self.last_cmd_ns > self.cfg['command_timeout'] * 1e9
        if stale and self.last_cmd_ns is not None:
            self.warn('stale', f'no command for {self.cfg["command_timeout"]} s: holding zero '
                      'velocity', 5.0)
        if self.advance([0.0, 0.0] if stale else self.cmd):
            self.fill(self.get_clock().now().to_msg())
            self.pub.publish(self.msg)


def main(args=None) -> int:
    return base.run('mujoco_arm_driver', MujocoArmDriver, args)


if __name__ == '__main__':
    raise SystemExit(main())
