"""Decode the few CDR messages the analyser needs (little/big endian XCDR1, no ROS).

``std_msgs/msg/Float64MultiArray``, ``sensor_msgs/msg/JointState``,
``geometry_msgs/msg/PointStamped``. Alignment counts from the end of the 4-byte encapsulation
header, as in the ROS 2 CDR encoding.
"""
from __future__ import annotations

import struct

import numpy as np


class CdrError(ValueError):
    """Bytes that are not the expected message."""


class _Buf:
    def __init__(self, data: bytes):
        if len(data) < 4 or data[0] != 0 or data[1] not in (0, 1):
            raise CdrError('no CDR encapsulation header')
        self.d = memoryview(data)
        self.e = '<' if data[1] == 1 else '>'
        self.p = 4

    def align(self, n: int) -> None:
        self.p += (-(self.p - 4)) % n

    def u32(self) -> int:
        self.align(4)
        if self.p + 4 > len(self.d):
            raise CdrError('message ends early')
        v = struct.unpack_from(self.e + 'I', self.d, self.p)[0]
        self.p += 4
        return v

    def i32(self) -> int:
        self.align(4)
        v = struct.unpack_from(self.e + 'i', self.d, self.p)[0]
        self.p += 4
        return v

    def string(self) -> str:
        n = self.u32()
        if self.p + n > len(self.d):
            raise CdrError('string runs past the end')
        s = bytes(self.d[self.p:self.p + n]).rstrip(b'\0').decode('utf-8', 'replace')
        self.p += n
        return s

    def f64s(self, n: int | None = None) -> np.ndarray:
        if n is None:
            n = self.u32()
        if n == 0:
            return np.zeros(0)
        self.align(8)
        end = self.p + 8 * n
        if end > len(self.d):
            raise CdrError('array runs past the end')
        a = np.frombuffer(self.d[self.p:end], dtype=np.dtype(self.e + 'f8')).astype(float)
        self.p = end
        return a

    def stamp(self) -> float:
        sec = self.i32()
        nsec = self.u32()
        return sec + nsec * 1e-9


def float64_multiarray(data: bytes) -> tuple[np.ndarray, str]:
    """(data, label of layout.dim[0] or '')."""
    b = _Buf(data)
    label = ''
    for i in range(b.u32()):
        s = b.string()
        b.u32()
        b.u32()
        if i == 0:
            label = s
    b.u32()  # data_offset
    return b.f64s(), label


def joint_state(data: bytes) -> tuple[float, list[str], np.ndarray, np.ndarray]:
    """(header stamp in s, names, positions, velocities)."""
    b = _Buf(data)
    t = b.stamp()
    b.string()
    names = [b.string() for _ in range(b.u32())]
    pos = b.f64s()
    vel = b.f64s()
    return t, names, pos, vel


def point_stamped(data: bytes) -> tuple[float, np.ndarray]:
    b = _Buf(data)
    t = b.stamp()
    b.string()
    return t, b.f64s(3)
