"""The arm's joints as ROS sees them (no ROS): their names, the map between the model's
coordinates and the positions and velocities of ``joint_states`` and commands, their limits,
and where the objects' disc lies in the base frame.

* The paper's planar arm (:mod:`arm_selforg.core.arms.planar`): the joints ``shoulder_joint``
  and ``elbow_joint`` of ``urdf/arm.urdf``, shoulder = alpha and elbow = pi - beta
  (:mod:`.topics`); no limits; the disc is the plane z = 0 about the base.
* A serial chain (:mod:`arm_selforg.core.arms.chain`): the URDF's joints in the chain's
  order; the model's coordinates are the joint positions; the URDF's position and velocity
  limits; the disc where the preset puts it (``disc_x``, ``disc_y``, ``disc_z``).

The points of the disc come from the arm kind's own ``object_point`` (the kernels' equation,
called from Python), so the graph and the kernels cannot put the objects apart.
"""
from __future__ import annotations

import math
import os
from dataclasses import dataclass

from ..core import arms
from ..core.jit import python
from ..core.params import ParameterError
from .topics import (BASE_FRAME, JOINT_NAMES, angles_from_joint_positions,
                     joint_positions_from_angles, joint_velocities_from_rates)


@dataclass(frozen=True)
class Joints:
    """The joints of one arm: ``names`` (ROS names, in the model's order), ``lower`` and
    ``upper`` position limits (rad; -inf/inf where none), ``velocity`` limits (rad/s; inf where
    none), ``planar`` (the paper's arm: its angles are not the joint positions), ``dim`` (2:
    the hand in the plane z = 0; 3), ``origin`` (m, base frame: the disc point of the
    object at (0, 0)) and ``base``, the base frame: the URDF link the kinematics start from,
    which the suite's targets, markers and hand are stamped in."""

    names: tuple[str, ...]
    lower: tuple[float, ...]
    upper: tuple[float, ...]
    velocity: tuple[float, ...]
    planar: bool
    dim: int
    origin: tuple[float, float, float]
    base: str

    @property
    def n(self) -> int:
        return len(self.names)

    def positions(self, q) -> list[float]:
        """Joint positions (rad) of the model's coordinates ``q``."""
        if self.planar:
            return list(joint_positions_from_angles(float(q[0]), float(q[1])))
        return [float(v) for v in q]

    def velocities(self, dq) -> list[float]:
        """Joint velocities (rad/s) of the model's rates ``dq`` (d q / dt)."""
        if self.planar:
            return list(joint_velocities_from_rates(float(dq[0]), float(dq[1])))
        return [float(v) for v in dq]

    def coordinates(self, positions) -> list[float]:
        """The model's coordinates of joint ``positions`` (rad, in :attr:`names` order)."""
        if self.planar:
            return list(angles_from_joint_positions(float(positions[0]), float(positions[1])))
        return [float(v) for v in positions]

    def point(self, x: float, y: float) -> tuple[float, float, float]:
        """The base-frame point (m) of the object at (x, y) of its disc."""
        return self.origin[0] + x, self.origin[1] + y, self.origin[2]

    def hand_point(self, hand) -> tuple[float, float, float]:
        """The hand (the model's DIM values, m) as a base-frame point."""
        return (float(hand[0]), float(hand[1]), float(hand[2]) if self.dim == 3 else 0.0)

    def clamp(self, positions, velocities, dt: float) -> tuple[list[float], list[int]]:
        """The last guard before a command goes to a real arm: each joint velocity (rad/s)
        within its velocity limit, and no larger than what keeps the joint inside its position
        limits over the next ``dt`` s from ``positions`` (rad; a joint outside a limit may
        only move back in). Returns the velocities and the indices of the joints clamped (the
        model's own limit mechanism keeps the arm away from them: a clamp is counted)."""
        out, clamped = [], []
        for i, (q, v) in enumerate(zip(positions, velocities)):
            hi = min(self.velocity[i], max(0.0, (self.upper[i] - q) / dt))
            lo = -min(self.velocity[i], max(0.0, (q - self.lower[i]) / dt))
            w = min(max(v, lo), hi)
            if w != v:
                clamped.append(i)
            out.append(w)
        return out, clamped

    def order(self, joints) -> tuple[int, ...]:
        """The index in :attr:`names` of each name of ``joints`` (the ``joints`` setting: a
        driver's names in its command order; empty: :attr:`names` in order). ParameterError
        naming what is missing or extra."""
        try:
            return command_order(self.names, joints)
        except ValueError as exc:
            raise ParameterError(f"parameter 'joints' = {list(joints)!r}: {exc}; allowed each "
                                 f"of the arm's {self.n} joints once ({', '.join(self.names)}), "
                                 'in the order of the commands, or empty (that order)') from None


