"""``controller``: the arm of Eq. (5) with its dissipation controller (ED / TP / AT / DT).

Each step is one call of the core's :func:`~arm_selforg.core.model.step_arm` with the targets
of that step. Publishes (topic names in :mod:`arm_selforg.topics`):

* ``joint_states`` (``arm_interface: simulated``): names ``joints`` (shoulder, elbow),
  position = (alpha, pi - beta) rad, velocity = (T(v_alpha), -T(v_beta)) rad/s: the state at the
  start of step k, stamped k * dt when the controller owns ``/clock``;
* ``hand`` (PointStamped, base_link) and ``controller/internals`` (Float64MultiArray in
  ``INTERNALS_FIELDS`` order, then R_i; ``layout.dim[0].label`` names them): everything
  Eq. (9) needs, so that metrics can be recomputed from a bag;
* ``/clock`` (``publish_clock``): sim time = step * dt, published after each step;
* ``forward_velocity_controller/commands`` (``arm_interface: external``): the joint
  velocities (T(v_alpha), -T(v_beta)) of the step, in ``joints`` order.

Time (docs/CHOICES.md, Nodes): in ``lockstep`` the controller owns the clock: it takes step k
as soon as the targets stamped k * dt are in (the targets node publishes ahead of ``/clock``),
so the same seed and YAML give a bit-identical stream. In ``realtime`` a steady timer keeps
step * dt = wall time * real_time_factor, using the latest targets.

External arm: the measured joint positions replace the integrated angles at every step; stale
(older than ``joint_states_timeout``) or malformed joint_states stop the model and command zero
velocity, with a throttled warning.
"""
from __future__ import annotations

import math
from array import array

import numpy as np

from ..core.engine import initial_dissipation_state
from ..core.model import (DT_VARIANT, INTEGRATOR_CODE, KAPPA_V, L1, L2, S_V, VARIANT_CODE,
                          hand_position, is_following, parameter_vector, squash, step_arm,
                          step_bias)
from ..topics import (BASE_FRAME, INTERNALS_FIELDS, TOPIC_CLOCK, TOPIC_COMMANDS, TOPIC_HAND,
                      TOPIC_INTERNALS, TOPIC_JOINT_STATES, TOPIC_TARGETS,
                      angles_from_joint_positions, joint_positions_from_angles)
from . import common
from .specs import CONTROLLER_SPECS

LIVE = ('U_m', 'E_t_over_U_m', 'kappa_R', 's_R', 'kappa_v', 's_v', 'mu_U_m', 'tau_f', 'tau_T',
        'tau_theta', 'f_0', 'tau_b_up', 'tau_b_down', 'b_max', 'b_weights', 'integrator',
        'v_tar_max', 'real_time_factor', 'joint_states_timeout', 'wait_for_subscribers',
        'max_steps')
"""Parameters a running controller takes on its next step; all others are read-only."""

LOCKSTEP_CLOCK_EVERY = 10
"""Lockstep publishes /clock every this many steps and whenever it waits for targets."""


class ArmSim:
    """One arm advanced step by step by the core (no ROS): state, dissipation state, biases."""

    def __init__(self, params):
        n = params.n_targets
        self.arm = np.array([params.alpha0, params.beta0, params.v_alpha0, params.v_beta0])
        self.diss = np.array(initial_dissipation_state(params), dtype=float)
        self.bias = np.zeros(n)
        self.t2, self.pre, self.sx, self.sy = (np.empty(n) for _ in range(4))
        self.step = 0
        self.set_params(params)

    def set_params(self, params) -> None:
        self.params = params
        self.p = parameter_vector(params)
        self.variant = VARIANT_CODE[params.variant]
        self.method = INTEGRATOR_CODE[params.integrator]
        self.weights = np.array(params.b_weights or [1.0] * params.n_targets, dtype=float)

    def joint_speeds(self) -> tuple[float, float]:
        """(d alpha/dt, d beta/dt) = (T(v_alpha), T(v_beta)) in rad/s, Eq. (5)."""
        p = self.p
        return (squash(self.arm[2], p[KAPPA_V], p[S_V]), squash(self.arm[3], p[KAPPA_V], p[S_V]))

    def hand(self) -> tuple[float, float]:
        return hand_position(self.arm[0], self.arm[1], self.p[L1], self.p[L2])

    def advance(self, tx, ty, vx, vy):
        """One step; returns (U, f, |v_arm|, nearest) at its start, or None (state kept) when
        the step would leave finite numbers."""
        arm, diss, bias = self.arm.copy(), self.diss.copy(), self.bias.copy()
        u, f, speed, nearest = step_arm(self.variant, self.method, self.arm, self.diss, tx, ty,
                                        vx, vy, self.bias, self.p, self.t2, self.pre, self.sx,
                                        self.sy)
        if self.variant == DT_VARIANT:
            step_bias(self.bias, self.weights, is_following(u, f, speed, self.p), nearest,
                      self.p)
        if not (np.isfinite(self.arm).all() and np.isfinite(self.diss).all() and
                np.isfinite(self.bias).all() and math.isfinite(u) and math.isfinite(f) and
                math.isfinite(speed)):
            self.arm, self.diss, self.bias = arm, diss, bias
            return None
        self.step += 1
        return u, f, speed, int(nearest)


