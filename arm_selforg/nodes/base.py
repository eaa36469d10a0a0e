"""What every node of the suite shares: parameters from the Spec tables, QoS, clocks, main().

:class:`SuiteNode` resolves its parameters with :func:`arm_selforg.core.config.resolve` from
the node's ROS parameter overrides (``--params-file``, ``-p``) over ``config/model.yaml`` and
the variant's preset, exactly as ``arm_selforg simulate`` does, then declares only what it uses
(:mod:`arm_selforg.graph.parameters`), each with its resolved value (derived ones included),
so ``ros2 param dump`` of a node, fed back with ``--params-file``, starts it unchanged.
Descriptors carry unit, range (an exclusive bound as the next representable number) and
source; parameters that are not live are read-only. A ``set_parameters`` call is checked by the
same Spec and cross-parameter rules and rejected with their one-line reason; the node keeps
running.
"""
from __future__ import annotations

import array
import faulthandler
import functools
import math
import os
import signal
import sys
import threading
import time
from typing import Any, Callable

import rclpy
from builtin_interfaces.msg import Time
from rcl_interfaces.msg import (FloatingPointRange, IntegerRange, ParameterDescriptor,
                                ParameterType, SetParametersResult)
from rclpy.clock import Clock, ClockType
from rclpy.exceptions import (InvalidParameterTypeException, InvalidParameterValueException,
                              ParameterException)
from rclpy.executors import ExternalShutdownException
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from ..core.config import DIFFERS, Layer, resolve
from ..core.params import ParameterError, Spec
from ..graph import parameters as gp
from ..graph import topics

RCLError = _rclpy.RCLError

BIG = 1e300
DESTROY_WAIT_S = 5.0
"""The longest a node's exit waits for rclpy to release its handle (:func:`destroy_bounded`)."""
CLOCK_WAIT_S = 30.0
"""A node on sim time warns when no /clock came within this many seconds of its start."""
ROS_TYPES = {'float': ParameterType.PARAMETER_DOUBLE, 'int': ParameterType.PARAMETER_INTEGER,
             'str': ParameterType.PARAMETER_STRING, 'bool': ParameterType.PARAMETER_BOOL,
             'floats': ParameterType.PARAMETER_DOUBLE_ARRAY,
             'names': ParameterType.PARAMETER_STRING_ARRAY}


_ARGV: list[str] | None = None
"""The command line :func:`run` started the node with (its namespace is read from it)."""


class StartupError(Exception):
    """A problem found at start: printed as one line, exit status 2."""


def unsettable(spec: Spec) -> bool:
    """An optional parameter: derived unless given, or a list whose empty value means unset."""
    return bool(spec.derived) or spec.kind == 'floats'


def descriptor(spec: Spec, read_only: bool) -> ParameterDescriptor:
    """The ROS ParameterDescriptor of a Spec row. A live optional parameter is dynamically
    typed, so that it can be unset (``ros2 param delete``; an empty list for a list) and set
    again; the Spec still checks every value's type and range."""
    text = spec.description + (f' [{spec.unit}]' if spec.unit else '') + \
        f'; source: {spec.source}'
    if spec.derived:
        text += f'; derived unless given: {spec.derived}'
    if spec.why:
        text += f'; range: {spec.why}'
    dynamic = unsettable(spec) and not read_only
    if dynamic:
        text += ('; unset: ros2 param delete' if spec.derived else '; unset: []') + \
            ' (stays declared)'
    d = ParameterDescriptor(name=spec.name, description=text, read_only=read_only,
                            type=ParameterType.PARAMETER_NOT_SET if dynamic else
                            ROS_TYPES[spec.kind], dynamic_typing=dynamic)
    d.additional_constraints = spec.range_text()
    if spec.kind == 'float':
        lo = -BIG if spec.lo is None else float(spec.lo)
        if spec.lo_open:
            lo = math.nextafter(lo, math.inf)      # ROS ranges are inclusive
        d.floating_point_range = [FloatingPointRange(
            from_value=lo, to_value=BIG if spec.hi is None else float(spec.hi), step=0.0)]
    elif spec.kind == 'int':
        d.integer_range = [IntegerRange(from_value=-2**63 if spec.lo is None else int(spec.lo),
                                        to_value=2**63 - 1 if spec.hi is None else int(spec.hi),
                                        step=1)]
    return d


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
        return guarded

    def create_timer(self, timer_period_sec, callback, *args, **kwargs):
        return super().create_timer(timer_period_sec, self._quiet(callback), *args, **kwargs)

    def create_subscription(self, msg_type, topic, callback, *args, **kwargs):
        return super().create_subscription(msg_type, topic, self._quiet(callback), *args,
                                           **kwargs)


