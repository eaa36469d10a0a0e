"""Checks of the nodes' inputs as plain data (no ROS): a bad message is dropped with a reason.

Each function returns the usable values or raises :class:`InputError` whose text names the
topic's field and what was expected; the nodes log it (throttled) and keep running.
"""
from __future__ import annotations

import math
import struct

import numpy as np


class InputError(ValueError):
    """A message that cannot be used: the reason names the field; ``key`` is its kind (for
    throttling one warning per kind)."""

    def __init__(self, reason: str, key: str = ''):
        super().__init__(reason)
        self.key = key or reason.split(' with ')[0]


def target_positions(xs, ys, n: int) -> tuple[list[float], list[float]]:
    """The objects' positions (m) from a PoseArray's poses, as floats. Plain Python: on a few
    values numpy's calls cost more than the work (measured: the controller's checks of one
    message 24 us with numpy, 9.5 us so)."""
    if len(xs) != n:
        raise InputError(f'targets with {len(xs)} poses: expected n_targets = {n}', 'poses')
    tx, ty = as_floats(xs), as_floats(ys)
    if not all(map(math.isfinite, tx + ty)):
        raise InputError('targets with NaN/inf positions (poses[i].position)', 'positions')
    return tx, ty


def as_floats(values) -> list[float]:
    """A numpy array's or a sequence's values as a list of Python floats."""
    return values.tolist() if isinstance(values, np.ndarray) else [float(v) for v in values]


def joint_positions(names, positions, joints) -> list[float]:
    """The positions (rad) of ``joints``, in that order, from a JointState's name and position
    arrays, read by name: any order, other joints (a gripper's) ignored."""
    names = list(names)
    missing = [j for j in joints if j not in names]
    if missing:
        raise InputError(f'joint_states without joint{"s" if len(missing) > 1 else ""} '
                         f'{", ".join(missing)} of the arm (name: {names})', 'joint names')
    idx = [names.index(j) for j in joints]
    if len(positions) != len(names):
        raise InputError(f'joint_states with {len(names)} names but {len(positions)} '
                         'positions', 'joint positions')
    q = [float(positions[i]) for i in idx]
    if not all(math.isfinite(v) for v in q):
        raise InputError('joint_states with NaN/inf positions', 'joint values')
    return q


def joint_command(data, joints) -> list[float]:
    """The joint velocities (rad/s) of a forward_command_controller command, one per joint of
    ``joints`` in that order (what the arm drivers accept)."""
    if len(data) != len(joints):
        raise InputError(f'command with {len(data)} values ignored: expected one per joint '
                         f'{list(joints)}', 'command length')
    values = [float(v) for v in data]
    if not all(math.isfinite(v) for v in values):
        raise InputError('command with NaN/inf ignored', 'command values')
    return values


CDR_LE = b'\x00\x01'
"""The encapsulation of little-endian plain CDR (XCDR1), what Fast DDS writes here."""


def pose_array_from_cdr(raw: bytes) -> tuple[str, int, np.ndarray, np.ndarray, np.ndarray]:
    """(frame_id, stamp ns, x, y, z) of a serialized geometry_msgs/PoseArray in little-endian
    CDR (the first two bytes :data:`CDR_LE`; ValueError for another encapsulation, which the
    caller deserializes the slow way), without building a Python object per pose: the
    positions are read straight from the bytes (m, the same doubles). Truncated or
    inconsistent bytes raise :class:`InputError`."""
    if raw[:2] != CDR_LE:
        raise ValueError('not little-endian CDR')
    body = memoryview(raw)[4:]          # offsets and alignment count from here
    try:
        sec, nanosec, length = _HEAD.unpack_from(body, 0)
        end = 12 + length
        if length < 1 or end > len(body) or body[end - 1] != 0:
            raise InputError('targets with a malformed header.frame_id', 'cdr')
        frame = bytes(body[12:end - 1]).decode('utf-8')
        at = (end + 3) & ~3
        (n,) = _COUNT.unpack_from(body, at)
        at = (at + 4 + 7) & ~7
        if n and at + 56 * n > len(body):
            raise InputError(f'targets with {n} poses in {len(body)} bytes', 'cdr')
        poses = np.frombuffer(body, dtype='<f8', count=7 * n, offset=at).reshape(n, 7) if n \
            else np.zeros((0, 7))
    except (struct.error, UnicodeDecodeError):
        raise InputError('targets message is not a PoseArray (CDR)', 'cdr') from None
    return frame, sec * 1_000_000_000 + nanosec, poses[:, 0], poses[:, 1], poses[:, 2]


_HEAD = struct.Struct('<iII')       # stamp.sec, stamp.nanosec, frame_id length (with NUL)
_COUNT = struct.Struct('<I')
