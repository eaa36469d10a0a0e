"""What a parameter is (:class:`Spec`), the model's common parameters, and a resolved set.

Each parameter is declared once, as a :class:`Spec` row with its unit, allowed range and
source: the common ones below (arm, potential, objects, criterion, integration), each
dissipation variant's own in its module (:mod:`.variants`), the nodes' own in
:mod:`arm_selforg.graph.parameters`. Values live elsewhere: the paper's presets in
``config/model.yaml`` and ``config/<variant>.yaml`` (the only home of those numbers), the
nodes' defaults in their rows. :mod:`.config` reads files and overrides into a validated
:class:`Params`.

Sources: "Eq. (n)", "Table 1", "Parameters" (the paper's section of that name); our own
choices cite ``docs/CHOICES.md``.
"""
from __future__ import annotations

import difflib
import math
import sys
from dataclasses import dataclass
from typing import Any, Mapping

from .names import ARM_KINDS, CRITERIA, INTEGRATORS, MOTIONS

KINDS = ('float', 'int', 'str', 'bool', 'floats', 'names')


class ParameterError(ValueError):
    """A parameter is unknown, has a wrong type or a value outside its allowed range."""


@dataclass(frozen=True)
class Spec:
    """One parameter: unit, allowed range, source; ``default`` only where no preset file holds
    the value (node settings); ``derived`` says how an unset value follows from others."""

    name: str
    unit: str
    description: str
    source: str
    kind: str = 'float'
    lo: float | None = None
    hi: float | None = None
    lo_open: bool = False              # True: value must be > lo
    choices: tuple = ()                # allowed strings ('str' only; empty: free text)
    default: Any = None
    derived: str = ''
    why: str = ''                      # the reason for the range's bounds (docs/CHOICES.md)

    def __post_init__(self):
        assert self.kind in KINDS, self.kind

    def range_text(self) -> str:
        """The allowed values as shown in every error and descriptor, e.g. '(0.0, 100.0] m'."""
        if self.kind == 'str':
            return 'one of ' + ', '.join(self.choices) if self.choices else 'a string'
        if self.kind == 'bool':
            return 'true or false'
        if self.kind == 'floats':
            return 'a list of floating-point numbers'
        if self.kind == 'names':
            return 'a non-empty list of names'
        left = '(' if self.lo_open else '['
        lo = '-inf' if self.lo is None else repr(self.lo)
        hi = 'inf' if self.hi is None else repr(self.hi)
        return f'{left}{lo}, {hi}] {self.unit}'.rstrip()

    def check(self, value: Any) -> Any:
        """``value`` as this parameter's type, or ParameterError naming it and the range.

        As in ROS 2, an integer is not a floating-point number (write 17.0, not 17)."""
        bad = f'parameter {self.name!r} = {value!r}'
        if self.kind == 'str':
            if not isinstance(value, str) or (self.choices and value not in self.choices):
                raise ParameterError(f'{bad}: allowed {self.range_text()}')
            return value
        if self.kind == 'bool':
            if not isinstance(value, bool):
                raise ParameterError(f'{bad}: allowed {self.range_text()}')
            return value
        if self.kind == 'names':
            if not isinstance(value, (list, tuple)) or not value or \
                    not all(isinstance(v, str) and v for v in value):
                raise ParameterError(f'{bad}: allowed {self.range_text()}')
            return [str(v) for v in value]
        if self.kind == 'floats':
            if not isinstance(value, (list, tuple)) or not all(
                    isinstance(v, float) and math.isfinite(v) and not subnormal(v)
                    for v in value):
                hint = ' (write 1.0, not 1)' if isinstance(value, (list, tuple)) and any(
                    isinstance(v, int) and not isinstance(v, bool) for v in value) else ''
                raise ParameterError(f'{bad}: allowed {self.range_text()}{hint}')
            return [float(v) for v in value]
        if self.kind == 'float':
            if isinstance(value, int) and not isinstance(value, bool):
                raise ParameterError(f'{bad}: must be a floating-point number (write '
                                     f'{float(value)!r}), allowed {self.range_text()}')
            if not isinstance(value, float):
                raise ParameterError(f'{bad}: must be a floating-point number, allowed '
                                     f'{self.range_text()}')
            if not math.isfinite(value):
                raise ParameterError(f'{bad}: must be finite, allowed {self.range_text()}')
        else:   # int
            if isinstance(value, float) and value.is_integer():
                raise ParameterError(f'{bad}: must be an integer (write {int(value)}), '
                                     f'allowed {self.range_text()}')
            if isinstance(value, bool) or not isinstance(value, int):
                raise ParameterError(f'{bad}: must be an integer, allowed {self.range_text()}')
        if (self.lo is not None and (value < self.lo or (self.lo_open and value == self.lo))) \
                or (self.hi is not None and value > self.hi):
            raise ParameterError(f'{bad} is out of range: allowed {self.range_text()}')
        if self.kind == 'float' and subnormal(value):
            raise ParameterError(f'{bad} is subnormal (nonzero below {sys.float_info.min:.3g} '
                                 f'in magnitude): allowed {self.range_text()}')
        return value


