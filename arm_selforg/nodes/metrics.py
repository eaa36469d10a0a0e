"""``metrics``: the following criterion Eq. (9) online from ``controller/internals``.

A pure function of that topic's rows in arrival order (thresholds included): the logic is
:class:`arm_selforg.graph.monitor.FollowingMonitor`, which the bag analyser runs on a
recording. Publishes ``metrics/p_close`` and ``metrics/p_new`` (Float64 at ``publish_rate``;
P_new only once two episodes exist), ``metrics/phase`` (String, latched), ``metrics/target``
(Int32, latched), ``metrics/episodes`` (String, one JSON object per episode start/end and the
runaway event) and ``metrics/runaway`` (Bool, latched: true once f passed the scheme's
stability limit, :mod:`arm_selforg.core.stability`, with a throttled warning). On shutdown it
closes an open episode, prints the summary and writes it to ``summary_file``.
"""
from __future__ import annotations

import json
import math
import os

from std_msgs.msg import Bool, Float64, Float64MultiArray, Int32, String

from ..core.following import criterion_of
from ..graph import topics as T
from ..graph.monitor import FollowingMonitor, format_summary, warm_up
from .clocks import steady_clock
from .entry import run
from .qos import history_depth, qos_latched, qos_lossless, qos_stream
from .suite_node import SuiteNode


class Metrics(SuiteNode):
    def __init__(self):
        super().__init__('metrics')
        self.monitor = FollowingMonitor(criterion=criterion_of(self.params))
        warm_up()
        # keep all: in lockstep the controller waits for us rather than dropping rows
        self.create_subscription(Float64MultiArray, T.TOPIC_INTERNALS, self.on_internals,
                                 qos_lossless())
        pub = self.create_publisher
        rates = qos_stream(history_depth(self.cfg['publish_rate']))
        self.pub_close = pub(Float64, T.TOPIC_P_CLOSE, rates)
        self.pub_new = pub(Float64, T.TOPIC_P_NEW, rates)
        # events: the last 100 changes, so a stalled reader misses none (a late joiner gets
        # them in order, the current value last)
        events = qos_latched(100)
        self.pub_phase = pub(String, T.TOPIC_PHASE, events)
        self.pub_target = pub(Int32, T.TOPIC_TARGET, events)
        self.pub_events = pub(String, T.TOPIC_EPISODES, events)
        self.pub_runaway = pub(Bool, T.TOPIC_RUNAWAY, events)
        self.pub_runaway.publish(Bool(data=False))
        self.steady = steady_clock()
        self.timer = None
        self._start_timer()
        self.phase = self.target = None
        self._rejected_seen = 0
        self.publish_phase(False, -1)
        self._written_steps = -1
        if self.cfg['summary_file']:
            self.create_timer(1.0, lambda: self.write_summary(), clock=self.steady)

    def _start_timer(self):
        if self.timer is not None:
            self.destroy_timer(self.timer)
        self.timer = self.create_timer(1.0 / self.cfg['publish_rate'], self.publish_rates,
                                       clock=self.steady)

    def on_parameters_changed(self, names):
        if 'publish_rate' in names:
            self._start_timer()

    def on_internals(self, msg):
        label = msg.layout.dim[0].label if msg.layout.dim else None
        guard = self.monitor.guard
        before = (guard.strays, guard.segments)
        res = self.monitor.update(msg.data, label)
        if guard.strays > before[0]:
            self.warn('stray', f'internals row with step {guard.last_stray} ignored: a jump of '
                      f'more than {guard.max_jump} steps that the next row did not confirm')
        if guard.segments > before[1]:
            self.get_logger().warning(f'internals steps restarted at {guard.last}: the '
                                      'controller restarted; a new segment begins')
            self.publish_event({'event': 'segment', 'step': guard.last,
                                'segments': 1 + guard.segments})
        if self.monitor.rejected > self._rejected_seen:
            self._rejected_seen = self.monitor.rejected
            reason = self.monitor.last_reject_reason
            self.warn(' '.join(reason.split()[:3]), f'internals message ignored: {reason}')
        if res is None:
            return
        if res.runaway:
            self.on_runaway(self.monitor.last_row)
        if res.event == 'end' and res.episode is not None:
            start, end, target = res.episode
            self.publish_event({'event': 'end', 'start': start, 'end': end, 't': res.t,
                                'target': target,
                                'duration': (end - start) * self.monitor.dt})
        elif res.event == 'start':
            self.publish_event({'event': 'start', 'step': res.step, 't': res.t,
                                'target': res.target})
        self.publish_phase(res.following, res.target)

    def on_runaway(self, row):
        if self.monitor.runaway_rows == 1:
            self.pub_runaway.publish(Bool(data=True))
            self.publish_event({'event': 'runaway', 'step': row.step, 't': row.t, 'f': row.f,
                                'f_limit': row.f_limit})
        self.warn('runaway', f'runaway since t = {self.monitor.runaway_t:.2f} s: f = '
                  f'{row.f:.4g} 1/s is below the stability limit {row.f_limit:.4g} 1/s '
                  f'({self.monitor.runaway_rows} steps so far)', 10.0)

    def publish_event(self, event):
        self.pub_events.publish(String(data=json.dumps(event)))

    def publish_phase(self, following, target):
        phase = 'following' if following else 'exploring'
        if phase != self.phase:
            self.phase = phase
            self.pub_phase.publish(String(data=phase))
        if target != self.target:
            self.target = target
            self.pub_target.publish(Int32(data=int(target)))

    def publish_rates(self):
        if self.monitor.steps == 0:
            return
        self.pub_close.publish(Float64(data=float(self.monitor.p_close)))
        if not math.isnan(self.monitor.p_new):
            self.pub_new.publish(Float64(data=float(self.monitor.p_new)))

    def write_summary(self, final=False):
        """The summary as JSON (NaN as null) to summary_file: each second while running (so
        that ``arm_selforg up`` sees the suite run) and the final one."""
        path = self.cfg['summary_file']
        steps = self.monitor.steps
        if not path or (not final and steps == self._written_steps):
            return
        self._written_steps = steps
        summary = dict(self.monitor.summary(), final=final)
        try:
            with open(path + '.tmp', 'w', encoding='utf-8') as fh:
                json.dump({k: (None if isinstance(v, float) and math.isnan(v) else v)
                           for k, v in summary.items()}, fh, indent=1)
            os.replace(path + '.tmp', path)
        except OSError as exc:     # a bad summary_file must not stop the metrics
            self.get_logger().error(f'summary_file {path!r} not written: {exc}',
                                    throttle_duration_sec=10.0)

    def on_shutdown(self):
        self.monitor.finish()
        print(format_summary(self.monitor.summary()), flush=True)
        self.write_summary(final=True)


def main(args=None) -> int:
    return run('metrics', Metrics, args)


if __name__ == '__main__':
    raise SystemExit(main())