class SuiteNode(QuietNode):
    """A node whose parameters come from the Spec tables (see the module docstring).

    ``self.params``: the resolved model :class:`~arm_selforg.core.params.Params`;
    ``self.cfg``: the node's own settings. Subclasses override :meth:`on_parameters_changed`
    and :meth:`on_shutdown`."""

    def __init__(self, name: str):
        # in a namespace /a the suite's clock is /a/clock: rclpy's time source subscribes to
        # /clock, remapped here; the controller publishes the relative 'clock'
        ns = topics.namespace_from_args(_ARGV or sys.argv, name)
        self._clock_topic = '/clock' if ns == '/' else f'{ns}/clock'
        super().__init__(name, cli_args=None if ns == '/' else [
            '--ros-args', '-r', f'/clock:={self._clock_topic}'])
        self.frame = topics.frame(self.get_namespace())
        """The suite's base frame in this node's namespace (frame_id of targets, hand)."""
        self._table = gp.SETTINGS.get(name, {})
        overrides = {k: p.value for k, p in self._parameter_overrides.items()}
        try:
            resolved = resolve([Layer(f'the parameters of /{name}', overrides)],
                               extra=gp.ALL_SETTINGS)
            self.params = resolved.params
            self.cfg = gp.derive_settings(self.params, {
                k: resolved.extra[k] if resolved.extra.get(k) is not None else s.default
                for k, s in self._table.items()})
            # the suite's rules see every setting the files give (e.g. up's arm_driver)
            suite = {**{k: v for k, v in resolved.extra.items() if v is not None}, **self.cfg}
            gp.check_suite(self.params, suite)
        except ParameterError as exc:
            raise StartupError(str(exc)) from None
        self._time_base(name, suite)
        variant = self.params.variant_module
        self._model = gp.model_names(name, variant)
        # the resolution's notes; of the values that differ from the preset only the ones
        # this node uses
        for note in resolved.notes:
            if not note.startswith(DIFFERS):
                self.get_logger().info(note)
        mine = [text for key, text in resolved.differs.items() if key in self._model]
        if mine:
            self.get_logger().info(f'{DIFFERS}{self.params.variant} preset: ' +
                                   ', '.join(mine))
        specs = self.params.specs()
        for key in self._model:
            value, live = self.params[key], gp.is_live(name, key, variant)
            # an unset list is declared only where it can be set again (live): a read-only []
            # would read back as a byte array
            if value is not None and (value != [] or live):
                self._declare(specs[key], value, live)
        for key, spec in self._table.items():
            self._declare(spec, self.cfg[key], gp.is_live(name, key, variant))
        self.add_on_set_parameters_callback(self._validate)
        self.add_post_set_parameters_callback(self._apply)
        self._warned: dict[str, float] = {}
        self._redeclaring = False

    def _time_base(self, name: str, suite: dict) -> None:
        """use_sim_time as the suite's one time base (graph.parameters.use_sim_time) unless
        given; a given one that mixes time bases is a warning, and so is sim time without any
        /clock after CLOCK_WAIT_S."""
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
            def check():
                timer.cancel()
                if self.get_clock().now().nanoseconds == 0 and \
                        self.count_publishers(self._clock_topic) == 0:
                    self.get_logger().warning(
                        f'use_sim_time is true but no {self._clock_topic} came in '
                        f'{CLOCK_WAIT_S:g} s: stamps are 0 (publish_clock true on the '
                        'controller, or use_sim_time false for wall time)')
            timer = self.create_timer(CLOCK_WAIT_S, check, clock=steady_clock())

    def _declare(self, spec: Spec, value: Any, live: bool) -> None:
        try:
            self.declare_parameter(spec.name, value, descriptor(spec, not live),
                                   ignore_override=True)
        except (InvalidParameterValueException, InvalidParameterTypeException) as exc:
            raise StartupError(f'parameter {spec.name!r} = {value!r}: {exc}') from None

    def _changed(self, parameters) -> tuple[dict, dict]:
        """(model changes, setting changes) of a set_parameters call, checked; an optional
        parameter unset is None (derived again) or [] (an empty list)."""
        specs = self.params.specs()
        model, settings = {}, {}
        for prm in parameters:
            table = model if prm.name in self._model else \
                settings if prm.name in self._table else None
            if table is None:
                continue
            spec = specs[prm.name] if table is model else self._table[prm.name]
            value = list(prm.value) if isinstance(prm.value, array.array) else prm.value
            empty = prm.type_ == Parameter.Type.NOT_SET or (
                isinstance(value, (list, tuple)) and len(value) == 0)
            if empty and unsettable(spec):
                table[prm.name] = [] if spec.kind == 'floats' else None
            elif prm.type_ == Parameter.Type.NOT_SET:
                raise ParameterError(f'parameter {prm.name!r} cannot be unset: allowed '
                                     f'{spec.range_text()}')
            else:
                table[prm.name] = spec.check(value)   # rclpy gives arrays as array.array
        return model, settings

    def _validate(self, parameters):
        try:
            model, settings = self._changed(parameters)
            params = self.params.replace(**model) if model else self.params
            gp.check_suite(params, {**self.cfg, **settings})
            self.check_change(params, {**self.cfg, **settings})
        except ParameterError as exc:
            return SetParametersResult(successful=False, reason=str(exc))
        return SetParametersResult(successful=True)

    def _apply(self, parameters):
        if self._redeclaring:
            return
        model, settings = self._changed(parameters)
        if model:
            self.params = self.params.replace(**model)
        self.cfg.update(settings)
        names = set(model) | set(settings)
        if names:
            self.get_logger().info('parameters changed: ' + ', '.join(sorted(names)))
            self.on_parameters_changed(names)
        # an unset derived parameter: rclpy removed it; declared again with its derived value
        specs = self.params.specs()
        for prm in parameters:
            if prm.type_ == Parameter.Type.NOT_SET and not self.has_parameter(prm.name):
                self._redeclaring = True
                try:
                    self._declare(specs.get(prm.name) or self._table[prm.name],
                                  self.params[prm.name] if prm.name in self._model
                                  else self.cfg[prm.name], True)
                finally:
                    self._redeclaring = False
                self.get_logger().info(f'{prm.name} unset: {self.get_parameter(prm.name).value}'
                                       ' (derived)')

    def warn(self, key: str, text: str, period: float = 2.0) -> None:
        """A warning at most every ``period`` s per ``key`` (rclpy throttles per call site,
        which would let one kind of bad input hide another)."""
        now = time.monotonic()
        last = self._warned.get(key)
        if last is None or now - last >= period:
            self._warned[key] = now
            self.get_logger().warning(text)

    def publish_waiting(self, pub, msg) -> None:
        """Publish on a keep-all reliable publisher (:func:`qos_lossless`) without losing the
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

    def check_change(self, params, cfg) -> None:
        """Raise ParameterError to reject a change (after the Spec and suite checks)."""

    def on_parameters_changed(self, names: set) -> None:
        """Called after accepted changes; ``self.params`` and ``self.cfg`` are updated."""

    def on_shutdown(self) -> None:
        """Called once after spinning ended (the context may already be shut down)."""


def realtime_scheduling(node, priority: int) -> None:
    """SCHED_FIFO at ``priority`` for every thread of the process (the executor's threads,
    created later, inherit it); a warning when not permitted (needs CAP_SYS_NICE)."""
    try:
        for tid in os.listdir('/proc/self/task'):
            os.sched_setscheduler(int(tid), os.SCHED_FIFO, os.sched_param(priority))
        node.get_logger().info(f'SCHED_FIFO priority {priority}')
    except (OSError, AttributeError) as exc:
        node.get_logger().warning(f'sched_priority {priority} not applied: {exc}')


# --- QoS and time --------------------------------------------------------------------------
STALL_S = 10.0
"""Seconds of a real-time stream a keep-last publisher keeps (:func:`history_depth`).

