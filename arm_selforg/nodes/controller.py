"""``controller``: the arm of Eq. (5) with its dissipation controller (its variant), for any
arm kind: the paper's planar arm or a serial chain from a URDF (its joints by their names,
:mod:`arm_selforg.graph.joints`).

Each step is one call of the core's :class:`~arm_selforg.core.stepper.Stepper` with the
targets of that step (taken in by :mod:`.controller_inputs`); :mod:`.arm_outputs` publishes
it (joint_states, hand, internals, or commands for an external arm). Also publishes ``/clock``
(sim time = step * dt; joint_states are then stamped k * dt for step k).

Time (:mod:`arm_selforg.graph.pacing`): ``lockstep`` takes step k as soon as the targets
stamped k * dt are in (bit-identical runs); ``realtime`` paces the steps on the steady clock.
External arm: the measured joint positions replace the integrated ones before each step; in real
time each joint_states message takes the next step at once (one step per message, paced to real
time), so the command answers it without waiting for a timer; stale or malformed joint_states
command zero velocity, with a throttled warning. In lockstep the step
also waits for the joint_states stamped k * dt (from a driver that steps on each command:
mujoco_arm_driver in lockstep), so runs through a physical arm are deterministic too.
"""
from __future__ import annotations

import time

import numpy as np
from rosgraph_msgs.msg import Clock

from ..core.params import ParameterError
from ..core.stepper import Stepper
from ..graph import topics as T
from ..graph.joints import joints_of
from ..graph.pacing import RealtimePacer
from .arm_outputs import ArmOutputs
from .clocks import dt_ns, stamp_ns, steady_clock
from .controller_inputs import ControllerInputs
from .entry import run
from .executor import realtime_scheduling
from .qos import history_depth, qos_stream
from .suite_node import SuiteNode

CLOCK_EVERY = 10
"""Lockstep publishes /clock every this many steps and whenever it waits for targets."""
EXTERNAL_WATCH_S = 0.05
"""External arm in real time: how often (s) the controller checks for stale joint_states (at
most half of joint_states_timeout); its steps come with the joint_states themselves."""
START_SETTLE_S = 0.5
"""Lockstep starts once its readers have been there and matched on every topic for this long
(s): a recorder subscribes to each topic on its own discovery (every 0.1 s), so the topics of
one reader can match a few steps apart; without it the first steps of joint_states went to
no one (8 of 1500 seen)."""
TRIAL_STEPS = 1000
"""A live model change is tried first on a copy of the arm for this many steps (10 s at the
paper's dt), the objects held where they are: refused if the numbers go non-finite."""