def command_order(names, joints) -> tuple[int, ...]:
    """The index in ``names`` (an arm's joints) of each name of ``joints`` (an order of the
    commands; empty: ``names`` in order); ValueError saying what is missing, not a joint of the
    arm, or given twice."""
    names, joints = tuple(names), list(joints or ())
    if not joints:
        return tuple(range(len(names)))
    missing = [j for j in names if j not in joints]
    extra = [j for j in joints if j not in names]
    twice = sorted({j for j in joints if joints.count(j) > 1})
    if missing or extra or twice:
        raise ValueError('; '.join(
            ([f'missing {", ".join(missing)}'] if missing else []) +
            ([f'not joints of the arm: {", ".join(extra)}'] if extra else []) +
            ([f'given twice: {", ".join(twice)}'] if twice else [])))
    return tuple(names.index(j) for j in joints)


def joints_of(params) -> Joints:
    """The :class:`Joints` of a resolved parameter set's arm."""
    kind = arms.of(params)
    origin = tuple(float(c) for c in python(kind.object_point)(0.0, 0.0, params))
    origin = origin + (0.0,) * (3 - len(origin))
    if params.arm == 'planar':
        inf = math.inf
        return Joints(JOINT_NAMES, (-inf, -inf), (inf, inf), (inf, inf), True, 2, origin,
                      BASE_FRAME)
    from ..core.arms.chain import chain_of
    chain = chain_of(params)
    lo = tuple(-math.inf if j.lower is None else j.lower for j in chain.joints)
    hi = tuple(math.inf if j.upper is None else j.upper for j in chain.joints)
    vel = tuple(math.inf if j.velocity is None else j.velocity for j in chain.joints)
    return Joints(tuple(chain.names), lo, hi, vel, False, kind.DIM, origin, chain.base_link)


MESH_URDFS = {
    'ur5': 'ur_description/urdf/ur5_robot.urdf',
    'panda': 'panda_description/urdf/panda.urdf',
    'xarm7': 'xarm_description/urdf/xarm7.urdf',
    'so101': 'so_arm_description/urdf/so101.urdf',
}
"""The package robots' URDFs with meshes in the example-robot-data wheel (under its
``cmeel.prefix/share/example-robot-data/robots/``); urdf/robots/ holds them without the
meshes (scripts/robot_urdfs.py)."""
MESH_PACKAGE = 'package://example-robot-data/robots/'


def display_description(params) -> str:
    """The URDF robot_state_publisher gets, for the viewers: a package robot's URDF with its
    meshes (their ``package://`` paths made ``file://`` ones) when example-robot-data is
    installed and names the same joints, else :func:`robot_description`."""
    plain = robot_description(params)
    member = MESH_URDFS.get(params.robot_description) if params.arm == 'chain' else None
    root = mesh_root() if member else None
    if root is None or not os.path.isfile(os.path.join(root, member)):
        return plain
    with open(os.path.join(root, member), encoding='utf-8') as fh:
        text = fh.read()
    if joint_names(text) != joint_names(plain):
        return plain
    return text.replace(MESH_PACKAGE, 'file://' + root.rstrip('/') + '/')


def mesh_root() -> str | None:
    """The robots folder of an installed example-robot-data, or None."""
    from importlib import metadata
    try:
        path = metadata.distribution('example-robot-data').locate_file(
            'cmeel.prefix/share/example-robot-data/robots')
    except metadata.PackageNotFoundError:
        return None
    return str(path) if os.path.isdir(str(path)) else None


def joint_names(urdf_text: str) -> set[str]:
    """The names of a URDF's moving joints."""
    import xml.etree.ElementTree as ET
    return {j.get('name') for j in ET.fromstring(urdf_text).iter('joint')
            if j.get('type') != 'fixed'}


def robot_description(params) -> str:
    """The URDF text of a resolved parameter set's arm, for robot_state_publisher and the
    recorder: the package's urdf/arm.urdf for the paper's arm, the chain's
    ``robot_description`` (a robot's name, a file or the text itself) for a chain."""
    if params.arm == 'planar':
        from ..core.paths import urdf_file
        path = urdf_file()
    else:
        from ..core.arms.chain import description
        path = description(params.robot_description)
        if path.lstrip().startswith('<'):
            return path
    with open(path, encoding='utf-8') as fh:
        return fh.read()