def subnormal(x: float) -> bool:
    """A nonzero float below the smallest normal double: refused everywhere, since ROS 2's
    parameter file parser does not read it as a number and products with it underflow."""
    return x != 0.0 and abs(x) < sys.float_info.min


def check_relaxation(values: Mapping, name: str) -> None:
    """A relaxation x' = (y - x) / tau stepped by Euler or RK4 with dt > 2 tau grows without
    bound (the step multiplies x - y by 1 - dt / tau): ParameterError unless tau >= dt / 2."""
    if values[name] < values['dt'] / 2:
        raise ParameterError(f"parameter {name!r} = {values[name]!r} is below dt / 2 = "
                             f"{values['dt'] / 2!r} s: its relaxation would grow without bound "
                             f"at dt = {values['dt']!r} s; allowed >= dt / 2")


HYSTERESIS_BAND = 0.5
"""criterion_band of criterion hysteresis unless given (docs/CHOICES.md)."""
TAU_GAP = 1.0
"""tau_gap (s) of criterion gap unless given (docs/CHOICES.md)."""
CRITERION_PARAMETERS = ('criterion', 'criterion_band', 'tau_gap')
"""The metrics' parameters (with dt, which G = tau_gap / dt needs)."""


def _f(name, unit, description, source, lo=None, hi=None, lo_open=False, derived='', why=''):
    return Spec(name, unit, description, source, 'float', lo, hi, lo_open, derived=derived,
                why=why)


DIVIDES = 'a scale that divides (docs/CHOICES.md, "Meaningful ranges")'
TIME_CONSTANT = {'lo': 1e-6, 'hi': 1e6,
                 'why': 'divides its rate: below 1 us the rate overflows the state within a '
                        'run (docs/CHOICES.md, "Meaningful ranges")'}
"""Range of every time constant (tau_f, tau_T, tau_theta, DT's tau_b_up, tau_b_down):
``Spec(..., **TIME_CONSTANT)``; a relaxation's Euler step also needs tau >= dt / 2 (the
variant's check)."""


