"""Every model parameter in one place: name, default, unit, allowed range, where it comes from.

The same table serves the headless simulator (``arm_selforg simulate``), the ROS nodes (their
parameter descriptors are built from it) and the experiments. Values from the paper cite it as
"Eq. (n)", "Table 1" or "Parameters" (the section of that name); our own choices cite
``docs/CHOICES.md``.

Parameter files are standard ROS 2 parameter YAML (``/**: ros__parameters: {...}``); every
``ros__parameters`` block found in a file is merged, node-specific blocks after ``/**``.
"""
from __future__ import annotations

import math
import re
from dataclasses import dataclass, field
from typing import Any

import yaml

VARIANTS = ('ED', 'TP', 'AT', 'DT')
"""Dissipation variants: ED Eq. (6), TP Eq. (7), AT Eq. (8); DT = distinguishable targets,
Eq. (10) with constant dissipation (our extension, docs/CHOICES.md)."""
TARGET_MOTIONS = ('M-PV', 'M-CV', 'fixed')
INTEGRATORS = ('euler', 'rk4')


class ParameterError(ValueError):
    """A parameter has a wrong type or a value outside its allowed range."""


@dataclass(frozen=True)
class Spec:
    """One parameter: its default, unit, allowed range and source."""

    name: str
    default: Any
    unit: str
    description: str
    source: str
    lo: float | None = None            # lower bound
    hi: float | None = None            # upper bound
    lo_open: bool = False              # True: value must be > lo (not >=)
    choices: tuple = ()                # for strings
    kind: type = float                 # float, int, str, list (of floats)
    derived: str = ''                  # how the default follows from others when not given

    def range_text(self) -> str:
        if self.choices:
            return 'one of ' + ', '.join(self.choices)
        if self.kind is list:
            return 'a list of numbers'
        left = '(' if self.lo_open else '['
        lo = '-inf' if self.lo is None else repr(self.lo)
        hi = 'inf' if self.hi is None else repr(self.hi)
        return f'{left}{lo}, {hi}]'

    def check(self, value: Any) -> Any:
        """Return ``value`` converted to this parameter's type, or raise ParameterError."""
        bad = f'parameter {self.name!r} = {value!r}'
        if self.kind is str:
            if not isinstance(value, str) or value not in self.choices:
                raise ParameterError(f'{bad}: allowed {self.range_text()}')
            return value
        if self.kind is list:
            if not isinstance(value, (list, tuple)) or not all(
                    isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)
                    for v in value):
                raise ParameterError(f'{bad}: allowed {self.range_text()}')
            return [float(v) for v in value]
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ParameterError(f'{bad}: must be a number ({self.kind.__name__}), '
                                 f'allowed {self.range_text()}')
        if self.kind is int:
            if isinstance(value, float) and not value.is_integer():
                raise ParameterError(f'{bad}: must be a whole number, allowed {self.range_text()}')
            value = int(value)
        else:
            value = float(value)
        if not math.isfinite(value):
            raise ParameterError(f'{bad}: must be finite, allowed {self.range_text()}')
        if self.lo is not None and (value < self.lo or (self.lo_open and value == self.lo)):
            raise ParameterError(f'{bad} is out of range: allowed {self.range_text()} {self.unit}'
                                 .rstrip())
        if self.hi is not None and value > self.hi:
            raise ParameterError(f'{bad} is out of range: allowed {self.range_text()} {self.unit}'
                                 .rstrip())
        return value


def _s(*args, **kw) -> Spec:
    return Spec(*args, **kw)


