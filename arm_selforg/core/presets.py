"""The paper's parameter sets and where the preset YAML files live.

``TABLE_1`` is Table 1 of the paper (the variant-specific rows; mu given as mu U_m). The files
``config/ed.yaml``, ``tp.yaml`` and ``at.yaml`` carry the same numbers (a test keeps them equal).
"""
from __future__ import annotations

import os
import sys

from .params import Params, load_params, make_params

TABLE_1 = {
    'ED': {'kappa_v': 2.8, 's_v': 1.0, 'mu_U_m': 25.0, 'tau_f': 1.2},
    'TP': {'kappa_v': 4.3, 's_v': 3.0, 'tau_f': 6.0, 'tau_T': 4.0},
    'AT': {'kappa_v': 4.0, 's_v': 2.0, 'mu_U_m': 34.0, 'tau_theta': 1.0, 'f_0': 0.5},
}
"""Table 1: kappa_v, s_v and each variant's own parameters."""

DT_ROW = {'f_0': -1.0}
"""DT (our extension, not in Table 1): the constant dissipation of ``config/dt.yaml`` (a test
keeps them equal). Without it DT would get the SPECS default f_0 = 0.5 (AT's scale): f > 0
pumps energy in and the arm never settles on an object."""

PAPER_RESULTS = {
    'ED': {'p_close': 0.44, 'p_new': 0.17},
    'TP': {'p_close': 0.69, 'p_new': 0.07},
    'AT': {'p_close': 0.44, 'p_new': 0.14},
}
"""Section "Robustness with respect to parameter changes": P_close and P_new, n = 3, M-PV."""


def config_dir() -> str:
    """The folder holding ed.yaml, tp.yaml, at.yaml: the source tree's ``config/`` or the
    installed ``share/arm_selforg/config``."""
    here = os.path.join(os.path.dirname(os.path.dirname(os.path.dirname(
        os.path.abspath(__file__)))), 'config')
    candidates = [here, os.path.join(sys.prefix, 'share', 'arm_selforg', 'config')]
    for prefix in os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep):
        if prefix:
            candidates.append(os.path.join(prefix, 'share', 'arm_selforg', 'config'))
    for path in candidates:
        if os.path.isfile(os.path.join(path, 'ed.yaml')):
            return path
    raise FileNotFoundError('no arm_selforg config folder found; looked in ' +
                            ', '.join(candidates))


def preset_path(variant: str) -> str:
    """Path of the preset YAML of a variant (ed.yaml, tp.yaml, at.yaml, dt.yaml)."""
    return os.path.join(config_dir(), variant.lower() + '.yaml')


def preset(variant: str = 'ED', **changes) -> Params:
    """The paper's parameters for ``variant`` with ``changes`` applied (no file needed)."""
    given = {'variant': variant}
    given.update(TABLE_1['ED'] if variant == 'DT' else {})   # DT keeps ED's kappa_v, s_v
    given.update(variant_row(variant))
    given.update(changes)
    return make_params(given)


def variant_row(variant: str) -> dict:
    """The variant's own parameter values: its Table 1 row, or DT_ROW for DT."""
    return dict(DT_ROW) if variant == 'DT' else dict(TABLE_1[variant])


def with_variant(params: Params, variant: str) -> Params:
    """Switch a parameter set to another variant together with its own row (variant_row)."""
    return params.replace(variant=variant, **variant_row(variant))


__all__ = ['TABLE_1', 'DT_ROW', 'PAPER_RESULTS', 'config_dir', 'preset_path', 'preset',
           'variant_row', 'with_variant', 'load_params']
