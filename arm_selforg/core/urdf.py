"""A serial chain read from a URDF: the joints from ``base_link`` to ``tip_link`` (no ROS/numba).

:func:`read_chain` takes a URDF file path or the URDF text itself (as ROS passes
``robot_description``) and returns a :class:`Chain`: the moving joints (revolute, continuous,
prismatic) from base to tip, each with the fixed transform before it (its ``<origin>`` with
every fixed joint since the previous moving joint folded in), its unit axis and its limits,
then the fixed transform to the tip and an optional tool offset. Meshes, ``package://`` URIs,
visuals, collisions and inertials are not read. :func:`joint_limits` tightens the limits from a
ros2_control ``joint_limits`` YAML. Bad input raises :class:`URDFError`, one line naming the
file (or "robot_description text") and the element. Parser: the standard library's
``xml.etree`` (docs/CHOICES.md, "Serial chains from a URDF").

Frames: ``T_k = T_{k-1} origin_k Rot(axis_k, q_k)`` (revolute, continuous) or
``T_{k-1} origin_k Trans(axis_k q_k)`` (prismatic), with ``T_0`` the base link's frame; the hand
is ``T_N tip_point`` (:attr:`Chain.tip_point`). Units: m, rad.
"""
from __future__ import annotations

import hashlib
import math
import os
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field, replace

MOVING = ('revolute', 'continuous', 'prismatic')
"""The joint types a chain may move by; fixed joints are folded into constants."""
_REFUSED = {'floating': 'a floating joint (6 degrees of freedom)',
            'planar': 'a planar joint (3 degrees of freedom)'}
_TEXT = 'robot_description text'

Vec = tuple[float, float, float]
Mat = tuple[Vec, Vec, Vec]
IDENTITY: Mat = ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0))


class URDFError(ValueError):
    """A URDF (or joint_limits YAML) that cannot become a chain: one line, naming the file
    (or "robot_description text") and the element."""


@dataclass(frozen=True)
class Transform:
    """A fixed rigid transform: x' = rotation @ x + translation (rotation row-major, m)."""
    rotation: Mat = IDENTITY
    translation: Vec = (0.0, 0.0, 0.0)

    def then(self, other: Transform) -> Transform:
        """self * other: ``other`` expressed in the frame ``self`` leads to."""
        R, p = self.rotation, self.translation
        rot = tuple(tuple(sum(R[i][j] * other.rotation[j][k] for j in range(3))
                          for k in range(3)) for i in range(3))
        return Transform(rot, _add(p, _apply(R, other.translation)))


@dataclass(frozen=True)
class Joint:
    """A moving joint of the chain. ``origin``: the fixed transform from the previous joint's
    (moving) frame, or the base, to this joint's frame at q = 0; ``axis``: unit vector in
    that frame; ``lower``/``upper`` (rad or m; None: unbounded, a continuous joint);
    ``velocity`` (rad/s or m/s) and ``effort`` (N m or N) limits, None when the URDF has none."""
    name: str
    type: str
    origin: Transform
    axis: Vec
    lower: float | None
    upper: float | None
    velocity: float | None
    effort: float | None


@dataclass(frozen=True)
class Chain:
    """The serial chain from ``base_link`` to ``tip_link``: ``joints`` in order from the base,
    ``tip`` the fixed transform from the last joint's frame to ``tip_link``, ``tool_offset``
    (m) a point in the tip frame (the hand). ``key``: SHA-256 hex of everything that can enter
    compiled code (joint types, transforms, axes, limits, tip, tool offset; not the names, not
    ``source``), bit for bit (floats by their exact repr)."""
    base_link: str
    tip_link: str
    joints: tuple[Joint, ...]
    tip: Transform = Transform()
    tool_offset: Vec = (0.0, 0.0, 0.0)
    source: str = field(default=_TEXT, compare=False)
    key: str = field(init=False, compare=False)

    def __post_init__(self):
        parts = ['arm_selforg.chain/1']
        for j in self.joints:
            parts.append(' '.join(map(repr, (j.type, j.origin, j.axis, j.lower, j.upper,
                                             j.velocity, j.effort))))
        parts.append(repr((self.tip, self.tool_offset)))
        object.__setattr__(self, 'key', hashlib.sha256('\n'.join(parts).encode()).hexdigest())

    @property
    def n(self) -> int:
        """N, the number of moving joints."""
        return len(self.joints)

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(j.name for j in self.joints)

    @property
    def tip_point(self) -> Vec:
        """The hand in the last joint's frame (m): ``tip`` applied to ``tool_offset``."""
        return _add(self.tip.translation, _apply(self.tip.rotation, self.tool_offset))