SPECS: dict[str, Spec] = {s.name: s for s in [
    # --- which model -----------------------------------------------------------------------
    _s('variant', 'ED', '', 'dissipation function dynamics', 'Eqs. (6)-(8); DT: Eq. (10)',
       choices=VARIANTS, kind=str),
    _s('integrator', 'euler', '', 'time stepping scheme', 'Parameters (explicit Euler, dt=0.01); '
       'rk4: docs/CHOICES.md', choices=INTEGRATORS, kind=str),
    _s('dt', 0.01, 's', 'integration time step', 'Parameters', lo=0.0, hi=1.0, lo_open=True),
    _s('seed', 0, '', 'seed of the numpy Generator (PCG64) for the targets', 'docs/CHOICES.md',
       lo=0, hi=2**63 - 1, kind=int),
    # --- arm, Eqs. (1)-(2) -------------------------------------------------------------------
    _s('l1', 1.0, 'm', 'upper arm length', 'Parameters', lo=0.0, hi=100.0, lo_open=True),
    _s('l2', 1.0, 'm', 'forearm length', 'Parameters', lo=0.0, hi=100.0, lo_open=True),
    # --- potential, Eqs. (3)-(4) ----------------------------------------------------------
    _s('U_m', 17.0, 'J', 'maximal value of the potential U', 'Parameters',
       lo=0.0, hi=1e4, lo_open=True),
    _s('E_t_over_U_m', 0.05, '1', 'reference energy E_t in units of U_m', 'Parameters',
       lo=0.0, hi=1.0, lo_open=True),
    _s('kappa_R', 1.0, '1', 'maximum of the distance squashing T(R)', 'Parameters',
       lo=0.0, hi=100.0, lo_open=True),
    _s('s_R', None, 'm', 'scale of the distance squashing T(R)', 'Parameters',
       lo=0.0, hi=100.0, lo_open=True, derived='sqrt(3/n_targets) * (l1 + l2) / 2'),
    # --- velocity squashing, Eq. (5), Table 1 -----------------------------------------------
    _s('kappa_v', 2.8, 'rad/s', 'maximal joint speed T(v)', 'Table 1',
       lo=0.0, hi=1e3, lo_open=True),
    _s('s_v', 1.0, 'rad/s', 'scale of the velocity squashing T(v)', 'Table 1',
       lo=0.0, hi=1e3, lo_open=True),
    # --- dissipation, Eqs. (6)-(8), Table 1 -------------------------------------------------
    _s('mu_U_m', 25.0, '1', 'mu in units of 1/U_m (ED, AT)', 'Table 1', lo=0.0, hi=1e4),
    _s('tau_f', 1.2, 's', 'time constant of f0 (ED) or f (TP)', 'Table 1',
       lo=0.0, hi=1e6, lo_open=True),
    _s('tau_T', 4.0, 's', 'time constant of the trailing potential U_T (TP)', 'Table 1',
       lo=0.0, hi=1e6, lo_open=True),
    _s('tau_theta', 1.0, 's', 'time constant of the threshold U_theta (AT)', 'Table 1',
       lo=0.0, hi=1e6, lo_open=True),
    _s('f_0', 0.5, '1/s', 'AT: overall scale of f; DT: the constant dissipation (negative)',
       'Table 1 (AT); docs/CHOICES.md (DT)', lo=-1e3, hi=1e3),
    # --- distinguishable targets (DT), Eq. (10): our extension ------------------------------
    _s('tau_b_up', 15.0, 's', 'DT: time constant for the bias b_i to grow while target i is '
       'followed', 'docs/CHOICES.md', lo=0.0, hi=1e6, lo_open=True),
    _s('tau_b_down', 30.0, 's', 'DT: time constant for b_i to relax back to 0',
       'docs/CHOICES.md', lo=0.0, hi=1e6, lo_open=True),
    _s('b_max', 0.6, 'm', 'DT: bias reached by a target followed for long', 'docs/CHOICES.md',
       lo=0.0, hi=100.0),
    _s('b_weights', [], '1', 'DT: per-target gain of the bias growth (empty: all 1)',
       'docs/CHOICES.md', kind=list),
    # --- initial state (the paper does not give one) ---------------------------------------
    _s('alpha0', 0.0, 'rad', 'initial angle alpha', 'docs/CHOICES.md', lo=-1e3, hi=1e3),
    _s('beta0', 1.5707963267948966, 'rad', 'initial angle beta', 'docs/CHOICES.md',
       lo=-1e3, hi=1e3),
    _s('v_alpha0', 0.0, 'rad/s', 'initial v_alpha', 'docs/CHOICES.md', lo=-1e3, hi=1e3),
    _s('v_beta0', 0.0, 'rad/s', 'initial v_beta', 'docs/CHOICES.md', lo=-1e3, hi=1e3),
    # --- moving objects (M-PV / M-CV) -------------------------------------------------------
    _s('n_targets', 3, '', 'number of objects n', 'Parameters', lo=1, hi=64, kind=int),
    _s('target_motion', 'M-PV', '', 'object motion: polar (M-PV) or Cartesian (M-CV) '
       'velocity draws, or fixed objects', 'section "Moving objects"', choices=TARGET_MOTIONS,
       kind=str),
    _s('v_max', 0.1, 'm/s', 'maximal object speed (M-PV) or velocity component (M-CV); '
       'the paper\'s a = b = v_max * dt = 0.001 per step', 'section "Moving objects", S1 Video',
       lo=0.0, hi=100.0),
    _s('t_max', 10.0, 's', 'a velocity is held for a time drawn uniformly in [0, t_max]',
       'section "Moving objects"', lo=0.0, hi=1e6, lo_open=True),
    _s('r_area', None, 'm', 'objects stay in a disc of this radius (reflecting)',
       'section "Moving objects"', lo=0.0, hi=100.0, lo_open=True, derived='l1 + l2'),
    _s('target_positions', [], 'm', 'initial object positions x1, y1, x2, y2, ... '
       '(empty: uniform in the disc)', 'Fig. 7: one object at (3/8, 3/8) L', kind=list),
    # --- following criterion, Eq. (9) -------------------------------------------------------
    _s('v_tar_max', None, 'm/s', 'maximal object speed in the criterion |v_arm| < v_tar_max',
       'Eq. (9)', lo=0.0, hi=1e3, derived='v_max (M-PV), sqrt(2) v_max (M-CV), 0 (fixed)'),
]}


