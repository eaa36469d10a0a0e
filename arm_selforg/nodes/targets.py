"""``targets``: the moving objects (M-PV / M-CV / fixed) as ``geometry_msgs/PoseArray``.

Publishes ``targets`` (PoseArray in ``base_link``, stamped, one pose per object, orientation
identity) and ``targets/markers`` (MarkerArray spheres, at ``marker_rate`` in simulated time).
The motion is the core's :func:`~arm_selforg.core.objects.move_objects`, random numbers drawn
in order from ``numpy.random.Generator(PCG64(seed))`` exactly as the ensemble engine does.

* ``time_mode: lockstep``: the targets of step k are stamped k * dt and published, up to
  ``lockstep_window`` steps ahead of the latest ``/clock`` (the objects do not depend on the
  arm), reliable and transient-local so that a late subscriber gets them.
* ``time_mode: realtime``: a steady timer advances 1/dt steps per second times
  ``real_time_factor``; stamps come from the node clock (``/clock`` with use_sim_time).
"""
from __future__ import annotations

import numpy as np

from ..core.model import MOTION_CODE, parameter_vector
from ..core.objects import DRAWS_PER_SEGMENT, initial_objects, move_objects
from ..topics import BASE_FRAME, TOPIC_CLOCK, TOPIC_TARGET_MARKERS, TOPIC_TARGETS
from . import common
from .specs import TARGETS_SPECS

RAND_BLOCK = 4096
LIVE = ('v_max', 't_max', 'r_area', 'real_time_factor', 'marker_rate')


class TargetsSim:
    """The objects of one run, advanced one step at a time (the core's functions)."""

    def __init__(self, params):
        self.gen = np.random.Generator(np.random.PCG64(params.seed))
        self.tx, self.ty, self.vx, self.vy, self.left = initial_objects(params, self.gen)
        self.rand = self.gen.random(RAND_BLOCK)
        self.cursor = 0
        self.step = 0
        self.set_params(params)

    def set_params(self, params) -> None:
        self.params = params
        self.p = parameter_vector(params)
        self.motion = MOTION_CODE[params.target_motion]

    def advance(self) -> None:
        need = DRAWS_PER_SEGMENT * self.tx.shape[0]
        if self.cursor + need > self.rand.shape[0]:
            # keep the unread numbers, append fresh ones: the generator's stream order
            rest = self.rand.shape[0] - self.cursor
            self.rand[:rest] = self.rand[self.cursor:]
            self.rand[rest:] = self.gen.random(self.cursor)
            self.cursor = 0
        self.cursor = int(move_objects(self.tx, self.ty, self.vx, self.vy, self.left,
                                       self.motion, self.p, self.rand, self.cursor))
        self.step += 1