# --- small vector helpers (plain floats: the constants of compiled code) -------------------
def _apply(R: Mat, v) -> Vec:
    return tuple(R[i][0] * v[0] + R[i][1] * v[1] + R[i][2] * v[2] for i in range(3))


def _add(a, b) -> Vec:
    return (a[0] + b[0], a[1] + b[1], a[2] + b[2])


def rpy_matrix(roll: float, pitch: float, yaw: float) -> Mat:
    """URDF's fixed-axis roll-pitch-yaw: Rz(yaw) Ry(pitch) Rx(roll); exact 0 and 1 where an
    angle is 0."""
    cr, sr = math.cos(roll), math.sin(roll)
    cp, sp = math.cos(pitch), math.sin(pitch)
    cy, sy = math.cos(yaw), math.sin(yaw)
    return ((cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr),
            (sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr),
            (-sp, cp * sr, cp * cr))


# --- reading -------------------------------------------------------------------------------
class _Reader:
    """Errors of one source, each ``<source>: <where>: <what>`` on one line."""

    def __init__(self, source: str):
        self.source = source

    def error(self, where: str, what: str) -> URDFError:
        text = f'{self.source}: {where}: {what}' if where else f'{self.source}: {what}'
        return URDFError(' '.join(text.split()))

    def floats(self, text, n: int, where: str) -> tuple[float, ...]:
        parts = (text or '').split()
        try:
            values = tuple(float(x) for x in parts)
        except ValueError:
            hint = ' (a xacro expression: run xacro first)' if '${' in (text or '') else ''
            raise self.error(where, f'{text!r} is not {n} number(s){hint}') from None
        if len(values) != n or not all(math.isfinite(v) for v in values):
            raise self.error(where, f'{text!r} is not {n} finite number(s)')
        return values

    def number(self, el, attr: str, where: str) -> float | None:
        text = el.get(attr) if el is not None else None
        return None if text is None else self.floats(text, 1, f'{where} {attr}')[0]


_XACRO = 'xacro input is out of scope: run `xacro` on it first and pass the URDF it writes'


def _parse(robot_description) -> tuple[ET.Element, _Reader]:
    text = os.fspath(robot_description)
    if text.lstrip().startswith('<'):
        rd = _Reader(_TEXT)
    else:
        rd = _Reader(text)
        if text.endswith('.xacro'):
            raise rd.error('a .xacro file', _XACRO)
        try:
            with open(text, encoding='utf-8') as fh:
                text = fh.read()
        except FileNotFoundError:
            raise rd.error('', 'no such file') from None
        except (OSError, UnicodeDecodeError) as exc:
            raise rd.error('', f'cannot read: {exc}') from None
    try:
        root = ET.fromstring(text)
    except ET.ParseError as exc:
        if '<xacro:' in text:
            raise rd.error('<xacro:...>', _XACRO) from None
        raise rd.error('', f'not well-formed XML ({exc})') from None
    for el in root.iter():
        if isinstance(el.tag, str) and el.tag.startswith('{') and 'xacro' in el.tag:
            raise rd.error(f'<xacro:{el.tag.rpartition("}")[2]}>', _XACRO)
    if root.tag != 'robot':
        raise rd.error(f'<{root.tag}>', 'the root element is not <robot>')
    return root, rd


def _origin(rd: _Reader, el, where: str) -> Transform:
    o = el.find('origin')
    if o is None:
        return Transform()
    xyz = rd.floats(o.get('xyz', '0 0 0'), 3, f'{where} <origin xyz>')
    rpy = rd.floats(o.get('rpy', '0 0 0'), 3, f'{where} <origin rpy>')
    return Transform(rpy_matrix(*rpy), xyz)