COMMON: dict[str, Spec] = {s.name: s for s in [
    # --- which model and how it is integrated ---------------------------------------------------
    Spec('variant', '', 'dissipation function dynamics: a module of arm_selforg.core.variants '
         '(ED, TP, AT, DT) or the import path of a module written like them',
         'Eqs. (6)-(8); DT: Eq. (10), docs/CHOICES.md', 'str'),
    Spec('integrator', '', 'time stepping scheme', 'Parameters (explicit Euler); rk4: '
         'docs/CHOICES.md', 'str', choices=INTEGRATORS),
    Spec('arm', '', "the arm kind: the paper's planar 2-joint arm, or a serial chain read from "
         'a URDF (robot_description)', 'Eqs. (1)-(2); chain: docs/CHOICES.md', 'str',
         choices=ARM_KINDS),
    _f('dt', 's', 'integration time step', 'Parameters', 1e-6, 1.0,
       why='the nodes stamp step k at k dt in integer nanoseconds and tau_gap / dt is a step '
           'count: dt >= 1 us keeps both exact (docs/CHOICES.md, "Meaningful ranges")'),
    Spec('seed', '', 'seed of the numpy Generator (PCG64) of the objects; with noise_seed, '
         'of the noise', 'docs/CHOICES.md', 'int', 0, 2**63 - 1),
    # --- potential, Eqs. (3)-(4) --------------------------------------------------------------
    _f('U_m', 'J', 'maximal value of the potential U', 'Parameters', 1e-6, 1e4,
       why='mu = mu_U_m / U_m (Table 1) divides by it: U_m >= 1e-6 J keeps mu <= 1e10 1/J'),
    _f('E_t_over_U_m', '1', 'reference energy E_t in units of U_m', 'Parameters', 0.0, 1.0,
       True),
    _f('kappa_R', '1', 'maximum of the distance squashing T(R)', 'Parameters', 0.01, 100.0,
       why='U = U_m prod_i T^2(R_i) (Eq. (3)) multiplies up to 128 factors of kappa_R: '
           '[0.01, 100] keeps the product a normal number (1e-256 .. 1e256)'),
    _f('s_R', 'm', 'scale of the distance squashing T(R)', 'Parameters', 1e-4, 100.0,
       derived='sqrt(3/n_targets) L/2, L the reach (planar: l1 + l2)',
       why="R / s_R and the well's slope 2 kappa_R^2 / s_R^2 (Eq. (4)): " + DIVIDES),
    # --- velocity squashing of Eq. (5) ----------------------------------------------------
    _f('kappa_v', 'rad/s', 'maximal joint speed T(v)', 'Table 1', 1e-3, 1e3,
       why='the largest joint speed: below 1 mrad/s the arm stalls (moves less than 1 degree '
           'in 10 s)'),
    _f('s_v', 'rad/s', 'scale of the velocity squashing T(v)', 'Table 1', 1e-6, 1e3,
       why='v / s_v in T(v) = kappa_v tanh(v / s_v) (Eq. (4)): ' + DIVIDES),
    # --- noise (the paper has none; core/noise.py) ------------------------------------------
    _f('sigma_v', 'rad/s/sqrt(s)', 'Langevin noise on each joint velocity of Eq. (5): sigma_v '
       'sqrt(dt) N(0, 1) per step (Euler-Maruyama)', 'docs/CHOICES.md (Noise)', 0.0, 1e3),
    _f('sigma_x', 'm', 'noise on the sensed object positions: sigma_x N(0, 1) per coordinate '
       'and step', 'docs/CHOICES.md (Noise)', 0.0, 100.0),
    Spec('noise_seed', '', 'seed of the noise (with seed: runs of different seeds get '
         'independent noise)', 'docs/CHOICES.md (Noise)', 'int', 0, 2**63 - 1),
    # --- moving objects -----------------------------------------------------------------------
    Spec('n_targets', '', 'number of objects n', 'Parameters', 'int', 1, 64),
    Spec('target_motion', '', 'object motion: polar (M-PV) or Cartesian (M-CV) velocity '
         'draws, or resting objects', 'section "Moving objects"', 'str', choices=MOTIONS),
    _f('v_max', 'm/s', "maximal object speed (M-PV) or velocity component (M-CV); the paper's "
       'a = b = v_max dt = 0.001 per step', 'section "Moving objects", S1 Video', 0.0, 100.0),
    _f('t_max', 's', 'a velocity is held for a time drawn uniformly in [0, t_max]',
       'section "Moving objects"', 1e-6, 1e6,
       why='segments shorter than 1 us would draw a new velocity every step of any dt'),
    _f('r_area', 'm', 'objects stay in a disc of this radius (reflecting)',
       'section "Moving objects"', 1e-3, 100.0, derived='L, the reach (planar: l1 + l2)',
       why='the reflection divides by |m| > r_area; 1 mm as the smallest arm (l1, l2)'),
    Spec('target_positions', 'm', 'initial object positions x1, y1, x2, y2, ... (unset or '
         'empty: uniform in the disc)', 'Fig. 7: one object at (3/8, 3/8) L', 'floats'),
    # --- following criterion, Eq. (9) ---------------------------------------------------------
    _f('v_tar_max', 'm/s', 'maximal object speed in the criterion |v_arm| < v_tar_max',
       'Eq. (9)', 0.0, 1e3, derived='v_max (M-PV), sqrt(2) v_max (M-CV), 0 (fixed)'),
    # --- the metrics' following criterion (docs/CHOICES.md, "Following criterion") --------
    Spec('criterion', '', "the following criterion of P_close, P_new and the episodes: eq9 "
         "(the paper's), hysteresis (Eq. (9)'s thresholds widened by 1 + criterion_band while "
         'it holds) or gap (gaps shorter than tau_gap merged into the episode)',
         'Eq. (9); hysteresis, gap: docs/CHOICES.md', 'str', choices=CRITERIA),
    _f('criterion_band', '1', 'hysteresis: E_t and v_tar_max are widened by the factor '
       '1 + criterion_band while the criterion holds', 'docs/CHOICES.md', 0.0, 10.0,
       derived=f'{HYSTERESIS_BAND} for criterion hysteresis, else 0'),
    _f('tau_gap', 's', 'gap: gaps shorter than this (in steps: tau_gap / dt rounded) are '
       'merged into the episode', 'docs/CHOICES.md', 0.0, 100.0,
       derived=f'{TAU_GAP} s for criterion gap, else 0'),
]}
"""The parameters every variant shares, in the order of a parameter file."""


