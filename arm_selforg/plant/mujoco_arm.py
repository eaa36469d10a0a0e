"""A physical 2-link arm in MuJoCo behind the real-arm seam (no ROS).

:func:`mjcf_from_urdf` builds the MuJoCo model from ``urdf/arm.urdf``: the links' lengths from
the joint origins, masses and inertias from the ``<inertial>`` tags, hinge joints about z with
damping and dry friction, no gravity (the arm moves in the horizontal plane, as the paper's),
and one MuJoCo ``velocity`` actuator per joint: torque = gain (commanded - measured velocity),
clipped to +- torque_limit -- the velocity interface of a ros2_control arm.

:class:`MujocoArm` advances it by one control period: commands wait ``command_latency`` in a
FIFO first, positions are measured with Gaussian ``sensor_noise`` (seeded). A step that leaves
non-finite numbers raises :class:`PlantError` (the caller commands zero velocity).
"""
from __future__ import annotations

import math
import os
import xml.etree.ElementTree as ET
from collections import deque
from dataclasses import dataclass

import numpy as np

from ..core.paths import config_dir, urdf_file

JOINTS = ('shoulder_joint', 'elbow_joint')


class PlantError(RuntimeError):
    """The plant cannot run: a URDF without the two joints, or a step that went unstable."""


@dataclass(frozen=True)
class PlantConfig:
    """The physical arm's parameters (their Spec rows: graph/parameters.PLANT_SETTINGS)."""

    actuator_gain: float        # N m s / rad: torque per unit velocity error
    torque_limit: float         # N m
    joint_damping: float        # N m s / rad
    joint_friction: float       # N m (MuJoCo frictionloss)
    sensor_noise: float         # rad, standard deviation of the measured positions
    command_latency: float      # s
    physics_timestep: float     # s, MuJoCo's step
    urdf: str = ''              # '' : the package's urdf/arm.urdf

    @classmethod
    def from_settings(cls, cfg: dict) -> 'PlantConfig':
        return cls(**{k: cfg[k] for k in cls.__dataclass_fields__ if k in cfg})


def default_urdf() -> str:
    """The package's urdf/arm.urdf (source tree or installed share folder)."""
    path = urdf_file()
    if not os.path.exists(path):
        raise PlantError(f'no urdf/arm.urdf beside {config_dir()}')
    return path


def _floats(text: str | None, n: int) -> list[float]:
    vals = [float(x) for x in (text or '').split()]
    return vals if len(vals) == n else [0.0] * n


def read_urdf(path: str) -> dict:
    """The two arm joints of a URDF: per joint its child link's mass (kg), centre of mass (m),
    diagonal inertia (kg m^2) and the parent-to-joint offset (m)."""
    try:
        root = ET.parse(path).getroot()
    except (OSError, ET.ParseError) as exc:
        raise PlantError(f'urdf {path!r}: cannot be read ({exc})') from None
    links = {ln.get('name'): ln for ln in root.findall('link')}
    joints = {j.get('name'): j for j in root.findall('joint')}
    missing = [j for j in JOINTS if j not in joints]
    if missing:
        raise PlantError(f'urdf {path!r}: needs the joints {", ".join(JOINTS)} '
                         f'(missing {", ".join(missing)})')
    out = {}
    for name in JOINTS + ('hand_joint',):
        j = joints.get(name)
        if j is None:
            continue
        child = links.get(j.find('child').get('link'))
        origin = j.find('origin')
        entry = {'offset': _floats(origin.get('xyz') if origin is not None else None, 3)}
        inertial = child.find('inertial') if child is not None else None
        if name in JOINTS:
            if inertial is None:
                raise PlantError(f'urdf {path!r}: link of {name} has no <inertial>')
            i = inertial.find('inertia')
            entry.update(mass=float(inertial.find('mass').get('value')),
                         com=_floats(inertial.find('origin').get('xyz')
                                     if inertial.find('origin') is not None else None, 3),
                         inertia=[float(i.get(k)) for k in ('ixx', 'iyy', 'izz')])
            if entry['mass'] <= 0 or min(entry['inertia']) <= 0:
                raise PlantError(f'urdf {path!r}: link of {name} needs a positive mass and '
                                 'inertia')
        out[name] = entry
    return out


