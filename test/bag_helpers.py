"""Helpers for the bag tests: CDR bytes made by the independent rosbags serializer, a bag of
synthetic controller/internals, corrupting files."""
from __future__ import annotations

import numpy as np
from rosbags.typesys import Stores, get_typestore

from arm_selforg.bag import BagWriter, qos_profile
from arm_selforg.graph import internals
from arm_selforg.graph import topics as T

TS = get_typestore(Stores.ROS2_KILTED)
LABELS = ','.join(internals.labels(('f0',), 3))


def cdr(type_name: str, msg) -> bytes:
    return bytes(TS.serialize_cdr(msg, type_name))


def internals_msg(values, label: str = LABELS) -> bytes:
    F = TS.types['std_msgs/msg/Float64MultiArray']
    L = TS.types['std_msgs/msg/MultiArrayLayout']
    D = TS.types['std_msgs/msg/MultiArrayDimension']
    return cdr('std_msgs/msg/Float64MultiArray', F(
        layout=L(dim=[D(label=label, size=len(values), stride=1)], data_offset=0),
        data=np.asarray(values, dtype=float)))


def joint_state_msg(t: float, pos, vel) -> bytes:
    JS = TS.types['sensor_msgs/msg/JointState']
    H = TS.types['std_msgs/msg/Header']
    Time = TS.types['builtin_interfaces/msg/Time']
    sec = int(t)
    return cdr('sensor_msgs/msg/JointState', JS(
        header=H(stamp=Time(sec=sec, nanosec=int(round((t - sec) * 1e9))), frame_id=''),
        name=list(T.JOINT_NAMES), position=np.asarray(pos, float),
        velocity=np.asarray(vel, float), effort=np.zeros(0)))


def synthetic_internals(n_steps: int = 3000, seed: int = 1, dt: float = 0.01):
    """Internals rows (graph.internals, ED's state f0, 3 objects; E_t = 0.85 J, v_tar_max =
    0.1 m/s) with following phases (U < E_t, f < 0, slow hand) alternating with exploration,
    the nearest object changing between episodes."""
    rng = np.random.default_rng(seed)
    rows = []
    phase_len = rng.integers(50, 300, size=n_steps)
    k, i, following = 0, 0, False
    while k < n_steps:
        length = int(phase_len[i])
        target = int(rng.integers(0, 3))
        for _ in range(min(length, n_steps - k)):
            t = k * dt
            U = 0.2 if following else 5.0
            f = -0.3 if following else 0.4
            v = 0.02 if following else 0.8
            R = rng.uniform(0.5, 2.0, size=3)
            R[target] = 0.1 if following else R[target]
            nearest = int(np.argmin(R))
            rows.append(internals.encode(t, k, U, f, v, 0.85, 0.1, nearest, (0.0,), R,
                                         f_limit=-71.4, hand=(0.0, 0.0, 0.0)))
            k += 1
        following = not following
        i += 1
    return rows


def write_internals_bag(path: str, rows, compression: str = 'none', t0_ns: int = 10**18,
                        dt: float = 0.01, chunk_size: int = 768 * 1024, label: str = LABELS,
                        custom_data: dict | None = None) -> None:
    with BagWriter(path, compression=compression, chunk_size=chunk_size,
                   custom_data=custom_data or {}) as w:
        w.add_topic('/controller/internals', 'std_msgs/msg/Float64MultiArray', [qos_profile()])
        w.add_topic('/joint_states', 'sensor_msgs/msg/JointState', [qos_profile()])
        for k, r in enumerate(rows):
            ns = t0_ns + int(k * dt * 1e9)
            w.write('/joint_states', joint_state_msg(r[0], [0.1 * k, 1.0], [0.3, -0.2]), ns, ns)
            w.write('/controller/internals', internals_msg(r, label), ns + 1000, ns)
