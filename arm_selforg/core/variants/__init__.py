"""The dissipation variants, one module each (ED Eq. (6), TP Eq. (7), AT Eq. (8), DT Eq. (10)).

A variant module defines (see ``ed.py``; ``README.md``, "Adding a variant"):

* ``NAME`` -- the value of the parameter ``variant`` that selects it;
* ``STATE`` -- its dissipation state, ``((name, unit, description), ...)``, may be empty;
* ``PARAMETERS`` -- its own parameters as :class:`~arm_selforg.core.params.Spec` rows;
* ``initial_state(params) -> tuple`` -- the state at t = 0;
* ``dissipation(s, U, p) -> f`` and ``rates(s, U, p) -> ds/dt`` -- its equations, decorated
  with :func:`arm_selforg.core.jit.equation`; ``s`` is the state tuple, ``U`` the potential,
  ``p`` the kernel's parameter tuple (``p.tau_f``, ``p.E_t``, ...);
* optionally ``DERIVED`` (names) with ``derived(params) -> {name: value}``: quantities the
  equations use, computed once per run (ED's mu = mu_U_m / U_m); ``bias_rate(b, w, nearest,
  following, next_up, p) -> db/dt`` (per-object biases of Eq. (10); ``next_up``: the object
  before this one, index i - 1 mod n, is the nearest), ``object_weights(params) ->
  [w_i]`` and ``check(values)`` (cross-parameter rules).

Its preset values are a parameter file: ``config/<name>.yaml`` for the built-in ones, the file
``<module>.yaml`` beside a module outside the package. Selecting one: ``variant: ED`` (the
built-ins, found here by their ``NAME``) or ``variant: my_package.my_variant`` (an import path).
"""
from __future__ import annotations

import importlib
import os
import pkgutil
from functools import lru_cache

from ..jit import CORE_KEY, source_hash
from ..params import COMMON, ParameterError, Spec
from ..paths import builtin_preset

REQUIRED = ('NAME', 'STATE', 'PARAMETERS', 'initial_state', 'dissipation', 'rates')
RESERVED = ('t', 'step', 'alpha', 'beta', 'v_alpha', 'v_beta', 'U', 'f', 'v_arm', 'following',
            'nearest', 'E_t', 'v_tar_max')
"""Names of the trace and internals columns a variant's state must not take (nor ``R_i``,
``x_i``, ``y_i``, ``b_i``)."""


class Variant:
    """A loaded variant module, checked, with what the kernels and the configuration need."""

    def __init__(self, module, name: str):
        missing = [a for a in REQUIRED if not hasattr(module, a)]
        if missing:
            raise ParameterError(f"variant module {module.__name__!r} lacks "
                                 f"{', '.join(missing)} (see arm_selforg/core/variants)")
        self.module = module
        self.name = name
        """The value of ``variant`` that selects it: NAME (built-in) or the import path."""
        self.label = str(module.NAME)
        self.state = tuple(tuple(s) for s in module.STATE)
        self.parameters: dict[str, Spec] = {s.name: s for s in module.PARAMETERS}
        clash = sorted(set(self.parameters) & set(COMMON))
        if clash:
            raise ParameterError(f'variant {name}: parameters {clash} are common ones')
        for state in self.state_names:
            if state in RESERVED or state[:2] in ('R_', 'x_', 'y_', 'b_') or \
                    not state.isidentifier():
                raise ParameterError(f'variant {name}: state name {state!r} is taken by a '
                                     'column of the trace or the internals row')
        for spec in self.parameters.values():
            if spec.kind == 'int' and (spec.lo is None or spec.hi is None):
                raise ParameterError(f'variant {name}: integer parameter {spec.name!r} needs '
                                     'lo and hi')
        self.initial_state = module.initial_state
        self.dissipation = module.dissipation
        self.rates = module.rates
        self.bias_rate = getattr(module, 'bias_rate', None)
        self.derived_names = tuple(getattr(module, 'DERIVED', ()))
        self._derived = getattr(module, 'derived', None)
        taken = set(COMMON) | set(self.parameters) | {'E_t'}
        if set(self.derived_names) & taken or (self.derived_names and self._derived is None):
            raise ParameterError(f'variant {name}: DERIVED {self.derived_names} needs '
                                 'derived(params) and names no parameter has')
        self._weights = getattr(module, 'object_weights', None)
        self._check = getattr(module, 'check', None)
        self.source = os.path.abspath(module.__file__)
        self.key = CORE_KEY + '-' + source_hash([self.source])
        """Cache key of this variant's kernels: the core's source and the module's."""

    @property
    def state_names(self) -> tuple[str, ...]:
        return tuple(s[0] for s in self.state)

    def derived(self, params) -> dict:
        """The values of ``DERIVED`` for ``params``."""
        values = dict(self._derived(params)) if self._derived else {}
        if set(values) != set(self.derived_names):
            raise ParameterError(f'variant {self.name}: derived() gave {sorted(values)}, '
                                 f'DERIVED names {list(self.derived_names)}')
        return values

    def weights(self, params) -> list[float]:
        """Per-object weights handed to ``bias_rate`` (all 1 without ``object_weights``)."""
        return list(self._weights(params)) if self._weights else [1.0] * params.n_targets

    def check(self, values) -> None:
        if self._check is not None:
            self._check(values)

    def preset_path(self) -> str | None:
        """The variant's preset parameter file, or None."""
        if self.module.__name__.startswith(__name__ + '.'):
            return builtin_preset(self.label)
        path = os.path.splitext(self.source)[0] + '.yaml'
        return path if os.path.isfile(path) else None

    def __repr__(self):
        return f'<variant {self.name} ({self.module.__name__})>'


def builtin_names() -> dict[str, str]:
    """NAME -> module name of the variants in this package."""
    out = {}
    for info in pkgutil.iter_modules(__path__):
        out[info.name.upper()] = f'{__name__}.{info.name}'
    return out     # NAME is the module name in capitals (ed.py: ED); _load checks it


def load(name) -> Variant:
    """The variant selected by ``name`` (a built-in NAME or an import path), or
    ParameterError naming the parameter and what is allowed."""
    if not isinstance(name, str) or not name:
        raise ParameterError(f"parameter 'variant' = {name!r}: allowed "
                             f"{', '.join(builtin_names())} or the import path of a variant "
                             'module')
    return _load(name)


@lru_cache(maxsize=None)
def _load(name: str) -> Variant:
    builtins = builtin_names()
    try:
        module = importlib.import_module(builtins.get(name, name))
    except ImportError as exc:
        raise ParameterError(f"parameter 'variant' = {name!r}: allowed {', '.join(builtins)} "
                             f'or the import path of a variant module ({exc})') from None
    except Exception as exc:        # the module itself is broken: say where
        raise ParameterError(f"parameter 'variant' = {name!r}: the module fails to import: "
                             f'{type(exc).__name__}: {exc}') from None
    variant = Variant(module, name)
    if name in builtins and variant.label != name:
        raise ParameterError(f'variant module {module.__name__}: NAME is {variant.label!r}, '
                             f'expected {name!r}')
    return variant


def all_parameters() -> dict[str, Spec]:
    """Every built-in variant's parameters (the first definition of a shared name)."""
    out: dict[str, Spec] = {}
    for name in builtin_names():
        for k, s in load(name).parameters.items():
            out.setdefault(k, s)
    return out
