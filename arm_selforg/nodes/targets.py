"""``targets``: the moving objects (M-PV / M-CV / fixed) as ``geometry_msgs/PoseArray``.

Publishes ``targets`` (PoseArray in ``base_link``, stamped, one pose per object: its point of
the objects' disc, in 3D for a chain, :mod:`arm_selforg.graph.joints`) and ``targets/markers``
(MarkerArray spheres, at ``marker_rate`` in simulated time). The motion is
the core's (:class:`~arm_selforg.core.objects.ObjectStream`: the engine's random numbers in the
engine's order).

* ``time_mode: lockstep``: the targets of step k, stamped k * dt, are published up to
  ``lockstep_window`` steps ahead of the latest ``/clock`` (the objects do not depend on the
  arm), reliable and transient-local so that a late subscriber gets them.
* ``time_mode: realtime``: a steady timer advances 1/dt steps per second times
  ``real_time_factor``; stamps come from the node clock (``/clock`` with use_sim_time).
"""
from __future__ import annotations

from geometry_msgs.msg import Pose, PoseArray
from rosgraph_msgs.msg import Clock
from visualization_msgs.msg import Marker, MarkerArray

from ..core.objects import ObjectStream
from ..graph import topics as T
from ..graph.joints import joints_of
from ..graph.pacing import RealtimePacer
from ..graph.sequence import HELD, SEGMENT, SequenceGuard
from .clocks import dt_ns, ns_of, stamp_ns, steady_clock
from .entry import run
from .qos import history_depth, qos_latched, qos_stream
from .suite_node import SuiteNode

MARKER_SIZE = 0.04
"""The markers' diameter over the arm's reach L (0.08 m for the paper's arm, L = 2 m)."""
CLOCK_SLACK = 20
"""Steps beyond lockstep_window a /clock may move between two messages without being held
(the controller publishes /clock every 10 steps)."""


def marker_colour(i: int) -> tuple[float, float, float]:
    """A distinct colour per object (golden-ratio hues)."""
    hue = (i * 0.618) % 1.0
    return tuple(min(max(c, 0.0), 1.0) for c in
                 (abs(hue * 6 - 3) - 1, 2 - abs(hue * 6 - 2), 2 - abs(hue * 6 - 4)))


