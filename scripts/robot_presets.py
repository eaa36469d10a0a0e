#!/usr/bin/env python3
"""Derive the workspace and scales of each robot preset (config/<robot>.yaml) from its chain.

    .venv/bin/python scripts/robot_presets.py

The rule (docs/CHOICES.md, "Workspace"), with rho the arm's reach measured from its shoulder
(the first joint's origin): the largest |r - shoulder| over 20,000 configurations drawn
uniformly within the limits (seed 0):

* the robot stands on a table, the plane z = 0 of its base frame: the floor (floor_z = 0,
  floor_margin = 0.05 rho);
* the objects' disc lies 0.1 rho above the table (disc_z), centred 0.55 rho in front of the
  base (+x), radius r_area = 0.3 rho; every point of it must be reachable within the joint
  limits less joint_margin (checked by inverse kinematics, core/arms/chain.py);
* the paper's scales follow the planar arm's (L = r_area = 2 m): the wells' range follows the
  reach, s_R = sqrt(3/n) rho / 2 (n = 3: rho / 2, the planar arm's L / 2), so that from any
  hand position the wells pull as far as on the paper's arm; the objects' speed follows their
  disc, v_max = 0.1 m/s x r_area / 2;
* q0: the hand 0.2 rho above the disc's centre, by damped least squares from mid-range.
Prints the values; the presets hold them rounded to 4 digits.
"""
from __future__ import annotations

import math
import os
import sys

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

from arm_selforg.core.arms import chain as kind  # noqa: E402
from arm_selforg.core.chain_kinematics import fk_jacobian  # noqa: E402

ROBOTS = {'ur5': {'tip_link': 'tool0'}, 'panda': {'tip_link': 'panda_hand_tcp'},
          'xarm7': {}, 'so101': {'tip_link': 'gripper_frame_link'}}
MARGIN = 0.05
N_TARGETS = 3
"""The presets' number of objects (model.yaml: n_targets; s_R is written for it)."""


def limits(chain):
    lo = np.array([-np.pi if j.lower is None else j.lower for j in chain.joints])
    hi = np.array([np.pi if j.upper is None else j.upper for j in chain.joints])
    return lo, hi


def ik(chain, target, q, lo, hi, iterations=500):
    for _ in range(iterations):
        r, J = fk_jacobian(chain, q[None])
        e = target - r[0]
        if np.linalg.norm(e) < 1e-9:
            break
        A = J[0] @ J[0].T + 1e-4 * np.eye(3)
        q = np.clip(q + J[0].T @ np.linalg.solve(A, e), lo + 2 * MARGIN, hi - 2 * MARGIN)
    return q


def derive(name, extra):
    values = {'robot_description': name, 'base_link': '', 'tip_link': extra.get('tip_link', ''),
              'tool_offset': [], 'joint_limits': ''}
    chain = kind.chain_of(values)
    lo, hi = limits(chain)
    Q = lo + (hi - lo) * np.random.default_rng(0).random((20_000, chain.n))
    shoulder = np.array(chain.joints[0].origin.translation)
    r, _ = fk_jacobian(chain, Q)
    rho = float(np.linalg.norm(r - shoulder, axis=1).max())
    out = dict(values, r_area=0.3 * rho, disc_x=0.55 * rho, disc_y=0.0, disc_z=0.1 * rho,
               joint_margin=MARGIN)
    out['floor_z'] = 0.0
    out['floor_margin'] = 0.05 * rho
    out['s_R'] = math.sqrt(3 / N_TARGETS) * rho / 2
    out['v_max'] = 0.1 * out['r_area'] / 2
    q = ik(chain, np.array([out['disc_x'], 0.0, out['disc_z'] + 0.2 * rho]), (lo + hi) / 2,
           lo, hi)
    out['q0'] = [round(float(v), 4) for v in q]
    kind.check_workspace(chain, round(out['disc_x'], 4), 0.0, round(out['disc_z'], 4),
                         round(out['r_area'], 4), MARGIN)
    return chain, rho, out


def main() -> int:
    for name, extra in ROBOTS.items():
        chain, rho, out = derive(name, extra)
        print(f'# {name}: {chain.n} joints ({", ".join(chain.names)}), rho = {rho:.4f} m')
        for k, v in out.items():
            print(f'    {k}: {round(v, 4) if isinstance(v, float) else v!r}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