MU_U_M = Spec('mu_U_m', '1', 'mu in units of 1/U_m (ED, AT)', 'Table 1', lo=0.0, hi=1e4,
              why='exp(-mu U) = exp(-mu_U_m U / U_m) only underflows to 0 (a flat f), never '
                  'overflows, for mu_U_m >= 0')
"""ED's and AT's mu, as Table 1 gives it; the equations use :func:`mu` = mu_U_m / U_m."""


def mu(params) -> dict:
    """The derived quantity mu (1/J) = mu_U_m / U_m of a variant with MU_U_M (its DERIVED)."""
    return {'mu': params.mu_U_m / params.U_m}


def derive(values: dict, reach: float) -> dict:
    """Fill the derived parameters that ``values`` leaves unset (``Spec.derived``); ``reach``
    is the arm's L (m: the paper's l1 + l2, a chain's bound of |r - base|)."""
    out = dict(values)
    L = reach
    if out.get('s_R') is None:
        out['s_R'] = math.sqrt(3.0 / out['n_targets']) * L / 2.0
    if out.get('r_area') is None:
        out['r_area'] = L
    if out.get('v_tar_max') is None:
        speed = {'M-PV': 1.0, 'M-CV': math.sqrt(2.0), 'fixed': 0.0}[out['target_motion']]
        out['v_tar_max'] = speed * out['v_max']
    crit = out.get('criterion')
    if out.get('criterion_band') is None:
        out['criterion_band'] = HYSTERESIS_BAND if crit == 'hysteresis' else 0.0
    if out.get('tau_gap') is None:
        out['tau_gap'] = TAU_GAP if crit == 'gap' else 0.0
    return out


def check_common(values: Mapping) -> None:
    """Rules that tie common parameters together (ParameterError naming them)."""
    n, pos = values['n_targets'], values.get('target_positions') or []
    if pos:
        if len(pos) != 2 * n:
            raise ParameterError(f"parameter 'target_positions' has {len(pos)} numbers: "
                                 f'allowed exactly 2 * n_targets = {2 * n} (x, y per object)')
        for i in range(n):
            if math.hypot(pos[2 * i], pos[2 * i + 1]) > values['r_area']:
                raise ParameterError(
                    f"parameter 'target_positions': object {i} at ({pos[2 * i]}, "
                    f"{pos[2 * i + 1]}) lies outside the disc r_area = {values['r_area']} m")
    crit = values.get('criterion', 'eq9')
    for name, owner in (('criterion_band', 'hysteresis'), ('tau_gap', 'gap')):
        if values.get(name) and crit != owner:
            raise ParameterError(f'parameter {name!r} = {values[name]!r} needs '
                                 f"'criterion' = {owner!r} (it is {crit!r}); allowed 0.0")
        if crit == owner and not values.get(name):
            raise ParameterError(f"parameter {name!r} = 0.0 with 'criterion' = {owner!r}: "
                                 f'allowed > 0 (0 is eq9)')
    if values['target_motion'] == 'fixed' and not pos:
        raise ParameterError("parameter 'target_motion' = 'fixed' needs 'target_positions' "
                             '(x1, y1, ...)')


def unknown_error(name: str, known) -> ParameterError:
    """The error of an unknown parameter ``name``, with the closest of ``known`` as a hint."""
    close = difflib.get_close_matches(name, list(known), n=1, cutoff=0.6)
    hint = f" (did you mean {close[0]!r}?)" if close else ''
    return ParameterError(f'unknown parameter {name!r}{hint}')


