"""Plumbing shared by the nodes: parameters from the tables, validation, QoS, clocks, main().

Every ROS parameter is declared from a :class:`~arm_selforg.core.params.Spec` row (the model's
``SPECS`` or a node's table in :mod:`.specs`): description with unit and source, a
``FloatingPointRange``/``IntegerRange``, ``read_only`` unless the node can take the change on
its next step. ``set_parameters`` is validated with the same ``Spec.check`` (and a trial
``make_params`` for cross-parameter rules) and rejected with its reason; the node keeps running.
"""
from __future__ import annotations

import math
import os
import sys
from typing import Any, Callable, Iterable

from ..core.params import SPECS, ParameterError, Spec, make_params
from .specs import StrList

BIG = 1e300


class StartupError(Exception):
    """A parameter problem found at start: printed as one line, exit status 2."""


# --- values ------------------------------------------------------------------------------------
def check_value(spec: Spec, value: Any) -> Any:
    """``value`` converted for ``spec`` or ParameterError (None = derived / empty list)."""
    if value is None and (spec.derived or spec.kind is list):
        return None if spec.derived else []
    bad = f'parameter {spec.name!r} = {value!r}'
    if spec.kind is bool:
        if not isinstance(value, bool):
            raise ParameterError(f'{bad}: must be true or false')
        return value
    if spec.kind is StrList:
        if not isinstance(value, (list, tuple)) or not value or \
                not all(isinstance(v, str) and v for v in value):
            raise ParameterError(f'{bad}: must be a non-empty list of names')
        return [str(v) for v in value]
    if spec.kind is str and not spec.choices:
        if not isinstance(value, str):
            raise ParameterError(f'{bad}: must be a string')
        return value
    return spec.check(value)


def descriptor(spec: Spec, read_only: bool):
    """The ROS ParameterDescriptor of a Spec row."""
    from rcl_interfaces.msg import (FloatingPointRange, IntegerRange, ParameterDescriptor,
                                    ParameterType)
    unit = f' [{spec.unit}]' if spec.unit else ''
    text = f'{spec.description}{unit}; source: {spec.source}'
    if spec.derived:
        text += f'; unset: {spec.derived}'
    d = ParameterDescriptor(name=spec.name, description=text, read_only=read_only)
    if spec.kind is float:
        d.floating_point_range = [FloatingPointRange(
            from_value=-BIG if spec.lo is None else float(spec.lo),
            to_value=BIG if spec.hi is None else float(spec.hi), step=0.0)]
        d.additional_constraints = f'{spec.range_text()} {spec.unit}'.strip()
        if spec.derived:
            d.dynamic_typing = True
        else:
            d.type = ParameterType.PARAMETER_DOUBLE
    elif spec.kind is int:
        d.type = ParameterType.PARAMETER_INTEGER
        d.integer_range = [IntegerRange(from_value=int(spec.lo), to_value=int(spec.hi), step=1)]
        d.additional_constraints = spec.range_text()
    elif spec.kind is str:
        d.type = ParameterType.PARAMETER_STRING
        if spec.choices:
            d.additional_constraints = spec.range_text()
    elif spec.kind is bool:
        d.type = ParameterType.PARAMETER_BOOL
    elif spec.kind is StrList:
        d.type = ParameterType.PARAMETER_STRING_ARRAY
    else:  # list of numbers: integers are accepted too, hence dynamic typing
        d.dynamic_typing = True
        d.additional_constraints = 'a list of numbers'
    return d


def ros_default(spec: Spec) -> Any:
    if spec.derived:
        return None
    if spec.kind is list:
        return [float(v) for v in spec.default] or None
    if spec.kind is StrList:
        return list(spec.default)
    return spec.default


# --- QoS and time --------------------------------------------------------------------------
def qos_stream(depth: int = 100):
    """Reliable, volatile, keep last ``depth``: joint_states, internals, commands."""
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=depth,
                      reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.VOLATILE)