def mjcf_from_urdf(path: str, cfg: PlantConfig) -> str:
    """The MuJoCo XML of the arm of ``path`` with ``cfg``'s actuators and joint losses."""
    u = read_urdf(path)
    hand = u.get('hand_joint', {'offset': [1.0, 0.0, 0.0]})['offset']

    def body(name, joint, inner):
        e = u[joint]
        com, (ixx, iyy, izz) = e['com'], e['inertia']
        return (f'<body name="{name}" pos="{" ".join(map(repr, e["offset"]))}">'
                f'<joint name="{joint}" type="hinge" axis="0 0 1" '
                f'damping="{cfg.joint_damping!r}" frictionloss="{cfg.joint_friction!r}"/>'
                f'<inertial pos="{" ".join(map(repr, com))}" mass="{e["mass"]!r}" '
                f'diaginertia="{ixx!r} {iyy!r} {izz!r}"/>{inner}</body>')
    site = f'<site name="hand" pos="{" ".join(map(repr, hand))}"/>'
    acts = ''.join(f'<velocity name="{j}" joint="{j}" kv="{cfg.actuator_gain!r}" '
                   f'forcelimited="true" forcerange="{-cfg.torque_limit!r} '
                   f'{cfg.torque_limit!r}"/>' for j in JOINTS)
    return (f'<mujoco model="arm_selforg"><option timestep="{cfg.physics_timestep!r}" '
            'gravity="0 0 0" integrator="implicitfast"/><worldbody>'
            + body('upper_arm', JOINTS[0], body('forearm', JOINTS[1], site))
            + f'</worldbody><actuator>{acts}</actuator></mujoco>')


class MujocoArm:
    """The arm in MuJoCo, advanced one control period at a time (see the module docstring).

    ``q0``: initial joint positions (rad, ``JOINTS`` order); ``seed`` seeds the sensor noise."""

    def __init__(self, cfg: PlantConfig, q0, period: float, seed: int = 0):
        import mujoco
        self._mj = mujoco
        self.cfg = cfg
        self.model = mujoco.MjModel.from_xml_string(mjcf_from_urdf(cfg.urdf or default_urdf(),
                                                                   cfg))
        self.data = mujoco.MjData(self.model)
        self.data.qpos[:] = np.asarray(q0, float)
        mujoco.mj_forward(self.model, self.data)
        self.period = float(period)
        self.substeps = max(1, int(round(self.period / cfg.physics_timestep)))
        delay = int(round(cfg.command_latency / self.period))
        self._queue = deque([np.zeros(2)] * delay)
        self._rng = np.random.default_rng(seed)
        self.time = 0.0

    def step(self, command) -> None:
        """Take ``command`` (joint velocities, rad/s) and advance one period; it acts after
        ``command_latency``. PlantError when the state turns non-finite."""
        self._queue.append(np.asarray(command, float))
        self.data.ctrl[:] = self._queue.popleft()
        self._clear_bad_state_warnings()
        self._mj.mj_step(self.model, self.data, nstep=self.substeps)
        self.time += self.substeps * self.model.opt.timestep
        # MuJoCo resets an unstable state to the home pose and counts a warning: catch both
        if self._bad_state_warnings() > 0 or not (
                np.isfinite(self.data.qpos).all() and np.isfinite(self.data.qvel).all()):
            raise PlantError(f'MuJoCo step at t = {self.time:.3f} s gave non-finite numbers '
                             '(lower actuator_gain or physics_timestep)')

    def _bad_kinds(self):
        w = self._mj.mjtWarning
        return [int(k) for k in (w.mjWARN_BADQPOS, w.mjWARN_BADQVEL, w.mjWARN_BADQACC)]

    def _clear_bad_state_warnings(self) -> None:
        for k in self._bad_kinds():
            self.data.warning[k].number = 0

    def _bad_state_warnings(self) -> int:
        return sum(int(self.data.warning[k].number) for k in self._bad_kinds())

    def measured(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Joint positions (rad, with sensor noise), velocities (rad/s), efforts (N m)."""
        q = self.data.qpos.copy()
        if self.cfg.sensor_noise > 0:
            q += self._rng.normal(0.0, self.cfg.sensor_noise, size=2)
        return q, self.data.qvel.copy(), self.data.actuator_force.copy()

    def hand(self) -> tuple[float, float]:
        """The hand position (m) of the physical arm."""
        x, y, _ = self.data.site_xpos[0]
        return float(x), float(y)

    @property
    def bandwidth_hz(self) -> float:
        """Velocity-loop bandwidth gain / (2 pi I) of the shoulder with the arm stretched
        (I about the shoulder from the model), Hz."""
        data = self._mj.MjData(self.model)          # a copy at the stretched pose
        data.qpos[:] = [self.data.qpos[0], 0.0]
        self._mj.mj_forward(self.model, data)
        M = np.zeros((2, 2))
        self._mj.mj_fullM(self.model, data, M)      # MuJoCo >= 4 signature
        return self.cfg.actuator_gain / (2 * math.pi * M[0, 0])