class Controller(SuiteNode):
    def __init__(self):
        super().__init__('controller')
        cfg, prm = self.cfg, self.params
        self.lockstep = cfg['time_mode'] == 'lockstep'
        self.external = cfg['arm_interface'] == 'external'
        if cfg['sched_priority'] > 0:
            realtime_scheduling(self, cfg['sched_priority'])
        self.arm = Stepper(prm)
        self.arm.warm_up()
        self.joints = joints_of(prm)
        self.nq = self.joints.n
        self.dt_ns = dt_ns(prm.dt)
        self.steady = steady_clock()
        self.inputs = ControllerInputs(self, self.run_lockstep)
        # lockstep loses no step: a slow reader (metrics, the recorder) holds the arm back;
        # real time keeps STALL_S seconds for a reader that stalls (history_depth)
        steps_per_s = cfg['real_time_factor'] / prm.dt
        self.out = ArmOutputs(self, lossless=self.lockstep, external=self.external,
                              arm=self.joints, order=self.joints.order(cfg['joints']),
                              state_names=self.arm.state_names,
                              n_targets=prm.n_targets, rate_hz=steps_per_s)
        self.pub_clock = self.create_publisher(
            Clock, T.TOPIC_CLOCK, qos_stream(history_depth(steps_per_s))) \
            if cfg['publish_clock'] else None
        self.clock_msg = Clock()
        self.clock_step = -1            # the step of the last /clock published
        self.last_objects = None        # the objects of the last step (a change's trial)
        self.zero_v = np.zeros(prm.n_targets)    # object velocity of an external arm (m/s)
        self.resume = True              # external: the next measurement re-anchors the pacer
        self.held = 0
        """External arm: joint_states answered with the command already sent, no step (a
        whole step ahead of real time)."""
        self.started = self.finished = False
        self.ready_since = None         # lockstep: since when the readers are all there
        self.progress_mark = -1
        if self.lockstep:
            self.create_timer(0.05, self.lockstep_watchdog, clock=self.steady)
        else:
            self._start_timer()
        self.get_logger().info(f'variant {prm.variant}, {prm.integrator}, dt {prm.dt} s, '
                               f'{prm.n_targets} objects, {cfg["time_mode"]}, arm_interface '
                               f'{cfg["arm_interface"]}, arm {prm.arm}: joints '
                               f'{", ".join(self.joints.names)}')

    def check_change(self, params, cfg):
        """Refuse a model change under which the arm's next TRIAL_STEPS steps, from its state
        now, give non-finite numbers: the arm would stall (every step kept its state)."""
        if params is self.params or self.last_objects is None:
            return
        changed = sorted(k for k in params if params[k] != self.params[k])
        broke = self.arm.trial(params, TRIAL_STEPS, *self.last_objects)
        if broke is not None:
            shown = ', '.join(f'{k} = {params[k]!r}' for k in changed)
            raise ParameterError(
                f'parameter change {shown} refused: from the arm\'s state now, step '
                f'{broke + 1} of a trial of {TRIAL_STEPS} gave non-finite numbers (the arm '
                'would stall); the arm keeps its parameters')

    def on_parameters_changed(self, names):
        self.arm.set_params(self.params)
        if 'max_steps' in names:
            self.finished = False
            self.run_lockstep()

    def _limit_reached(self) -> bool:
        m = self.cfg['max_steps']
        if m and self.arm.step >= m:
            if not self.finished:
                self.finished = True
                self.get_logger().info(f'max_steps {m} reached; stepping stops')
            return True
        return False

    # --- stepping -----------------------------------------------------------------------------
    def _stamp(self, step):
        if self.pub_clock is not None:
            return stamp_ns(step * self.dt_ns)
        return self.get_clock().now().to_msg()

    def publish_clock(self, step):
        if self.pub_clock is not None:
            self.clock_msg.clock = stamp_ns(step * self.dt_ns)
            self.pub_clock.publish(self.clock_msg)
            self.clock_step = step

    def do_step(self, tx, ty, vx, vy) -> bool:
        arm, k = self.arm, self.arm.step
        wanted = self.out.wanted()      # what has readers: only that is computed and sent
        q = arm.arm[:self.nq].tolist()
        state = arm.state.copy() if wanted[2] else None
        self.last_objects = (tx, ty, vx, vy)
        obs = arm.advance(tx, ty, vx, vy)   # with the hand and joint speeds at its start
        if obs is None:
            self.warn('non-finite', f'step {k} gave non-finite numbers: state kept, the arm '
                      'stands until the parameters give finite numbers again')
            return False
        if obs.runaway:
            self.warn('runaway', f'step {k}: f = {obs.f:.4g} 1/s is below the stability limit '
                      f'{obs.f_limit:.4g} 1/s of the scheme: the arm jitters (runaway, '
                      'arm_selforg.core.stability)', 10.0)
        stamped = any(wanted)       # a reader of a stamped topic (commands carry none)
        if stamped or self.external:
            rates = obs.joint_speeds if wanted[0] or self.external else None
            hand = obs.hand if wanted[1] or wanted[2] else None
            stamp = self._stamp(k) if stamped else None
            self.out.publish(stamp, k, q, rates, hand, obs, state, self.params, wanted)
        return True

    def lockstep_watchdog(self):
        if not self.started:
            now = time.monotonic()
            if not (self.out.readers() >= self.cfg['wait_for_subscribers'] and
                    self.out.all_matched()):
                self.ready_since = None
            elif self.ready_since is None:
                self.ready_since = now
            elif now - self.ready_since >= START_SETTLE_S:
                self.started = True
                self.get_logger().info('lockstep starts')
                self.run_lockstep()
            return
        if not self._limit_reached() and self.progress_mark == self.arm.step:
            self.publish_clock(self.arm.step)   # nudge the targets node
        self.progress_mark = self.arm.step

    def run_lockstep(self):
        """Take every step whose inputs are in: those of the targets messages delivered so far
        too (:meth:`ControllerInputs.take_pending`), then tell /clock where the arm waits."""
        if not (self.started and self.lockstep):
            return
        inputs = self.inputs
        while not self._limit_reached():
            k = self.arm.step
            if not inputs.queue.ready(k):
                inputs.take_pending(k)
            if not (inputs.queue.ready(k) and (not self.external or inputs.by_step.ready(k))):
                break
            if self.external:
                self.arm.arm[:self.nq] = inputs.by_step.take(k)
            if not self.do_step(*inputs.queue.take(k)):
                return
            if self.arm.step % CLOCK_EVERY == 0:
                self.publish_clock(self.arm.step)
        # waiting for the next inputs (or done): say where we are, unless the targets node was
        # seen publishing farther ahead of our /clock than the clock of every CLOCK_EVERY
        # steps needs (its lockstep_window): then this /clock would only wake it and metrics
        if self.clock_step != self.arm.step and (
                self.inputs.ahead_seen <= CLOCK_EVERY + 1 or self._limit_reached()):
            self.publish_clock(self.arm.step)

    def _start_timer(self):
        period = max(self.params.dt / self.cfg['real_time_factor'], 0.001)
        self.pacer = RealtimePacer(self.params.dt, self.cfg['real_time_factor'], period,
                                   max_burst=1 if self.external else 10)
        # an external arm steps on its joint_states (on_measurement); the timer only watches
        # for stale ones (and commands zero velocity then)
        watch = max(period, min(EXTERNAL_WATCH_S, self.cfg['joint_states_timeout'] / 2))
        self.timer = self.create_timer(watch if self.external else period, self.on_timer,
                                       clock=self.steady)

    def on_timer(self):
        now = time.monotonic_ns()       # the steady clock (CLOCK_MONOTONIC), without rclpy
        if self._limit_reached():
            return
        if self.external:
            return self.external_watch(now)
        objects = self.inputs.targets.get()
        if objects is None:
            self.warn('waiting', 'waiting for targets', 5.0)
            self.pacer.reanchor(now, self.arm.step)
            return self.publish_clock(self.arm.step)
        skipped = self.pacer.skipped
        for _ in range(self.pacer.due(now, self.arm.step)):
            if self._limit_reached() or not self.do_step(*objects):
                break
            self.publish_clock(self.arm.step)
        if self.pacer.skipped > skipped:
            self.warn('behind', f'cannot keep up with real time: resynced, '
                      f'{self.pacer.skipped} steps skipped so far', 5.0)

    def external_watch(self, now):
        """External arm in real time: zero velocity while its joint_states are stale or
        missing or no targets came yet."""
        why = self.inputs.measured.why_not(now, self.cfg['joint_states_timeout'])
        if why or self.inputs.targets.get() is None:
            self.warn('zero velocity', f'{why or "no targets yet"}: commanding zero velocity')
            self.out.command_zero()
            self.resume = True

    def on_measurement(self, now):
        """External arm in real time: a good joint_states message came at steady ``now`` (ns).
        The arm takes its next step at once with the measured angles and sends the command,
        unless it is a whole step ahead of real time (:meth:`RealtimePacer.may_step`): then
        the command already sent goes again (held), so that every joint_states is answered,
        as a ros2_control controller writes a command after each read. The measurements pace
        the arm (one step per message at most; a driver slower than 1 / dt slows the model,
        counted as skipped steps)."""
        if self._limit_reached() or self.lockstep:
            return
        objects = self.inputs.targets.get()
        if objects is None:
            return                      # the watch commands zero velocity
        if self.resume:                 # after zero velocity: real time from this message
            self.pacer.reanchor(now, self.arm.step)
            self.resume = False
        if not self.pacer.may_step(now, self.arm.step):
            self.held += 1
            self.out.command_hold()
            return
        self.arm.arm[:self.nq] = self.inputs.measured.q
        if self.do_step(objects[0], objects[1], self.zero_v, self.zero_v):
            self.publish_clock(self.arm.step)

    def on_shutdown(self):
        """The limits' account of the run, one line: steps that started in a limit zone (the
        model's limits, core/arms) and commands the last guard clamped (an external arm)."""
        steps = self.arm.step
        share = f' ({self.arm.limit_steps / steps:.1%})' if steps else ''
        clamps = f', {self.out.clamps} commands clamped at the URDF\'s limits by the last ' \
            f'guard, {self.held} joint_states answered with the held command (a whole step ' \
            'ahead of real time)' if self.external else ''
        print(f'controller: {steps} steps, {self.arm.limit_steps} started in a limit '
              f'zone{share}{clamps}', flush=True)


def main(args=None) -> int:
    return run('controller', Controller, args)


if __name__ == '__main__':
    raise SystemExit(main())