A reliable keep-last writer drops the oldest sample when a new one comes, acknowledged or not,
so a reader that gets no CPU for longer than depth / rate, or lost a message in transport and
asks for it again only after Fast DDS's next heartbeat (every 3 s by default), loses messages
(measured: benchmarks/bench_loss.py --stall). 10 s covers both with room; the reader's own
keep-all queue (about 5000 samples) then holds what its executor has not taken yet."""
MAX_DEPTH = 10_000
"""History cap (memory: ~0.5 kB a sample): faster than 1 kHz, a stream keeps less than STALL_S."""


def history_depth(rate_hz: float) -> int:
    """Keep-last depth for a topic published at ``rate_hz`` (wall time): STALL_S seconds of
    it, at least 10, at most MAX_DEPTH."""
    return int(min(max(math.ceil(rate_hz * STALL_S), 10), MAX_DEPTH))


def qos_stream(depth: int = 100) -> QoSProfile:
    """Reliable, volatile, keep last ``depth``: joint_states, internals, /clock, commands."""
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=depth,
                      reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.VOLATILE)


def qos_lossless() -> QoSProfile:
    """Reliable, volatile, keep all: lockstep streams, where the publisher waits for every
    reader (history is not part of QoS matching: keep-last readers still connect)."""
    return QoSProfile(history=HistoryPolicy.KEEP_ALL, reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.VOLATILE)


def qos_latched(depth: int = 1) -> QoSProfile:
    """Reliable, transient local: late joiners get the last ``depth`` messages."""
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=depth,
                      reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL)


def steady_clock() -> Clock:
    """A steady clock for pacing timers: independent of /clock and of clock jumps."""
    return Clock(clock_type=ClockType.STEADY_TIME)


def stamp_ns(ns: int):
    """builtin_interfaces/Time from integer nanoseconds."""
    return Time(sec=int(ns // 1_000_000_000), nanosec=int(ns % 1_000_000_000))


def ns_of(stamp) -> int:
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


def dt_ns(dt: float) -> int:
    """The step in integer nanoseconds: sim time of step k is exactly k * dt_ns(dt)."""
    return int(round(dt * 1e9))


# --- main -------------------------------------------------------------------------------------
def ros_executor(kind: str | None = None):
    """EventsExecutor (about 3x the message rate of the SingleThreadedExecutor here) unless
    ``kind`` or ARM_SELFORG_EXECUTOR is 'single'."""
    if (kind or os.environ.get('ARM_SELFORG_EXECUTOR', 'events')) == 'single':
        from rclpy.executors import SingleThreadedExecutor
        return SingleThreadedExecutor()
    from rclpy.experimental import EventsExecutor
    return EventsExecutor()


def unused_arguments(argv: list[str]) -> list[str]:
    """The arguments of ``argv`` (after the program) that a node does not read: everything
    outside ``--ros-args ... [--]`` (rclpy reads only those)."""
    unused, ros = [], False
    for arg in argv[1:]:
        if arg == '--ros-args':
            ros = True
        elif ros and arg == '--':
            ros = False
        elif not ros:
            unused.append(arg)
    return unused


def warn_unused_arguments(name: str, argv: list[str]) -> None:
    """One warning naming the arguments the node drops (``ros2 run arm_selforg controller
    --params-file x.yaml`` without ``--ros-args`` started the default variant silently)."""
    unused = unused_arguments(argv)
    if unused:
        print(f'{name}: warning: ignored arguments {" ".join(unused)}: a node reads only ROS '
              f'arguments, after --ros-args (e.g. {name} --ros-args --params-file FILE -p '
              'NAME:=VALUE)', file=sys.stderr, flush=True)


def plain_text(doc: str) -> str:
    """A docstring without its reST markup, for a terminal: ``x`` and :role:`x` as x,
    :role:`~a.b.c` as c."""
    import re

    def role(m):
        text = m.group(2)
        return text.rsplit('.', 1)[-1] if m.group(1) else text
    doc = re.sub(r':[\w:]+:`(~?)([^`]*)`', role, doc)
    return re.sub(r'``([^`]*)``', r'\1', doc)


def answer_help(name: str, doc: str | None, argv: list[str]) -> bool:
    """``-h``/``--help`` before any ``--ros-args``: print the node's usage and docstring and
    return True (the caller then starts nothing)."""
    own = argv[1:argv.index('--ros-args')] if '--ros-args' in argv else argv[1:]
    if '-h' not in own and '--help' not in own:
        return False
    print(f'usage: {name} [--ros-args [--params-file FILE] [-p NAME:=VALUE] ...]\n\n'
          f'{plain_text(doc or "").strip()}\n\nParameters (units, ranges, sources): ros2 param '
          f'describe /{name} NAME, or the Spec rows in arm_selforg/graph/parameters.py and '
          'arm_selforg/core/params.py.')
    return True


def run(name: str, factory: Callable[[], Any], args: list[str] | None = None, *,
        executor_kind: str | None = None, user_errors: tuple = ()) -> int:
    """Init, build the node, spin until Ctrl-C/SIGTERM/shutdown, clean up in the order that
    leaves no shared-memory segments behind. Returns the exit status: 0, or 2 for a start-up
    error (StartupError, ParameterError or one of ``user_errors``, printed as one line)."""
    global _ARGV
    argv = _ARGV = sys.argv if args is None else args
    if answer_help(name, sys.modules[factory.__module__].__doc__, argv):
        return 0
    # rclpy's handler shuts the context down and then chains to the Python handler; ours only
    # records the signal, so no late KeyboardInterrupt cuts the cleanup (summary, shm
    # segments), and a signal that comes before rclpy.init installs rclpy's handler is not
    # lost (the node would run on: a hang on a loaded machine).
    from . import PENDING
    pending = PENDING           # with the signals that came during the imports
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda signum, _frame: pending.append(signum))
    # SIGUSR1 prints every thread's stack (``up`` sends it to a node that does not stop)
    faulthandler.register(signal.SIGUSR1, all_threads=True)
    if pending:                 # Ctrl-C while the node program was importing
        return 0
    warn_unused_arguments(name, argv)
    rclpy.init(args=argv)
    node = executor = None
    status = 0
    try:
        if pending:
            rclpy.try_shutdown()
            return 0
        node = factory()
        executor = ros_executor(executor_kind)
        executor.add_node(node)
        # spin_once in a loop: EventsExecutor.spin() does not return on SIGINT/SIGTERM here
        context = node.context
        if pending:
            context.try_shutdown()
        while context.ok():
            try:
                executor.spin_once(timeout_sec=0.1)
            except Exception:
                if context.ok():
                    raise
                break   # a callback was publishing when Ctrl-C/SIGTERM shut the context down
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except (StartupError, ParameterError, ParameterException, *user_errors) as exc:
        print(f'{name}: error: {exc}', file=sys.stderr, flush=True)   # e.g. 1 for a double
        status = 2
    except Exception:
        if rclpy.ok() and not pending:
            raise
        # Ctrl-C/SIGTERM while the node was being built: the context went down under it
    finally:
        if node is not None:
            try:
                node.on_shutdown()
            except Exception as exc:  # the summary must not hide the cleanup
                print(f'{name}: error during shutdown: {exc!r}', file=sys.stderr)
                status = status or 1
        if executor is not None:
            executor.shutdown()
        if node is not None:
            destroy_bounded(name, node)
        rclpy.try_shutdown()
    return status


def destroy_bounded(name: str, node) -> None:
    """``node.destroy_node()``, waiting at most DESTROY_WAIT_S: once its publishers and
    subscriptions are gone, rclpy waits for the node handle to be out of use, and we saw that
    wait never end after a lockstep run (stack: rclpy destroy_when_not_in_use), so the node
    was killed. The DDS participant belongs to the context, shut down next either way."""
    worker = threading.Thread(target=node.destroy_node, daemon=True)
    worker.start()
    worker.join(DESTROY_WAIT_S)
    if worker.is_alive():
        print(f'{name}: the node handle was still in use {DESTROY_WAIT_S:g} s after the '
              'executor shut down; exiting without it', file=sys.stderr, flush=True)