def qos_latched(depth: int = 1):
    """Reliable, transient local: late joiners get the last ``depth`` messages."""
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=depth,
                      reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL)


def steady_clock():
    """A steady clock for pacing timers: independent of /clock and of clock jumps."""
    from rclpy.clock import Clock, ClockType
    return Clock(clock_type=ClockType.STEADY_TIME)


def stamp_ns(ns: int):
    """builtin_interfaces/Time from integer nanoseconds."""
    from builtin_interfaces.msg import Time
    return Time(sec=int(ns // 1_000_000_000), nanosec=int(ns % 1_000_000_000))


def ns_of(stamp) -> int:
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


def dt_ns(dt: float) -> int:
    """The step in integer nanoseconds: sim time of step k is exactly k * dt_ns(dt)."""
    return int(round(dt * 1e9))


def all_finite(values: Iterable[float]) -> bool:
    return all(math.isfinite(v) for v in values)


# --- the node base ------------------------------------------------------------------------
def _node_class():
    from rclpy.node import Node

    class SelforgNode(Node):
        """A Node whose parameters come from Spec tables.

        ``node_specs``: the node's own table; ``model``: declare the model parameters (SPECS)
        too, so the shared ``/**`` YAML block configures it; ``live``: names that may change at
        runtime (all others are read_only). ``self.params`` is the validated core
        :class:`Params`, ``self.cfg`` the node's own values.
        """

        def __init__(self, name: str, node_specs: dict[str, Spec], *, model: bool = True,
                     live: Iterable[str] = ()):
            super().__init__(name)
            self._tables = dict(node_specs)
            self._model_names = list(SPECS) if model else []
            live = set(live)
            self.cfg: dict[str, Any] = {}
            model_values: dict[str, Any] = {}
            for spec_name in self._model_names + list(node_specs):
                spec = node_specs.get(spec_name) or SPECS[spec_name]
                value = self._declare(spec, spec_name not in live)
                if spec_name in node_specs:
                    self.cfg[spec_name] = value
                elif value is not None:
                    model_values[spec_name] = value
            try:
                self.params = make_params(model_values) if model else None
            except ParameterError as exc:
                raise StartupError(str(exc)) from None
            self.add_on_set_parameters_callback(self._validate)
            self.add_post_set_parameters_callback(self._apply)

        def _spec(self, name: str) -> Spec | None:
            return self._tables.get(name) or (SPECS.get(name) if name in self._model_names
                                              else None)

        def _declare(self, spec: Spec, read_only: bool) -> Any:
            from rclpy.exceptions import (InvalidParameterTypeException,
                                          InvalidParameterValueException)
            try:
                value = self.declare_parameter(spec.name, ros_default(spec),
                                               descriptor(spec, read_only)).value
            except (InvalidParameterValueException, InvalidParameterTypeException) as exc:
                given = getattr(self, '_parameter_overrides', {}).get(spec.name)
                given = given.value if given is not None else None
                try:
                    check_value(spec, given)
                except ParameterError as err:
                    raise StartupError(str(err)) from None
                kind = {float: 'a floating point number (write 3.0, not 3)', int:
                        'an integer', str: 'a string', bool: 'true or false'}.get(
                            spec.kind, 'a list')
                raise StartupError(f'parameter {spec.name!r} = {given!r}: must be {kind}'
                                   f' ({type(exc).__name__})') from None
            try:
                return check_value(spec, value)
            except ParameterError as exc:
                raise StartupError(str(exc)) from None

        def _validate(self, parameters):
            from rcl_interfaces.msg import SetParametersResult
            model_changes = {}
            for prm in parameters:
                spec = self._spec(prm.name)
                if spec is None:
                    continue
                try:
                    value = check_value(spec, prm.value)
                except ParameterError as exc:
                    return SetParametersResult(successful=False, reason=str(exc))
                if prm.name in self._model_names:
                    model_changes[prm.name] = value
                else:
                    try:
                        self.check_node_change(prm.name, value)
                    except ParameterError as exc:
                        return SetParametersResult(successful=False, reason=str(exc))
            if model_changes and self.params is not None:
                try:
                    self._with_changes(model_changes)
                except ParameterError as exc:
                    return SetParametersResult(successful=False, reason=str(exc))
            return SetParametersResult(successful=True)

        def _with_changes(self, changes: dict):
            given = {k: v for k, v in self.params.public().items()
                     if not SPECS[k].derived}
            given.update(self.params.given_derived())
            for k, v in changes.items():
                if v is None:
                    given.pop(k, None)
                else:
                    given[k] = v
            return make_params(given)

        def _apply(self, parameters):
            changed, model_changes = set(), {}
            for prm in parameters:
                spec = self._spec(prm.name)
                if spec is None:
                    continue
                value = check_value(spec, prm.value)
                changed.add(prm.name)
                if prm.name in self._model_names:
                    model_changes[prm.name] = value
                else:
                    self.cfg[prm.name] = value
            if model_changes:
                self.params = self._with_changes(model_changes)
            if changed:
                self.get_logger().info('parameters changed: ' + ', '.join(sorted(changed)))
                self.on_parameters_changed(changed)

        # hooks for the nodes
        def check_node_change(self, name: str, value: Any) -> None:
            """Raise ParameterError to reject a change of a node parameter."""

        def on_parameters_changed(self, names: set) -> None:
            """Called after accepted changes; ``self.params``/``self.cfg`` are updated."""

        def on_shutdown(self) -> None:
            """Called once after spinning ended (the context may already be shut down)."""

    return SelforgNode


_SELFORG_NODE = None


def selforg_node():
    """The SelforgNode base class (built on first use so that importing needs no rclpy)."""
    global _SELFORG_NODE
    if _SELFORG_NODE is None:
        _SELFORG_NODE = _node_class()
    return _SELFORG_NODE


# --- main -------------------------------------------------------------------------------------
def make_executor(kind: str | None = None):
    """EventsExecutor (about 3x the message rate of the SingleThreadedExecutor here) unless
    ``kind`` or ARM_SELFORG_EXECUTOR is 'single'."""
    if (kind or os.environ.get('ARM_SELFORG_EXECUTOR', 'events')) == 'single':
        from rclpy.executors import SingleThreadedExecutor
        return SingleThreadedExecutor()
    from rclpy.experimental import EventsExecutor
    return EventsExecutor()


def run(name: str, factory: Callable[[], Any], args: list[str] | None = None, *,
        executor_kind: str | None = None, user_errors: tuple = ()) -> int:
    """Init, build the node, spin until Ctrl-C/SIGTERM/shutdown, clean up in the order that
    leaves no shared-memory segments behind. Returns the exit status: 0, 2 for a start-up
    error (StartupError, ParameterError or one of ``user_errors``, printed as one line)."""
    import signal

    import rclpy
    from rclpy.executors import ExternalShutdownException

    # rclpy's handler shuts the context down and then chains to the Python handler; a no-op
    # there keeps a late KeyboardInterrupt from cutting the cleanup (summary, shm segments).
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: None)
    rclpy.init(args=sys.argv if args is None else args)
    node = executor = None
    status = 0
    try:
        node = factory()
        executor = make_executor(executor_kind)
        executor.add_node(node)
        # spin_once in a loop: EventsExecutor.spin() does not return on SIGINT/SIGTERM here
        context = node.context
        while context.ok():
            try:
                executor.spin_once(timeout_sec=0.1)
            except Exception:
                if context.ok():
                    raise
                break   # a callback was publishing when Ctrl-C/SIGTERM shut the context down
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except (StartupError, ParameterError, *user_errors) as exc:
        print(f'{name}: error: {exc}', file=sys.stderr, flush=True)
        status = 2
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
            node.destroy_node()
        rclpy.try_shutdown()
    return status
