"""``metrics``: the following criterion Eq. (9) online from ``controller/internals``.

A pure function of that topic's messages in arrival order and of the parameters (E_t and
v_tar_max from the same YAML): the per-message logic is
:class:`arm_selforg.metrics_logic.FollowingMonitor`, which the bag analyser runs on a recording.
Publishes ``metrics/p_close`` and ``metrics/p_new`` (Float64 at ``publish_rate``; P_new only once
two episodes exist), ``metrics/phase`` (String, latched), ``metrics/target`` (Int32, latched)
and ``metrics/episodes`` (String, one JSON object per episode start/end). On shutdown it closes
an open episode, prints the summary and writes it to ``summary_file`` (JSON) if set.
"""
from __future__ import annotations

import json
import math
import os

from ..metrics_logic import FollowingMonitor, format_summary
from ..topics import (TOPIC_EPISODES, TOPIC_INTERNALS, TOPIC_P_CLOSE, TOPIC_P_NEW, TOPIC_PHASE,
                      TOPIC_TARGET)
from . import common
from .specs import METRICS_SPECS


def make_node():
    from std_msgs.msg import Float64, Float64MultiArray, Int32, String

    base = common.selforg_node()

    class Metrics(base):
        def __init__(self):
            super().__init__('metrics', METRICS_SPECS, live=('publish_rate',))
            self.monitor = FollowingMonitor(self.params)
            FollowingMonitor(self.params, capacity=1).finish()   # load the compiled code now
            self.create_subscription(Float64MultiArray, TOPIC_INTERNALS, self.on_internals,
                                     common.qos_stream(1000))
            self.pub_close = self.create_publisher(Float64, TOPIC_P_CLOSE, common.qos_stream(10))
            self.pub_new = self.create_publisher(Float64, TOPIC_P_NEW, common.qos_stream(10))
            self.pub_phase = self.create_publisher(String, TOPIC_PHASE, common.qos_latched(1))
            self.pub_target = self.create_publisher(Int32, TOPIC_TARGET, common.qos_latched(1))
            self.pub_events = self.create_publisher(String, TOPIC_EPISODES,
                                                    common.qos_latched(100))
            self.steady = common.steady_clock()
            self.timer = None
            self._start_timer()
            self.phase = None
            self.target = None
            self._rejected_seen = 0
            self.publish_phase(False, -1)
            self._written_steps = -1
            if self.cfg['summary_file']:
                self.create_timer(1.0, lambda: self.write_summary(), clock=self.steady)
            self.get_logger().info(f'Eq. (9): E_t = {self.params.E_t:.4g} J, v_tar_max = '
                                   f'{self.params.v_tar_max:.4g} m/s')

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
            res = self.monitor.update(msg.data, label)
            if self.monitor.rejected > self._rejected_seen:
                self._rejected_seen = self.monitor.rejected
                self.get_logger().warning(f'internals message ignored: '
                                          f'{self.monitor.last_reject_reason}',
                                          throttle_duration_sec=2.0)
            if res is None:
                return
            if res.event == 'end' and res.episode is not None:
                self.publish_event({'event': 'end', 'start': res.episode[0],
                                    'end': res.episode[1], 't': res.t,
                                    'target': res.episode[2],
                                    'duration': (res.episode[1] - res.episode[0]) *
                                    self.params.dt})
            elif res.event == 'start':
                self.publish_event({'event': 'start', 'step': res.step, 't': res.t,
                                    'target': res.target})
            self.publish_phase(res.following, res.target)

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
            if self.monitor.tracker.stats[0] == 0:
                return
            self.pub_close.publish(Float64(data=float(self.monitor.p_close)))
            p_new = self.monitor.p_new
            if not math.isnan(p_new):
                self.pub_new.publish(Float64(data=float(p_new)))

        def write_summary(self, final=False):
            """The summary as JSON (NaN as null) to summary_file: each second while running
            (so that ``arm_selforg up`` sees the suite run), and the final one."""
            path = self.cfg['summary_file']
            steps = int(self.monitor.tracker.stats[0])
            if not path or (not final and steps == self._written_steps):
                return
            self._written_steps = steps
            summary = dict(self.monitor.summary(), final=final)
            tmp = path + '.tmp'
            try:
                with open(tmp, 'w', encoding='utf-8') as fh:
                    json.dump({k: (None if isinstance(v, float) and math.isnan(v) else v)
                               for k, v in summary.items()}, fh, indent=1)
                os.replace(tmp, path)
            except OSError as exc:     # a bad summary_file must not stop the metrics
                self.get_logger().error(f'summary_file {path!r} not written: {exc}',
                                        throttle_duration_sec=10.0)

        def on_shutdown(self):
            self.monitor.finish()
            print(format_summary(self.monitor.summary()), flush=True)
            self.write_summary(final=True)

    return Metrics()


def main(args=None) -> int:
    return common.run('metrics', make_node, args)


if __name__ == '__main__':
    raise SystemExit(main())
