"""A physical arm in MuJoCo behind the real-arm seam (no ROS), for any arm with a URDF.

:func:`arm_spec` builds the MuJoCo model with MuJoCo's own URDF compiler from the arm's URDF
(the package's ``urdf/arm.urdf`` for the paper's arm, a chain's ``robot_description``): its
links, masses, inertias, joint axes and position limits as the URDF gives them. Then, per
joint of the arm: viscous ``joint_damping`` and dry ``joint_friction``, and one MuJoCo
``velocity`` actuator: torque = gain (commanded - measured velocity), clipped to the URDF's
effort limit (``torque_limit`` where the URDF has none) -- the velocity interface of a
ros2_control arm. Gravity is on and compensated as a velocity-controlled arm's drives do:
every body's weight is cancelled (MuJoCo ``gravcomp``) through the actuators
(``actgravcomp``), so the compensation counts against the same torque limit (the paper's
arm moves in the horizontal plane: its hinges feel no gravity). Geometry is dropped (no
contacts: the model keeps the arm off the table and inside its limits).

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
"""The paper's arm's joints in urdf/arm.urdf."""
GRAVITY = 9.81
"""m/s^2, along -z of the base frame."""


class PlantError(RuntimeError):
    """The plant cannot run: a URDF that cannot be read or lacks a joint of the arm, or a step
    that went unstable."""


@dataclass(frozen=True)
class PlantConfig:
    """The physical arm's parameters (their Spec rows: graph/parameters.PLANT_SETTINGS)."""

    actuator_gain: float        # N m s / rad: torque per unit velocity error
    torque_limit: float         # N m, for joints without a URDF effort limit
    joint_damping: float        # N m s / rad
    joint_friction: float       # N m (MuJoCo frictionloss)
    sensor_noise: float         # rad, standard deviation of the measured positions
    command_latency: float      # s
    physics_timestep: float     # s, MuJoCo's step
    urdf: str = ''              # '' : the model's arm's (urdf/arm.urdf, a chain's own)

    @classmethod
    def from_settings(cls, cfg: dict) -> 'PlantConfig':
        return cls(**{k: cfg[k] for k in cls.__dataclass_fields__ if k in cfg})


def default_urdf() -> str:
    """The package's urdf/arm.urdf (source tree or installed share folder)."""
    path = urdf_file()
    if not os.path.exists(path):
        raise PlantError(f'no urdf/arm.urdf beside {config_dir()}')
    return path


def _root(urdf: str) -> ET.Element:
    """The ``<robot>`` element of a URDF file or text."""
    try:
        if urdf.lstrip().startswith('<'):
            return ET.fromstring(urdf)
        return ET.parse(urdf).getroot()
    except (OSError, ET.ParseError) as exc:
        shown = 'the URDF text' if urdf.lstrip().startswith('<') else repr(urdf)
        raise PlantError(f'urdf {shown}: cannot be read ({exc})') from None


def arm_spec(urdf: str, joints, cfg: PlantConfig):
    """The MuJoCo spec (``mujoco.MjSpec``) of the arm of ``urdf`` (a file or the text), with
    velocity actuators on ``joints`` (in that order) and ``cfg``'s losses (module docstring)."""
    import mujoco
    root = _root(urdf)
    names = {j.get('name'): j for j in root.iter('joint')}
    missing = [j for j in joints if j not in names or names[j].get('type') == 'fixed']
    if missing:
        raise PlantError(f'urdf: needs the joints {", ".join(joints)} (missing '
                         f'{", ".join(missing)})')
    for link in root.iter('link'):          # no geometry: no meshes to find, no contacts
        for tag in ('visual', 'collision'):
            for el in link.findall(tag):
                link.remove(el)
    for el in root.findall('mujoco'):
        root.remove(el)
    ET.SubElement(ET.SubElement(root, 'mujoco'), 'compiler', discardvisual='true',
                  fusestatic='false')
    try:
        spec = mujoco.MjSpec.from_string(ET.tostring(root, encoding='unicode'))
    except ValueError as exc:
        raise PlantError(f'urdf: MuJoCo cannot compile it ({exc})') from None
    spec.option.timestep = cfg.physics_timestep
    spec.option.gravity = [0.0, 0.0, -GRAVITY]
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    for body in spec.bodies:
        body.gravcomp = 1.0
        full = body.fullinertia
        if not math.isnan(full[0]) and not any(full[3:]):
            # a diagonal URDF inertia is taken as the principal one in the link's inertial
            # frame (MuJoCo would decompose it again and may permute the axes)
            body.inertia, body.fullinertia = full[:3], [math.nan, 0, 0, 0, 0, 0]
    for joint in spec.joints:
        joint.damping = [cfg.joint_damping, 0.0, 0.0]      # linear viscous damping only
        joint.frictionloss = cfg.joint_friction
    for name in joints:
        limit = names[name].find('limit')
        effort = float(limit.get('effort')) if limit is not None and limit.get('effort') \
            else cfg.torque_limit
        joint = spec.joint(name)
        joint.actgravcomp = True
        act = spec.add_actuator(name=name, target=name, trntype=mujoco.mjtTrn.mjTRN_JOINT)
        act.set_to_velocity(kv=cfg.actuator_gain)
        act.forcelimited = True
        act.forcerange = [-effort, effort]
        joint.actfrclimited = True
        joint.actfrcrange = [-effort, effort]
    return spec