class Targets(SuiteNode):
    def __init__(self):
        super().__init__('targets')
        prm = self.params
        self.objects = ObjectStream(prm)
        self.objects.warm_up()
        self.arm = joints_of(prm)
        self.dt_ns = dt_ns(prm.dt)
        self.lockstep = self.cfg['time_mode'] == 'lockstep'
        # real time: STALL_S seconds of history for a reader that stalls (history_depth);
        # a late joiner gets them too, in order, the current objects last
        rtf = self.cfg['real_time_factor']
        depth = 2 * self.cfg['lockstep_window'] + 10 if self.lockstep else \
            history_depth(rtf / prm.dt)
        self.pub = self.create_publisher(PoseArray, T.TOPIC_TARGETS, qos_latched(depth))
        self.pub_markers = self.create_publisher(
            MarkerArray, T.TOPIC_TARGET_MARKERS,
            qos_latched(history_depth(self.cfg['marker_rate'] * rtf)))
        self.msg = PoseArray()
        self.msg.header.frame_id = self.frame
        self.msg.poses = [Pose() for _ in range(prm.n_targets)]
        for pose in self.msg.poses:
            pose.orientation.w = 1.0
            pose.position.z = self.arm.origin[2]
        self.markers = None             # the MarkerArray, built on first use
        self._marker_every()
        self.clock_step = -1
        self.clock_guard = SequenceGuard(self.cfg['lockstep_window'] + CLOCK_SLACK, max_back=0)
        if self.lockstep:
            self.publish(stamp_ns(0))
            self.create_subscription(Clock, T.TOPIC_CLOCK, self.on_clock, qos_stream(100))
        else:
            self.steady = steady_clock()
            self._start_timer()
        self.get_logger().info(f'{prm.n_targets} objects, {prm.target_motion}, seed {prm.seed}, '
                               f'{self.cfg["time_mode"]}')

    def _marker_every(self):
        rate = self.cfg['marker_rate']
        self.marker_every = 0 if rate <= 0 else max(1, int(round(1.0 / (rate * self.params.dt))))

    def on_parameters_changed(self, names):
        self.objects.set_params(self.params)
        self._marker_every()

    def _start_timer(self):
        period = max(self.params.dt / self.cfg['real_time_factor'], 0.001)
        self.pacer = RealtimePacer(self.params.dt, self.cfg['real_time_factor'], period,
                                   max_burst=100)
        self.timer = self.create_timer(period, self.on_timer, clock=self.steady)
        self.publish(self.get_clock().now().to_msg())

    def on_timer(self):
        skipped = self.pacer.skipped
        due = self.pacer.due(self.steady.now().nanoseconds, self.objects.step)
        if self.pacer.skipped > skipped:
            self.warn('behind', f'cannot keep up with real time: resynced, '
                      f'{self.pacer.skipped} steps skipped so far', 5.0)
        for _ in range(due):
            self.objects.advance()
            if self.marker_every and self.objects.step % self.marker_every == 0:
                self.publish_markers(self.get_clock().now().to_msg())
        if due:
            self.publish(self.get_clock().now().to_msg(), markers=False)

    def on_clock(self, msg):
        step = ns_of(msg.clock) // self.dt_ns
        if step > self.objects.step + self.cfg['lockstep_window']:
            # the controller waits for our targets: no controller of ours can be there
            return self.warn('clock ahead', f'{self._clock_topic} at step {step}, beyond the '
                             f'objects published (step {self.objects.step}): ignored')
        verdict = self.clock_guard.check(step)
        if verdict == HELD:
            return self.warn('clock back', f'{self._clock_topic} went back to step {step} '
                             f'(was {self.clock_step}): ignored unless the next one confirms '
                             'a restarted controller')
        if verdict == SEGMENT and step < self.clock_step:
            self.get_logger().warning(f'{self._clock_topic} went back to step {step} (was '
                                      f'{self.clock_step}) and stayed: the controller '
                                      'restarted; the objects start again from step 0')
            self.objects = ObjectStream(self.params)
            self.publish(stamp_ns(0))
        self.clock_step = step
        while self.objects.step < step + self.cfg['lockstep_window']:
            self.objects.advance()
            self.publish(stamp_ns(self.objects.step * self.dt_ns))

    def publish(self, stamp, markers=True):
        self.msg.header.stamp = stamp
        x0, y0, _ = self.arm.origin
        for i, pose in enumerate(self.msg.poses):
            pose.position.x = x0 + float(self.objects.tx[i])
            pose.position.y = y0 + float(self.objects.ty[i])
        self.pub.publish(self.msg)
        if markers and (self.objects.step == 0 or (
                self.marker_every and self.objects.step % self.marker_every == 0)):
            self.publish_markers(stamp)

    def publish_markers(self, stamp):
        """One sphere per object; the message is built once and refilled (building the
        markers was a quarter of a lockstep step's time here)."""
        if self.markers is None:
            self.markers = MarkerArray()
            for i in range(self.params.n_targets):
                m = Marker(ns='targets', id=i, type=Marker.SPHERE, action=Marker.ADD)
                m.header.frame_id = self.frame
                m.pose.orientation.w = 1.0
                m.scale.x = m.scale.y = m.scale.z = MARKER_SIZE * self.params.L
                m.pose.position.z = self.arm.origin[2]
                m.color.r, m.color.g, m.color.b = marker_colour(i)
                m.color.a = 1.0
                self.markers.markers.append(m)
        x0, y0, _ = self.arm.origin
        for i, m in enumerate(self.markers.markers):
            m.header.stamp = stamp
            m.pose.position.x = x0 + float(self.objects.tx[i])
            m.pose.position.y = y0 + float(self.objects.ty[i])
        self.pub_markers.publish(self.markers)


def main(args=None) -> int:
    return run('targets', Targets, args)


if __name__ == '__main__':
    raise SystemExit(main())
