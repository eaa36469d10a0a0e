"""A robot's workspace and scales from its chain alone (docs/CHOICES.md, "Workspace"): what
the presets config/<robot>.yaml hold, for any URDF (``arm_selforg robot-preset``, the launch
file's ``robot_description:=FILE``).

With rho the arm's reach from its shoulder (the first joint's origin): the largest
|r - shoulder| over :data:`SAMPLES` configurations drawn uniformly within the limits (seed 0):

* the robot stands on a table, the plane z = 0 of its base frame (floor_z = 0,
  floor_margin = 0.05 rho);
* the objects' disc lies 0.1 rho above the table (disc_z), centred 0.55 rho in front of the
  base (+x), radius r_area = 0.3 rho; every point of it must be reachable within the joint
  limits less joint_margin (:func:`.chain.check_workspace`);
* the paper's scales follow the planar arm's (L = r_area = 2 m): s_R = sqrt(3/n) rho / 2
  (n = 3: rho / 2, the planar arm's L / 2), v_max = 0.1 m/s x r_area / 2;
* q0: the hand 0.2 rho above the disc's centre, by damped least squares from mid-range.

Values are rounded to :data:`DIGITS` decimals, as the presets hold them.
"""
from __future__ import annotations

import math

import numpy as np

from ..chain_kinematics import fk_jacobian
from . import chain as kind

SAMPLES = 20_000
MARGIN = 0.05
"""joint_margin (rad): at least dt kappa_v for every variant (TP: 0.043)."""
DIGITS = 4


def _limits(chain):
    lo = np.array([-math.pi if j.lower is None else j.lower for j in chain.joints])
    hi = np.array([math.pi if j.upper is None else j.upper for j in chain.joints])
    return lo, hi


def reach_from_shoulder(chain) -> float:
    """rho (m): the largest hand distance from the first joint's origin over SAMPLES random
    configurations within the limits (seed 0)."""
    lo, hi = _limits(chain)
    Q = lo + (hi - lo) * np.random.default_rng(0).random((SAMPLES, chain.n))
    shoulder = np.array(chain.joints[0].origin.translation)
    r, _ = fk_jacobian(chain, Q)
    return float(np.linalg.norm(r - shoulder, axis=1).max())


def _ik(chain, target, q, lo, hi, iterations: int = 500):
    """Damped least squares towards ``target`` (m), within the limits less 2 MARGIN."""
    for _ in range(iterations):
        r, J = fk_jacobian(chain, q[None])
        e = target - r[0]
        if np.linalg.norm(e) < 1e-9:
            break
        A = J[0] @ J[0].T + 1e-4 * np.eye(3)
        q = np.clip(q + J[0].T @ np.linalg.solve(A, e), lo + 2 * MARGIN, hi - 2 * MARGIN)
    return q


def derive(values: dict, n_targets: int = 3) -> tuple[dict, float]:
    """The preset's values for the chain of ``values`` (robot_description, base_link,
    tip_link, tool_offset, joint_limits) with ``n_targets`` objects, and rho (m);
    ParameterError when the chain cannot be read or its disc is out of reach."""
    chain = kind.chain_of(values)
    lo, hi = _limits(chain)
    rho = reach_from_shoulder(chain)
    out = {'arm': 'chain', **{k: values.get(k, d) for k, d in (
        ('robot_description', ''), ('base_link', ''), ('tip_link', ''), ('tool_offset', []),
        ('joint_limits', ''))}}
    disc = {'disc_x': 0.55 * rho, 'disc_y': 0.0, 'disc_z': 0.1 * rho, 'r_area': 0.3 * rho}
    q = _ik(chain, np.array([disc['disc_x'], 0.0, disc['disc_z'] + 0.2 * rho]),
            (lo + hi) / 2, lo, hi)
    out['q0'] = [round(float(v), DIGITS) for v in q]
    out['joint_margin'] = MARGIN
    out['floor_z'] = 0.0
    out['floor_margin'] = round(0.05 * rho, DIGITS)
    out.update({k: round(v, DIGITS) for k, v in disc.items()})
    out['s_R'] = round(math.sqrt(3 / n_targets) * rho / 2, DIGITS)
    out['v_max'] = round(0.1 * disc['r_area'] / 2, DIGITS)
    kind.check_workspace(chain, out['disc_x'], out['disc_y'], out['disc_z'], out['r_area'],
                         MARGIN)
    return out, rho
