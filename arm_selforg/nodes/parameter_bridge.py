"""The parameter bridge between the Spec tables and ROS parameters.

A node resolves its parameters with :func:`arm_selforg.core.config.resolve` from its ROS
parameter overrides (``--params-file``, ``-p``) over ``config/model.yaml`` and the variant's
preset, exactly as ``arm_selforg simulate`` does, then declares only what it uses
(:mod:`arm_selforg.graph.parameters`), each with its resolved value (derived ones included),
so ``ros2 param dump`` of a node, fed back with ``--params-file``, starts it unchanged.
Descriptors carry unit, range (an exclusive bound as the next representable number) and
source; parameters that are not live are read-only. A ``set_parameters`` call is checked by the
same Spec and cross-parameter rules and rejected with their one-line reason; the node keeps
running.
"""
from __future__ import annotations

import array
import math
from typing import Any

from rcl_interfaces.msg import (FloatingPointRange, IntegerRange, ParameterDescriptor,
                                ParameterType, SetParametersResult)
from rclpy.exceptions import InvalidParameterTypeException, InvalidParameterValueException
from rclpy.parameter import Parameter

from ..core.config import DIFFERS, Layer, resolve
from ..core.params import ParameterError, Spec
from ..graph import parameters as gp
from .entry import StartupError

BIG = 1e300
"""The bound ROS shows for an unbounded side of a float range."""
ROS_TYPES = {'float': ParameterType.PARAMETER_DOUBLE, 'int': ParameterType.PARAMETER_INTEGER,
             'str': ParameterType.PARAMETER_STRING, 'bool': ParameterType.PARAMETER_BOOL,
             'floats': ParameterType.PARAMETER_DOUBLE_ARRAY,
             'names': ParameterType.PARAMETER_STRING_ARRAY}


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


class ParameterBridge:
    """The parameter half of a node (mixed into an rclpy Node, see the module docstring).

    ``self.params``: the resolved model :class:`~arm_selforg.core.params.Params`;
    ``self.cfg``: the node's own settings. Subclasses override :meth:`check_change` and
    :meth:`on_parameters_changed`."""

    def _resolve_parameters(self, name: str) -> dict:
        """Resolve and check ``self.params`` and ``self.cfg`` from the node's overrides
        (StartupError, one line); returns every setting the files give, for the suite's
        rules."""
        self._table = gp.SETTINGS.get(name, {})
        overrides = {k: p.value for k, p in self._parameter_overrides.items()}
        try:
            self._resolution = resolved = resolve(
                [Layer(f'the parameters of /{name}', overrides)], extra=gp.ALL_SETTINGS)
            self.params = resolved.params
            self.cfg = gp.derive_settings(self.params, {
                k: resolved.extra[k] if resolved.extra.get(k) is not None else s.default
                for k, s in self._table.items()})
            # the suite's rules see every setting the files give (e.g. up's arm_driver)
            suite = {**{k: v for k, v in resolved.extra.items() if v is not None}, **self.cfg}
            gp.check_suite(self.params, suite)
        except ParameterError as exc:
            raise StartupError(str(exc)) from None
        return suite

    def _declare_parameters(self, name: str) -> None:
        """Log the resolution's notes, declare what the node uses, check and apply changes."""
        resolved = self._resolution
        variant = self.params.variant_module
        self._model = gp.model_names(name, variant, self.params.arm_module)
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
        self._redeclaring = False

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

    def check_change(self, params, cfg) -> None:
        """Raise ParameterError to reject a change (after the Spec and suite checks)."""

    def on_parameters_changed(self, names: set) -> None:
        """Called after accepted changes; ``self.params`` and ``self.cfg`` are updated."""