class MujocoArm:
    """The arm in MuJoCo, advanced one control period at a time (see the module docstring).

    ``urdf``: a file or the text (empty: ``cfg.urdf``, else the package's urdf/arm.urdf);
    ``joints``: the arm's joints, also the order of ``q0``, of the commands and of what is
    measured; ``q0``: initial joint positions (rad); ``tip``: the link whose origin is the
    hand (:meth:`hand`); ``seed`` seeds the sensor noise."""

    def __init__(self, cfg: PlantConfig, q0, period: float, seed: int = 0, *, urdf: str = '',
                 joints=JOINTS, tip: str = 'hand'):
        import mujoco
        self._mj = mujoco
        self.cfg = cfg
        self.joints = tuple(joints)
        spec = arm_spec(urdf or cfg.urdf or default_urdf(), self.joints, cfg)
        tip_body = next((b for b in spec.bodies if b.name == tip), None)
        if tip_body is not None:
            tip_body.add_site(name='hand')
        try:
            self.model = spec.compile()
        except ValueError as exc:
            raise PlantError(f'urdf: MuJoCo cannot compile it ({exc})') from None
        self.qadr = np.array([self.model.joint(j).qposadr[0] for j in self.joints])
        self.vadr = np.array([self.model.joint(j).dofadr[0] for j in self.joints])
        self.data = mujoco.MjData(self.model)
        self.data.qpos[self.qadr] = np.asarray(q0, float)
        mujoco.mj_forward(self.model, self.data)
        self.period = float(period)
        self.substeps = max(1, int(round(self.period / cfg.physics_timestep)))
        delay = int(round(cfg.command_latency / self.period))
        self._queue = deque([np.zeros(len(self.joints))] * delay)
        self._rng = np.random.default_rng(seed)
        self.time = 0.0

    def step(self, command) -> None:
        """Take ``command`` (joint velocities, rad/s, in ``joints`` order) and advance one
        period; it acts after ``command_latency``. PlantError when the state turns
        non-finite."""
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
        """Joint positions (rad, with sensor noise), velocities (rad/s), efforts (N m: the
        actuators', gravity compensation included), in ``joints`` order."""
        q = self.data.qpos[self.qadr].copy()
        if self.cfg.sensor_noise > 0:
            q += self._rng.normal(0.0, self.cfg.sensor_noise, size=len(q))
        return q, self.data.qvel[self.vadr].copy(), self.data.qfrc_actuator[self.vadr].copy()

    def hand(self) -> tuple[float, float, float]:
        """The hand position (m, base frame) of the physical arm: the origin of ``tip``."""
        x, y, z = self.data.site('hand').xpos
        return float(x), float(y), float(z)

    @property
    def bandwidth_hz(self) -> float:
        """Velocity-loop bandwidth gain / (2 pi I) of the first joint with the others at 0
        (the paper's arm: stretched; I from the model's mass matrix), Hz."""
        data = self._mj.MjData(self.model)          # a copy at that pose
        data.qpos[self.qadr] = 0.0
        data.qpos[self.qadr[0]] = self.data.qpos[self.qadr[0]]
        self._mj.mj_forward(self.model, data)
        M = np.zeros((self.model.nv, self.model.nv))
        self._mj.mj_fullM(self.model, data, M)      # MuJoCo >= 4 signature
        i = self.vadr[0]
        return self.cfg.actuator_gain / (2 * math.pi * M[i, i])