@dataclass(frozen=True)
class Params:
    """A complete, validated parameter set (all derived values filled in)."""

    values: dict = field(default_factory=dict)

    def __getattr__(self, name: str) -> Any:
        try:
            return self.values[name]
        except KeyError:
            raise AttributeError(name) from None

    @property
    def L(self) -> float:
        """Arm reach l1 + l2 (m)."""
        return self.l1 + self.l2

    @property
    def E_t(self) -> float:
        """Reference energy (J), Parameters: E_t = 0.05 U_m."""
        return self.E_t_over_U_m * self.U_m

    @property
    def mu(self) -> float:
        """mu (1/J), Table 1 gives mu U_m."""
        return self.mu_U_m / self.U_m

    def replace(self, **changes: Any) -> 'Params':
        """A new validated set with ``changes``; derived values are derived again unless given."""
        given = {k: v for k, v in self.values.items() if k not in self._derived_names()}
        given.update(self.given_derived())
        given.update(changes)
        return make_params(given)

    def given_derived(self) -> dict:
        return dict(self.values.get('_given_derived', {}))

    @staticmethod
    def _derived_names() -> set:
        return {n for n, s in SPECS.items() if s.derived} | {'_given_derived'}

    def public(self) -> dict:
        """Values without internal keys, for JSON output."""
        return {k: v for k, v in self.values.items() if not k.startswith('_')}


