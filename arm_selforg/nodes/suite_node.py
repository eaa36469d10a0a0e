"""The node class of the suite: :class:`SuiteNode`, an rclpy Node with its parameters from the
Spec tables (:mod:`.parameter_bridge`), the suite's time base, its namespace's clock and frame,
throttled warnings and callbacks that end quietly at shutdown."""
from __future__ import annotations

import functools
import inspect
import time

from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.node import Node
from rclpy.parameter import Parameter

from ..graph import parameters as gp
from ..graph import topics
from ..graph.joints import joints_of
from .clocks import steady_clock
from .entry import node_argv
from .parameter_bridge import ParameterBridge

RCLError = _rclpy.RCLError


class QuietNode(Node):
    """A node whose timer and subscription callbacks end quietly when Ctrl-C/SIGTERM shut the
    context down under them: the executor would log the publisher's 'context is invalid' error
    with a traceback as FATAL. While the context is fine, an exception is raised as ever."""

    def _quiet(self, callback):
        context = self.context

        @functools.wraps(callback)      # rclpy reads the signature (message info or not)
        def guarded(*args):
            try:
                return callback(*args)
            except Exception:
                if context.ok():
                    raise
        # the EventsExecutor reads a timer callback's signature on every call: computed once
        # here (unwrapping functools.wraps each tick cost about 20-50 us of a 100 Hz tick)
        guarded.__signature__ = inspect.signature(callback)
        return guarded

    def create_timer(self, timer_period_sec, callback, *args, **kwargs):
        return super().create_timer(timer_period_sec, self._quiet(callback), *args, **kwargs)

    def create_subscription(self, msg_type, topic, callback, *args, **kwargs):
        return super().create_subscription(msg_type, topic, self._quiet(callback), *args,
                                           **kwargs)


class SuiteNode(ParameterBridge, QuietNode):
    """A node of the suite, named ``name``: ``self.params`` (the resolved model) and
    ``self.cfg`` (its settings) from :class:`~.parameter_bridge.ParameterBridge`, ``self.frame``
    its namespace's base frame. Subclasses override :meth:`check_change`,
    :meth:`on_parameters_changed` and :meth:`on_shutdown`."""

    def __init__(self, name: str):
        # in a namespace /a the suite's clock is /a/clock: rclpy's time source subscribes to
        # /clock, remapped here; the controller publishes the relative 'clock'
        ns = topics.namespace_from_args(node_argv(), name)
        self._clock_topic = '/clock' if ns == '/' else f'{ns}/clock'
        super().__init__(name, cli_args=None if ns == '/' else [
            '--ros-args', '-r', f'/clock:={self._clock_topic}'])
        self._warned: dict[str, float] = {}
        suite = self._resolve_parameters(name)
        self.frame = topics.frame(self.get_namespace(), joints_of(self.params).base)
        """The suite's base frame in this node's namespace (frame_id of targets, hand): the
        arm's base link (the paper's arm: base_link)."""
        self._time_base(name, suite)
        self._declare_parameters(name)

    def _time_base(self, name: str, suite: dict) -> None:
        """use_sim_time as the suite's one time base (graph.parameters.use_sim_time) unless
        given; a given one that mixes time bases is a warning, and so is sim time without any
        /clock after the node's ``clock_timeout`` (s)."""
        given = self._parameter_overrides.get('use_sim_time')
        if given is None:
            if gp.use_sim_time(name, suite):
                self.set_parameters([Parameter('use_sim_time', value=True)])
                self.get_logger().info(f'use_sim_time true: the controller publishes '
                                       f'{self._clock_topic}')
        else:
            problem = gp.time_base_problem(name, suite, bool(given.value))
            if problem:
                self.get_logger().warning('parameter ' + problem)
        if self.get_parameter('use_sim_time').value:
            wait = self.cfg['clock_timeout']

            def check():
                timer.cancel()
                if self.get_clock().now().nanoseconds == 0 and \
                        self.count_publishers(self._clock_topic) == 0:
                    self.get_logger().warning(
                        f'use_sim_time is true but no {self._clock_topic} came in '
                        f'{wait:g} s (clock_timeout): stamps are 0 (publish_clock true on '
                        'the controller, or use_sim_time false for wall time)')
            timer = self.create_timer(wait, check, clock=steady_clock())

    def warn(self, key: str, text: str, period: float = 2.0) -> None:
        """A warning at most every ``period`` s per ``key`` (rclpy throttles per call site,
        which would let one kind of bad input hide another)."""
        now = time.monotonic()
        last = self._warned.get(key)
        if last is None or now - last >= period:
            self._warned[key] = now
            self.get_logger().warning(text)

    def publish_waiting(self, pub, msg) -> None:
        """Publish on a keep-all reliable publisher (:func:`.qos.qos_lossless`) without losing the
        message: while a reader's queue is full the middleware refuses it after its blocking
        time, so retry until it is taken (warning every 5 s) or the node shuts down."""
        while True:
            try:
                return pub.publish(msg)
            except RCLError:
                if not self.context.ok():
                    raise
                self.warn('blocked ' + pub.topic_name, f'{pub.topic_name}: a reader is not '
                          'taking messages; lockstep waits for it', 5.0)

    def on_shutdown(self) -> None:
        """Called once after spinning ended (the context may already be shut down)."""