def complete(values: Mapping, variant, given: frozenset = frozenset(), arm=None) -> 'Params':
    """The validated :class:`Params` of ``values`` (every parameter of ``variant`` and of the
    arm kind ``arm``, a module of :mod:`.arms`; None: unset): each value checked against its
    Spec, unset derived values derived, cross-parameter rules run (ParameterError naming the
    parameter and what is allowed)."""
    checked: dict[str, Any] = {}
    for key, spec in {**COMMON, **arm.PARAMETERS, **variant.parameters}.items():
        value = values.get(key)
        if value is None:
            if not (spec.derived or spec.kind == 'floats'):
                raise ParameterError(f'parameter {key!r} is null (unset): allowed '
                                     f'{spec.range_text()}')
            checked[key] = None if spec.derived else []
        else:
            checked[key] = spec.check(value)
    if checked['arm'] != arm.NAME:
        raise ParameterError(f"parameter 'arm' = {checked['arm']!r}: the arm kind given is "
                             f'{arm.NAME!r}')
    checked = derive(checked, arm.reach(checked))
    arm.check(checked)
    check_common(checked)
    variant.check(checked)
    return Params(checked, variant, given, arm)


class Params(Mapping):
    """A complete, validated parameter set: the common parameters and those of its variant.

    Read values as attributes (``params.U_m``) or items; ``variant_module`` is the loaded
    :class:`~arm_selforg.core.variants.Variant`, ``arm_module`` the arm kind's module
    (:mod:`.arms`). Build with :func:`.config.resolve`."""

    def __init__(self, values: dict, variant, given: frozenset = frozenset(), arm=None):
        self._values = dict(values)
        self.variant_module = variant
        self.arm_module = arm
        self.given = given          # names the sources set (derived ones may be among them)

    def __getitem__(self, name):
        return self._values[name]

    def __iter__(self):
        return iter(self._values)

    def __len__(self):
        return len(self._values)

    def __getattr__(self, name):
        try:
            return self.__dict__['_values'][name]
        except KeyError:
            raise AttributeError(name) from None

    def __repr__(self):
        return f'Params({self._values!r})'

    def __eq__(self, other):
        return isinstance(other, Params) and self._values == other._values

    __hash__ = None

    @property
    def L(self) -> float:
        """The arm's reach (m): the paper's L = l1 + l2, a chain's bound of |r - base|."""
        return self.arm_module.reach(self._values)

    @property
    def E_t(self) -> float:
        """Reference energy (J), section "Parameters": E_t = E_t_over_U_m * U_m."""
        return self.E_t_over_U_m * self.U_m

    def specs(self) -> dict[str, Spec]:
        """The Spec rows of this set: common ones, the arm kind's, then the variant's."""
        return {**COMMON, **self.arm_module.PARAMETERS, **self.variant_module.parameters}

    def replace(self, **changes) -> 'Params':
        """A new validated set with ``changes`` (same variant); derived values are derived
        again unless they were given (or are among the changes); None unsets a derived one.
        Another variant is another preset: :func:`.config.with_variant` switches."""
        specs = self.specs()
        variant = changes.pop('variant', self.variant)
        if variant != self.variant:
            raise ParameterError(f"parameter 'variant' = {variant!r}: replace keeps "
                                 f'{self.variant}; switch with config.with_variant')
        for name in changes:
            if name not in specs:
                raise unknown_error(name, specs)
        values = {k: v for k, v in self._values.items() if k in self.given or not
                  specs[k].derived}
        values.update(changes)
        return complete(values, self.variant_module,
                        frozenset(k for k, v in values.items() if v is not None),
                        self.arm_module)

    def public(self) -> dict:
        """Plain dict of every value (for JSON and parameter files)."""
        return dict(self._values)


def kernel_fields(variant, arm) -> tuple[str, ...]:
    """Names of a kernel's parameter tuple ``p``: every floating-point parameter (common, the
    arm kind's, then the variant's), the derived E_t (J) and noise key
    (:func:`.noise.noise_key`), then the variant's derived quantities (its ``derived``, e.g.
    ED's mu = mu_U_m / U_m)."""
    specs = {**COMMON, **arm.PARAMETERS, **variant.parameters}
    return tuple(n for n, s in specs.items() if s.kind == 'float') + ('E_t', 'noise_key') + \
        tuple(variant.derived_names)


def kernel_vector(params: Params):
    """The values of :func:`kernel_fields` for ``params``, as floats."""
    from .noise import noise_key
    variant = params.variant_module
    extra = {'E_t': params.E_t, 'noise_key': noise_key(params.noise_seed, params.seed),
             **variant.derived(params)}
    fields = kernel_fields(variant, params.arm_module)
    return [float(extra[n] if n in extra else params[n]) for n in fields]