def make_params(given: dict | None = None) -> Params:
    """Validate ``given`` (name -> value) against SPECS and fill defaults and derived values."""
    given = dict(given or {})
    unknown = sorted(set(given) - set(SPECS) - {'_given_derived'})
    if unknown:
        raise ParameterError(f'unknown parameter(s): {", ".join(unknown)}; '
                             f'known: {", ".join(sorted(SPECS))}')
    given.pop('_given_derived', None)
    values: dict[str, Any] = {}
    for name, spec in SPECS.items():
        if spec.derived:
            continue
        values[name] = spec.check(given[name]) if name in given else spec.default
    given_derived = {}
    for name in ('s_R', 'r_area', 'v_tar_max'):
        if name in given and given[name] is not None:
            values[name] = SPECS[name].check(given[name])
            given_derived[name] = values[name]
    n = values['n_targets']
    L = values['l1'] + values['l2']
    values.setdefault('s_R', math.sqrt(3.0 / n) * L / 2.0)
    values.setdefault('r_area', L)
    speed = {'M-PV': 1.0, 'M-CV': math.sqrt(2.0), 'fixed': 0.0}[values['target_motion']]
    values.setdefault('v_tar_max', speed * values['v_max'])
    values['_given_derived'] = given_derived
    pos = values['target_positions']
    if pos:
        if len(pos) != 2 * n:
            raise ParameterError(f'parameter \'target_positions\' has {len(pos)} numbers: '
                                 f'allowed exactly 2 * n_targets = {2 * n} (x, y per object)')
        for i in range(n):
            if math.hypot(pos[2 * i], pos[2 * i + 1]) > values['r_area']:
                raise ParameterError(
                    f'parameter \'target_positions\' object {i} at ({pos[2 * i]}, '
                    f'{pos[2 * i + 1]}) lies outside the disc r_area = {values["r_area"]}')
    w = values['b_weights']
    if w and len(w) != n:
        raise ParameterError(f'parameter \'b_weights\' has {len(w)} numbers: allowed empty or '
                             f'exactly n_targets = {n}')
    if values['target_motion'] == 'fixed' and not pos:
        raise ParameterError('parameter \'target_motion\' = \'fixed\' needs '
                             '\'target_positions\' (x1, y1, ...)')
    return Params(values)


class YamlLoader(yaml.SafeLoader):
    """yaml.SafeLoader that also reads ``1e-3``, ``2e1``, ``1.5e3`` as numbers.

    PyYAML follows YAML 1.1, where a float needs a dot and a signed exponent, so ``2e1`` would
    be the string '2e1'; ROS 2's own parameter parser (and YAML 1.2) read it as a double."""


YamlLoader.add_implicit_resolver(
    'tag:yaml.org,2002:float',
    re.compile(r'^[-+]?(?:[0-9]+(?:\.[0-9]*)?|\.[0-9]+)[eE][-+]?[0-9]+$'),
    list('-+0123456789.'))


def load_yaml(stream):
    """Parse YAML text or a file object with :class:`YamlLoader`."""
    return yaml.load(stream, Loader=YamlLoader)


def read_parameter_file(path: str) -> dict:
    """Merge every ``ros__parameters`` block of a ROS 2 parameter YAML file ('/**' first)."""
    try:
        with open(path, encoding='utf-8') as fh:
            doc = load_yaml(fh)
    except FileNotFoundError:
        raise ParameterError(f'parameter file {path!r} does not exist') from None
    except UnicodeDecodeError:
        raise ParameterError(f'parameter file {path!r} is not UTF-8 text') from None
    except OSError as exc:
        raise ParameterError(f'parameter file {path!r} cannot be read: '
                             f'{exc.strerror or exc}') from None
    except yaml.YAMLError as exc:
        raise ParameterError(f'parameter file {path!r} is not valid YAML: '
                             f'{str(exc).splitlines()[0]}') from None
    if not isinstance(doc, dict):
        raise ParameterError(f'parameter file {path!r}: expected a mapping of node names to '
                             '{ros__parameters: {...}}')
    blocks = []
    for node, body in doc.items():
        if not isinstance(body, dict) or not isinstance(body.get('ros__parameters'), dict):
            raise ParameterError(f'parameter file {path!r}: node entry {node!r} has no '
                                 '\'ros__parameters\' mapping')
        blocks.append((0 if node == '/**' else 1, body['ros__parameters']))
    merged: dict = {}
    for _, block in sorted(blocks, key=lambda b: b[0]):
        merged.update(block)
    return merged


def model_parameters(merged: dict) -> dict:
    """The entries of a merged parameter block that belong to the model (SPECS)."""
    return {k: v for k, v in merged.items() if k in SPECS}


def load_params(path: str, **overrides: Any) -> Params:
    """Read a parameter file, keep the model's parameters, apply overrides, validate."""
    given = model_parameters(read_parameter_file(path))
    given.update({k: v for k, v in overrides.items() if v is not None})
    return make_params(given)