def _joint(rd: _Reader, el, prefix: Transform) -> Joint:
    name, kind = el.get('name'), el.get('type')
    where = f'joint {name!r}'
    if el.find('mimic') is not None:
        raise rd.error(f'{where} <mimic>', 'a mimic joint in the chain is not supported')
    a = el.find('axis')
    axis = rd.floats(a.get('xyz') if a is not None else '1 0 0', 3, f'{where} <axis xyz>')
    norm = math.sqrt(sum(x * x for x in axis))
    if norm == 0.0:
        raise rd.error(f'{where} <axis xyz>', 'the axis is zero')
    axis = tuple(x / norm for x in axis) if norm != 1.0 else axis
    lim = el.find('limit')
    lower = upper = None
    if kind != 'continuous':
        missing = [k for k in ('lower', 'upper', 'velocity')
                   if lim is None or lim.get(k) is None]
        if missing:
            raise rd.error(f'{where} <limit>', f'a {kind} joint needs <limit lower upper '
                           f'velocity> (missing: {", ".join(missing)})')
        lower, upper = rd.number(lim, 'lower', f'{where} <limit>'), \
            rd.number(lim, 'upper', f'{where} <limit>')
        if lower > upper:
            raise rd.error(f'{where} <limit>', f'lower {lower!r} > upper {upper!r}')
    velocity = rd.number(lim, 'velocity', f'{where} <limit>')
    effort = rd.number(lim, 'effort', f'{where} <limit>')
    for label, v in (('velocity', velocity), ('effort', effort)):
        if v is not None and v <= 0.0:
            raise rd.error(f'{where} <limit {label}>', f'{v!r} is not positive')
    return Joint(name, kind, prefix.then(_origin(rd, el, where)), axis, lower, upper,
                 velocity, effort)


def read_chain(robot_description, base_link: str | None = None, tip_link: str | None = None,
               tool_offset=(0.0, 0.0, 0.0)) -> Chain:
    """The chain of a URDF (a file path, or the URDF text: anything starting with ``<``).

    ``base_link`` defaults to the tree's root, ``tip_link`` to the end of the only chain below
    ``base_link`` (a branching tree needs ``tip_link``); ``tool_offset`` (m) is a point in the
    tip frame, the hand."""
    root, rd = _parse(robot_description)
    links = {}
    for el in root.findall('link'):
        name = el.get('name')
        if name is None or name in links:
            raise rd.error(f'<link name={name!r}>', 'missing or duplicate link name')
        links[name] = el
    parent_of, children = {}, {name: [] for name in links}
    for el in root.findall('joint'):
        name = el.get('name')
        ends = [el.find(k) for k in ('parent', 'child')]
        where = f'joint {name!r}'
        for tag, end in zip(('parent', 'child'), ends):
            if end is None or end.get('link') not in links:
                got = None if end is None else end.get('link')
                raise rd.error(f'{where} <{tag} link={got!r}>', 'unknown link')
        parent, child = (e.get('link') for e in ends)
        if child in parent_of:
            other = parent_of[child].get('name')
            raise rd.error(f'{where} <child link={child!r}>',
                           f'the link already has the parent joint {other!r}')
        parent_of[child] = el
        children[parent].append(el)
    for label, name in (('base_link', base_link), ('tip_link', tip_link)):
        if name is not None and name not in links:
            raise rd.error(f'{label} {name!r}', 'unknown link')
    if base_link is None:
        roots = [n for n in links if n not in parent_of]
        if len(roots) != 1:
            raise rd.error('<robot>', f'{len(roots)} root links {roots}: give base_link')
        base_link = roots[0]
    if tip_link is None:
        tip_link, here = base_link, base_link
        while children[here]:
            if len(children[here]) > 1:
                leaves = sorted(_leaves(children, base_link))
                raise rd.error(f'link {here!r}', f'the tree branches (ends {leaves}): give '
                               'tip_link')
            here = tip_link = children[here][0].find('child').get('link')
    path, here = [], tip_link
    while here != base_link:
        if here not in parent_of:
            raise rd.error(f'base_link {base_link!r}, tip_link {tip_link!r}',
                           'no chain between them (the tip is not below the base)')
        path.append(parent_of[here])
        here = path[-1].find('parent').get('link')
    joints, prefix = [], Transform()
    for el in reversed(path):
        kind = el.get('type')
        where = f'joint {el.get("name")!r}'
        if kind == 'fixed':
            prefix = prefix.then(_origin(rd, el, where))
        elif kind in MOVING:
            joints.append(_joint(rd, el, prefix))
            prefix = Transform()
        elif kind in _REFUSED:
            raise rd.error(f'{where} type={kind!r}', f'{_REFUSED[kind]} cannot be in the chain')
        else:
            raise rd.error(f'{where} type={kind!r}', 'unknown joint type')
    if not joints:
        raise rd.error(f'base_link {base_link!r}, tip_link {tip_link!r}',
                       'no moving joint between them')
    tool = rd.floats(' '.join(map(repr, tool_offset)), 3, 'tool_offset')
    return Chain(base_link, tip_link, tuple(joints), prefix, tool, rd.source)