def make_node():
    from geometry_msgs.msg import PointStamped
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Float64MultiArray, MultiArrayDimension
    from geometry_msgs.msg import PoseArray

    base = common.selforg_node()

    class Controller(base):
        def __init__(self):
            super().__init__('controller', CONTROLLER_SPECS, live=LIVE)
            cfg, prm = self.cfg, self.params
            self.lockstep = cfg['time_mode'] == 'lockstep'
            self.external = cfg['arm_interface'] == 'external'
            if self.lockstep and self.external:
                raise common.StartupError("parameter 'time_mode' = 'lockstep' needs "
                                          "'arm_interface' = 'simulated' (a driver runs in "
                                          "real time)")
            if self.lockstep and not cfg['publish_clock']:
                raise common.StartupError("parameter 'time_mode' = 'lockstep' needs "
                                          "'publish_clock' = true (the controller owns /clock)")
            if len(cfg['joints']) != 2:
                raise common.StartupError(f"parameter 'joints' = {cfg['joints']!r}: allowed "
                                          "exactly two names (shoulder, elbow)")
            if cfg['sched_priority'] > 0:
                self._realtime_scheduling(cfg['sched_priority'])
            self.n = prm.n_targets
            self.sim = ArmSim(prm)
            self.dt_ns = common.dt_ns(prm.dt)
            self.steady = common.steady_clock()
            depth = 1000 if self.lockstep else 100
            # targets: lockstep buffer by step, realtime the latest
            self.buf: dict[int, tuple] = {}
            self.latest = None          # (tx, ty, stamp_ns)
            self.prev_targets = None
            self.create_subscription(PoseArray, TOPIC_TARGETS, self.on_targets,
                                     common.qos_latched(1000))
            self.pub_js = None
            if not self.external:
                self.pub_js = self.create_publisher(JointState, TOPIC_JOINT_STATES,
                                                    common.qos_stream(depth))
            self.pub_hand = self.create_publisher(PointStamped, TOPIC_HAND,
                                                  common.qos_stream(depth))
            self.pub_int = self.create_publisher(Float64MultiArray, TOPIC_INTERNALS,
                                                 common.qos_stream(depth))
            self.pub_clock = self.create_publisher(Clock, TOPIC_CLOCK, common.qos_stream(10)) \
                if cfg['publish_clock'] else None
            self.pub_cmd = None
            self.measured = None        # (alpha, beta, steady ns) of the last good joint_states
            self.last_js_stamp = -1
            if self.external:
                self.pub_cmd = self.create_publisher(Float64MultiArray, TOPIC_COMMANDS,
                                                     common.qos_stream(10))
                self.create_subscription(JointState, TOPIC_JOINT_STATES, self.on_joint_states,
                                         common.qos_stream(10))
            # reusable messages
            self.js = JointState()
            self.js.name = list(cfg['joints'])
            self.hand_msg = PointStamped()
            self.hand_msg.header.frame_id = BASE_FRAME
            self.int_msg = Float64MultiArray()
            labels = list(INTERNALS_FIELDS) + [f'R_{i}' for i in range(self.n)]
            self.int_msg.layout.dim = [MultiArrayDimension(label=','.join(labels),
                                                           size=len(labels), stride=len(labels))]
            self.cmd_msg = Float64MultiArray()
            self.clock_msg = Clock()
            self.started = False
            self.finished = False
            self.progress_mark = -1
            self.timer = None
            if self.lockstep:
                self.create_timer(0.05, self.lockstep_watchdog, clock=self.steady)
            else:
                self._start_timer()
            self.get_logger().info(
                f'variant {prm.variant}, {prm.integrator}, dt {prm.dt} s, {self.n} objects, '
                f'{cfg["time_mode"]}, arm_interface {cfg["arm_interface"]}')

        def _realtime_scheduling(self, priority):
            """SCHED_FIFO for every thread of the process (DDS threads exist already; the
            executor's are created later and inherit it)."""
            import os
            try:
                for tid in os.listdir('/proc/self/task'):
                    os.sched_setscheduler(int(tid), os.SCHED_FIFO, os.sched_param(priority))
                self.get_logger().info(f'SCHED_FIFO priority {priority}')
            except (OSError, AttributeError) as exc:
                self.get_logger().warning(f'sched_priority {priority} not applied: {exc}')

        # --- parameters -------------------------------------------------------------------

        def on_parameters_changed(self, names):
            self.sim.set_params(self.params)
            if 'real_time_factor' in names and not self.lockstep:
                self._start_timer()
            if 'max_steps' in names:
                self.finished = False
                if self.lockstep:
                    self.run_lockstep()

        def _limit_reached(self) -> bool:
            m = self.cfg['max_steps']
            if m and self.sim.step >= m:
                if not self.finished:
                    self.finished = True
                    self.get_logger().info(f'max_steps {m} reached; stepping stops')
                return True
            return False

        # --- inputs -------------------------------------------------------------------------
        def on_targets(self, msg):
            if len(msg.poses) != self.n:
                self.get_logger().warning(
                    f'targets with {len(msg.poses)} poses ignored: expected n_targets = '
                    f'{self.n}', throttle_duration_sec=2.0)
                return
            tx = np.array([p.position.x for p in msg.poses])
            ty = np.array([p.position.y for p in msg.poses])
            if not (np.isfinite(tx).all() and np.isfinite(ty).all()):
                self.get_logger().warning('targets with NaN/inf positions ignored',
                                          throttle_duration_sec=2.0)
                return
            r = np.hypot(tx, ty)
            if (r > self.params.r_area + self.params.L).any():
                self.get_logger().warning(
                    f'targets out of the workspace (|m| up to {r.max():.3g} m, reach '
                    f'{self.params.L:.3g} m): used, the arm cannot reach them',
                    throttle_duration_sec=5.0)
            ns = common.ns_of(msg.header.stamp)
            if self.lockstep:
                step, rest = divmod(ns, self.dt_ns)
                if rest:
                    self.get_logger().warning(f'targets stamped {ns} ns, not a multiple of dt: '
                                              'ignored', throttle_duration_sec=2.0)
                    return
                if step >= self.sim.step:
                    self.buf[step] = (tx, ty)
                    self.run_lockstep()
                return
            if self.latest is not None and ns < self.latest[2]:
                self.get_logger().warning('targets stamp jumped back; velocity estimate reset',
                                          throttle_duration_sec=2.0)
                self.prev_targets = None
            else:
                self.prev_targets = self.latest
            self.latest = (tx, ty, ns)

        def on_joint_states(self, msg):
            names = self.cfg['joints']
            try:
                idx = [list(msg.name).index(j) for j in names]
            except ValueError:
                self.get_logger().warning(
                    f'joint_states without joints {names} (got {list(msg.name)}): ignored',
                    throttle_duration_sec=2.0)
                self.measured = None    # malformed: zero velocity until a good one arrives
                return
            if len(msg.position) != len(msg.name):
                self.get_logger().warning(
                    f'joint_states with {len(msg.name)} names but {len(msg.position)} '
                    'positions: ignored', throttle_duration_sec=2.0)
                self.measured = None
                return
            q = [msg.position[i] for i in idx]
            if not common.all_finite(q):
                self.get_logger().warning('joint_states with NaN/inf positions: ignored',
                                          throttle_duration_sec=2.0)
                self.measured = None
                return
            ns = common.ns_of(msg.header.stamp)
            if ns < self.last_js_stamp:
                self.get_logger().warning('joint_states stamp jumped back: ignored',
                                          throttle_duration_sec=2.0)
                self.measured = None
                return
            self.last_js_stamp = ns
            a, b = angles_from_joint_positions(q[0], q[1])
            self.measured = (a, b, self.steady.now().nanoseconds)

        # --- stepping -----------------------------------------------------------------------
        def _stamp(self, step):
            if self.pub_clock is not None:
                return common.stamp_ns(step * self.dt_ns)
            return self.get_clock().now().to_msg()

        def publish_clock(self, step):
            if self.pub_clock is not None:
                self.clock_msg.clock = common.stamp_ns(step * self.dt_ns)
                self.pub_clock.publish(self.clock_msg)

        def do_step(self, tx, ty, vx, vy) -> bool:
            sim = self.sim
            k = sim.step
            a, b, va, vb = (float(v) for v in sim.arm)
            d0, d1 = float(sim.diss[0]), float(sim.diss[1])
            wa, wb = sim.joint_speeds()
            rx, ry = sim.hand()
            obs = sim.advance(tx, ty, vx, vy)
            if obs is None:
                self.get_logger().warning(f'step {k} gave non-finite numbers: state kept',
                                          throttle_duration_sec=2.0)
                return False
            u, f, speed, nearest = obs
            stamp = self._stamp(k)
            if self.pub_js is not None:
                self.js.header.stamp = stamp
                self.js.position = joint_positions_from_angles(a, b)
                self.js.velocity = (wa, -wb)
                self.pub_js.publish(self.js)
            if self.pub_cmd is not None:
                self.cmd_msg.data = array('d', (wa, -wb))
                self.pub_cmd.publish(self.cmd_msg)
            self.hand_msg.header.stamp = stamp
            self.hand_msg.point.x, self.hand_msg.point.y = rx, ry
            self.pub_hand.publish(self.hand_msg)
            dist = np.hypot(rx - tx, ry - ty)
            self.int_msg.data = array('d', (stamp.sec + stamp.nanosec * 1e-9, k, u, f, speed,
                                            d0, d1, nearest, *dist))
            self.pub_int.publish(self.int_msg)
            return True

        # lockstep
        def lockstep_watchdog(self):
            if not self.started:
                if self.pub_int.get_subscription_count() >= self.cfg['wait_for_subscribers']:
                    self.started = True
                    self.get_logger().info('lockstep starts')
                    self.publish_clock(self.sim.step)
                    self.run_lockstep()
                return
            if self._limit_reached():
                return
            if self.progress_mark == self.sim.step:
                self.publish_clock(self.sim.step)   # nudge the targets node
            self.progress_mark = self.sim.step

        def run_lockstep(self):
            if not self.started:
                return
            zero = np.zeros(self.n)
            while self.sim.step in self.buf and not self._limit_reached():
                k = self.sim.step
                tx, ty = self.buf.pop(k)
                if self.prev_targets is not None and self.prev_targets[2] == k - 1:
                    h = self.params.dt
                    vx, vy = (tx - self.prev_targets[0]) / h, (ty - self.prev_targets[1]) / h
                else:
                    vx, vy = zero, zero
                if not self.do_step(tx, ty, vx, vy):
                    return
                self.prev_targets = (tx, ty, k)
                if self.sim.step % LOCKSTEP_CLOCK_EVERY == 0:
                    self.publish_clock(self.sim.step)
            self.publish_clock(self.sim.step)   # waiting for the next targets: say where we are

        # realtime (simulated or external)
        def _start_timer(self):
            if self.timer is not None:
                self.destroy_timer(self.timer)
            self.anchor = (self.steady.now().nanoseconds, self.sim.step)
            period = max(self.params.dt / self.cfg['real_time_factor'], 0.001)
            self.timer = self.create_timer(period, self.on_timer, clock=self.steady)

        def _reanchor(self):
            self.anchor = (self.steady.now().nanoseconds, self.sim.step)

        def on_timer(self):
            now = self.steady.now().nanoseconds
            if self._limit_reached():
                return
            if self.external:
                self.external_tick(now)
                return
            if self.latest is None:
                self.get_logger().warning('waiting for targets', throttle_duration_sec=5.0)
                self._reanchor()
                self.publish_clock(self.sim.step)
                return
            t0, k0 = self.anchor
            due = k0 + int((now - t0) * 1e-9 * self.cfg['real_time_factor'] / self.params.dt)
            if due - self.sim.step > 1000:
                self.get_logger().warning('controller cannot keep up with real time; resyncing',
                                          throttle_duration_sec=5.0)
                self._reanchor()
                due = self.sim.step + 1
            tx, ty, ns = self.latest
            vx = vy = np.zeros(self.n)
            if self.prev_targets is not None and ns > self.prev_targets[2]:
                span = (ns - self.prev_targets[2]) * 1e-9
                vx, vy = (tx - self.prev_targets[0]) / span, (ty - self.prev_targets[1]) / span
            while self.sim.step < due and not self._limit_reached():
                if not self.do_step(tx, ty, vx, vy):
                    break
                self.publish_clock(self.sim.step)

        def external_tick(self, now):
            timeout_ns = self.cfg['joint_states_timeout'] * 1e9
            fresh = self.measured is not None and now - self.measured[2] <= timeout_ns
            if not fresh or self.latest is None:
                why = 'no targets yet' if fresh else (
                    'no valid joint_states' if self.measured is None else
                    f'joint_states stale (> {self.cfg["joint_states_timeout"]} s)')
                self.get_logger().warning(f'{why}: commanding zero velocity',
                                          throttle_duration_sec=2.0)
                self.cmd_msg.data = array('d', (0.0, 0.0))
                self.pub_cmd.publish(self.cmd_msg)
                self._reanchor()
                return
            t0, k0 = self.anchor
            due = k0 + int((now - t0) * 1e-9 * self.cfg['real_time_factor'] / self.params.dt)
            if due <= self.sim.step:
                return
            if due - self.sim.step > 1:   # a real arm cannot be stepped twice: resync
                self._reanchor()
            self.sim.arm[0], self.sim.arm[1] = self.measured[0], self.measured[1]
            tx, ty, _ = self.latest
            zero = np.zeros(self.n)
            if self.do_step(tx, ty, zero, zero):
                self.publish_clock(self.sim.step)

    return Controller()


def main(args=None) -> int:
    return common.run('controller', make_node, args)


if __name__ == '__main__':
    raise SystemExit(main())