def make_node():
    from geometry_msgs.msg import Pose, PoseArray
    from rosgraph_msgs.msg import Clock
    from visualization_msgs.msg import Marker, MarkerArray

    base = common.selforg_node()

    class Targets(base):
        def __init__(self):
            super().__init__('targets', TARGETS_SPECS, live=LIVE)
            self.sim = TargetsSim(self.params)
            self.dt_ns = common.dt_ns(self.params.dt)
            self.lockstep = self.cfg['time_mode'] == 'lockstep'
            window = self.cfg['lockstep_window']
            depth = 2 * window + 10 if self.lockstep else 1
            self.pub = self.create_publisher(PoseArray, TOPIC_TARGETS,
                                             common.qos_latched(depth))
            self.pub_markers = self.create_publisher(MarkerArray, TOPIC_TARGET_MARKERS,
                                                     common.qos_latched(1))
            self.msg = PoseArray()
            self.msg.header.frame_id = BASE_FRAME
            self.msg.poses = [Pose() for _ in range(self.params.n_targets)]
            for pose in self.msg.poses:
                pose.orientation.w = 1.0
            self._marker_every()
            self.timer = None
            if self.lockstep:
                self.clock_step = -1
                self.create_subscription(Clock, TOPIC_CLOCK, self.on_clock,
                                         common.qos_stream(100))
            else:
                self._start_timer()
            self.get_logger().info(
                f'{self.params.n_targets} objects, {self.params.target_motion}, seed '
                f'{self.params.seed}, {self.cfg["time_mode"]}')

        # --- parameters ---------------------------------------------------------------
        def _marker_every(self):
            rate = self.cfg['marker_rate']
            self.marker_every = 0 if rate <= 0 else max(1, int(round(1.0 / (rate *
                                                                            self.params.dt))))

        def on_parameters_changed(self, names):
            self.sim.set_params(self.params)
            self._marker_every()
            if 'real_time_factor' in names and not self.lockstep:
                self._start_timer()

        # --- realtime -----------------------------------------------------------------
        def _start_timer(self):
            if self.timer is not None:
                self.destroy_timer(self.timer)
            self.steady = common.steady_clock()
            self.anchor = (self.steady.now().nanoseconds, self.sim.step)
            period = max(self.params.dt / self.cfg['real_time_factor'], 0.001)
            self.timer = self.create_timer(period, self.on_timer, clock=self.steady)
            self.publish_current(self.get_clock().now().to_msg())

        def on_timer(self):
            t0, k0 = self.anchor
            due = k0 + int((self.steady.now().nanoseconds - t0) * 1e-9 *
                           self.cfg['real_time_factor'] / self.params.dt)
            if due - self.sim.step > 1000:
                self.get_logger().warning('targets cannot keep up with real time; resyncing',
                                          throttle_duration_sec=5.0)
                self.anchor = (self.steady.now().nanoseconds, self.sim.step)
                due = self.sim.step + 1
            if due <= self.sim.step:
                return
            while self.sim.step < due:
                self.sim.advance()
                if self.marker_every and self.sim.step % self.marker_every == 0:
                    self.publish_markers(self.get_clock().now().to_msg())
            self.publish_current(self.get_clock().now().to_msg())

        # --- lockstep -----------------------------------------------------------------
        def on_clock(self, msg):
            step = common.ns_of(msg.clock) // self.dt_ns
            if step < self.clock_step:
                self.get_logger().warning(
                    f'/clock jumped back to step {step} (was {self.clock_step}); ignored',
                    throttle_duration_sec=2.0)
                return
            self.clock_step = step
            ahead = step + self.cfg['lockstep_window']
            first = self.sim.step == 0 and not getattr(self, '_published0', False)
            if first:
                self._published0 = True
                self.publish_current(common.stamp_ns(0))
            while self.sim.step < ahead:
                self.sim.advance()
                self.publish_current(common.stamp_ns(self.sim.step * self.dt_ns))

        # --- messages -----------------------------------------------------------------
        def publish_current(self, stamp):
            self.msg.header.stamp = stamp
            for i, pose in enumerate(self.msg.poses):
                pose.position.x = float(self.sim.tx[i])
                pose.position.y = float(self.sim.ty[i])
            self.pub.publish(self.msg)
            if self.marker_every and self.sim.step % self.marker_every == 0 and self.lockstep:
                self.publish_markers(stamp)
            if self.sim.step == 0:
                self.publish_markers(stamp)

        def publish_markers(self, stamp):
            arr = MarkerArray()
            for i in range(self.params.n_targets):
                m = Marker()
                m.header.frame_id = BASE_FRAME
                m.header.stamp = stamp
                m.ns, m.id = 'targets', i
                m.type, m.action = Marker.SPHERE, Marker.ADD
                m.pose.position.x = float(self.sim.tx[i])
                m.pose.position.y = float(self.sim.ty[i])
                m.pose.orientation.w = 1.0
                m.scale.x = m.scale.y = m.scale.z = 0.08
                hue = (i * 0.618) % 1.0
                m.color.r, m.color.g, m.color.b, m.color.a = \
                    abs(hue * 6 - 3) - 1, 2 - abs(hue * 6 - 2), 2 - abs(hue * 6 - 4), 1.0
                m.color.r, m.color.g, m.color.b = (min(max(c, 0.0), 1.0) for c in
                                                   (m.color.r, m.color.g, m.color.b))
                arr.markers.append(m)
            self.pub_markers.publish(arr)

    return Targets()


def main(args=None) -> int:
    return common.run('targets', make_node, args)


if __name__ == '__main__':
    raise SystemExit(main())