def _leaves(children, link):
    if not children[link]:
        return [link]
    return [x for el in children[link] for x in _leaves(children, el.find('child').get('link'))]


# --- ros2_control joint_limits -------------------------------------------------------------
_LIMIT_KEYS = {'has_position_limits', 'min_position', 'max_position', 'has_velocity_limits',
               'max_velocity', 'has_acceleration_limits', 'max_acceleration',
               'has_deceleration_limits', 'max_deceleration', 'has_jerk_limits', 'max_jerk',
               'has_effort_limits', 'max_effort', 'angle_wraps', 'has_soft_limits',
               'k_position', 'k_velocity', 'soft_lower_limit', 'soft_upper_limit'}
"""The keys of ros2_control's joint_limits (joint_limits_rosparam.hpp); those used here are
the position, velocity and effort limits."""


def joint_limits(path_or_dict, chain: Chain) -> Chain:
    """``chain`` with the limits of a ros2_control ``joint_limits`` YAML (a file path or the
    loaded mapping: ``{joint_limits: {<joint>: {has_velocity_limits, max_velocity,
    has_position_limits, min_position, max_position, ...}}}``), never looser than the URDF's:
    each limit becomes the tighter of the two."""
    if isinstance(path_or_dict, (str, os.PathLike)):
        import yaml
        rd = _Reader(os.fspath(path_or_dict))
        try:
            with open(path_or_dict, encoding='utf-8') as fh:
                data = yaml.safe_load(fh)
        except FileNotFoundError:
            raise rd.error('', 'no such file') from None
        except (OSError, yaml.YAMLError) as exc:
            raise rd.error('', f'cannot read: {exc}') from None
    else:
        rd, data = _Reader('joint_limits mapping'), path_or_dict
    table = data.get('joint_limits') if isinstance(data, dict) else None
    if not isinstance(table, dict):
        raise rd.error('joint_limits', 'no mapping joint_limits: {<joint>: {...}}')
    joints = {j.name: j for j in chain.joints}
    for name, row in table.items():
        where = f'joint_limits.{name}'
        if name not in joints:
            raise rd.error(where, f'no such joint in the chain (joints: {list(joints)})')
        if not isinstance(row, dict):
            raise rd.error(where, 'not a mapping')
        unknown = sorted(set(row) - _LIMIT_KEYS)
        if unknown:
            raise rd.error(f'{where}.{unknown[0]}', 'not a ros2_control joint limit')
        j = joints[name]
        lower, upper, velocity, effort = j.lower, j.upper, j.velocity, j.effort
        if _flag(rd, row, 'has_position_limits', where):
            lo = _value(rd, row, 'min_position', where)
            hi = _value(rd, row, 'max_position', where)
            lower = lo if lower is None else max(lower, lo)
            upper = hi if upper is None else min(upper, hi)
            if lower > upper:
                raise rd.error(where, f'the position limits [{lo!r}, {hi!r}] leave nothing of '
                               f'the URDF\'s [{j.lower!r}, {j.upper!r}]')
        if _flag(rd, row, 'has_velocity_limits', where):
            v = _value(rd, row, 'max_velocity', where, positive=True)
            velocity = v if velocity is None else min(velocity, v)
        if _flag(rd, row, 'has_effort_limits', where):
            e = _value(rd, row, 'max_effort', where, positive=True)
            effort = e if effort is None else min(effort, e)
        joints[name] = replace(j, lower=lower, upper=upper, velocity=velocity, effort=effort)
    return replace(chain, joints=tuple(joints[j.name] for j in chain.joints))


def _flag(rd: _Reader, row: dict, key: str, where: str) -> bool:
    value = row.get(key, False)
    if not isinstance(value, bool):
        raise rd.error(f'{where}.{key}', f'{value!r} is not true or false')
    return value


def _value(rd: _Reader, row: dict, key: str, where: str, positive: bool = False) -> float:
    value = row.get(key)
    if isinstance(value, str):          # PyYAML reads 1e-3 as a string (YAML 1.1)
        try:
            value = float(value)
        except ValueError:
            pass
    if isinstance(value, bool) or not isinstance(value, (int, float)) \
            or not math.isfinite(value) or (positive and value <= 0.0):
        raise rd.error(f'{where}.{key}', f'{value!r} is not a finite '
                       f'{"positive " if positive else ""}number (needed by its has_ flag)')
    return float(value)
