"""Message definitions for bag schemas, found the way rosbag2 finds them (no ROS import).

A type ``pkg/msg/Type`` is looked up as ``share/pkg/msg/Type.msg`` under every prefix of
``AMENT_PREFIX_PATH`` and then ``sys.prefix`` (the venv the ROS wheels are installed in). The
full definition is the type's own text followed by each dependency, depth first, sorted, each
once, after a separator line of 80 ``=`` and a ``MSG: pkg/Type`` header: the ``ros2msg``
schema text rosbag2's MCAP plugin writes. The RIHS01 type hash comes from the ``Type.json``
type description installed beside the ``.msg`` file.
"""
from __future__ import annotations

import json
import os
import re
import sys
from dataclasses import dataclass
from functools import lru_cache

SEPARATOR = '=' * 80
PRIMITIVES = frozenset({
    'bool', 'byte', 'char', 'float32', 'float64', 'int8', 'uint8', 'int16', 'uint16',
    'int32', 'uint32', 'int64', 'uint64', 'string', 'wstring'})
_TYPE_RE = re.compile(r'^([A-Za-z][A-Za-z0-9_]*)/(?:(msg|srv|action)/)?([A-Za-z][A-Za-z0-9_]*)$')


class UnknownMessageType(LookupError):
    """A message type whose definition is not installed (or whose name is not a type)."""


@dataclass(frozen=True)
class MessageDefinition:
    """``name`` (pkg/msg/Type), ``encoding`` ('ros2msg'), full ``text``, ``type_hash``."""

    name: str
    encoding: str
    text: str
    type_hash: str


def split_type(name: str) -> tuple[str, str, str]:
    """'std_msgs/msg/Header' or 'std_msgs/Header' -> ('std_msgs', 'msg', 'Header')."""
    m = _TYPE_RE.match(name.strip())
    if not m:
        raise UnknownMessageType(f'{name!r} is not a message type name (expected pkg/msg/Type)')
    return m.group(1), m.group(2) or 'msg', m.group(3)


def canonical(name: str) -> str:
    """The rosbag2 / rclpy spelling ``pkg/msg/Type``."""
    pkg, ns, typ = split_type(name)
    return f'{pkg}/{ns}/{typ}'


def prefixes() -> list[str]:
    """Install prefixes searched for ``share/<pkg>``: AMENT_PREFIX_PATH, then sys.prefix."""
    out = [p for p in os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep) if p]
    for p in (sys.prefix, sys.base_prefix):
        if p not in out:
            out.append(p)
    return out


def _find(pkg: str, ns: str, typ: str, ext: str) -> str | None:
    for prefix in prefixes():
        path = os.path.join(prefix, 'share', pkg, ns, typ + ext)
        if os.path.isfile(path):
            return path
    return None


def _dependencies(text: str, package: str) -> list[str]:
    """Non-primitive field types of a .msg text as 'pkg/Type', sorted and unique."""
    deps = set()
    for line in text.splitlines():
        line = line.split('#', 1)[0].strip()
        if not line:
            continue
        field_type = line.split()[0]
        if '=' in field_type:          # 'string<=5' bounded string, or a malformed line
            field_type = field_type.split('<', 1)[0]
        field_type = field_type.split('[', 1)[0].split('<', 1)[0]
        if field_type in PRIMITIVES or not field_type:
            continue
        if '/' not in field_type:
            field_type = f'{package}/{field_type}'
        pkg, _, typ = split_type(field_type)
        deps.add(f'{pkg}/{typ}')
    return sorted(deps)


@lru_cache(maxsize=None)
def _msg_text(pkg: str, ns: str, typ: str) -> str:
    path = _find(pkg, ns, typ, '.msg')
    if path is None:
        raise UnknownMessageType(
            f'no definition for {pkg}/{ns}/{typ}: share/{pkg}/{ns}/{typ}.msg not found under '
            f'{os.pathsep.join(prefixes())}')
    with open(path, encoding='utf-8') as fh:
        return fh.read()


def full_text(name: str) -> str:
    """rosbag2's ``ros2msg`` full text of ``name`` with all dependencies appended."""
    seen: set[str] = set()

    def append(pkg: str, ns: str, typ: str, depth: int) -> str:
        if depth <= 0:
            raise UnknownMessageType(f'definition of {name} nests deeper than 50 levels')
        text = _msg_text(pkg, ns, typ)
        out = text
        for dep in _dependencies(text, pkg):
            if dep in seen:
                continue
            seen.add(dep)
            dpkg, dns, dtyp = split_type(dep)
            out += f'\n{SEPARATOR}\nMSG: {dep}\n' + append(dpkg, dns, dtyp, depth - 1)
        return out

    return append(*split_type(name), 50)


@lru_cache(maxsize=None)
def type_hash(name: str) -> str:
    """The RIHS01 hash of ``name`` from its installed type description ('' if none is found)."""
    pkg, ns, typ = split_type(name)
    path = _find(pkg, ns, typ, '.json')
    if path is None:
        return ''
    try:
        with open(path, encoding='utf-8') as fh:
            doc = json.load(fh)
    except (OSError, ValueError):
        return ''
    want = f'{pkg}/{ns}/{typ}'
    for entry in doc.get('type_hashes', []):
        if entry.get('type_name') == want:
            return str(entry.get('hash_string', ''))
    return ''


@lru_cache(maxsize=None)
def lookup(name: str) -> MessageDefinition:
    """The schema of ``name``; raises :class:`UnknownMessageType` when not installed."""
    name = canonical(name)
    return MessageDefinition(name, 'ros2msg', full_text(name), type_hash(name))
