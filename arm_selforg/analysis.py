"""Analyse a recorded bag without a graph: Eq. (9) metrics and the figures of the paper.

The numbers come from :class:`arm_selforg.graph.monitor.FollowingMonitor` fed with the
``controller/internals`` rows in the order they were recorded, which is exactly what the live
``metrics`` node does with the same rows (they carry Eq. (9)'s thresholds).
"""
from __future__ import annotations

import math
import os

import numpy as np

from .bag.reader import BagError, BagReader
from .core.following import criterion_of
from .core.params import CRITERION_PARAMETERS
from .graph import topics as T
from .graph.monitor import FollowingMonitor
from .nodes.bag_ros import DecodeError, deserialize

INTERNALS_TYPE = 'std_msgs/msg/Float64MultiArray'
JOINT_STATES_TYPE = 'sensor_msgs/msg/JointState'


def _topic(reader: BagReader, name: str) -> str | None:
    topics = reader.topics()
    for cand in ('/' + name.lstrip('/'), name):
        if cand in topics:
            return cand
    return None


def analyze(reader: BagReader, *, keep_series: bool = True, sets=()) -> dict:
    """Summary (keys of the metrics node: p_close, p_new, episodes, steps, ...), the episode
    list and, with ``keep_series``, the arrays the figures need. Eq. (9)'s thresholds come
    from the rows (the controller's values at each step); the criterion (``criterion``,
    ``criterion_band``, ``tau_gap``, with dt) from the bag's stored parameters (the live
    metrics node's), changed by ``sets`` (``NAME=VALUE`` items; ParameterError)."""
    internals = _topic(reader, T.TOPIC_INTERNALS)
    if internals is None:
        raise BagError(f'{reader.path}: no {T.absolute(T.TOPIC_INTERNALS)} topic: nothing to '
                       f'analyse (topics: {", ".join(sorted(reader.topics())) or "none"})')
    itype = reader.topics()[internals].type
    if itype != INTERNALS_TYPE:
        raise BagError(f'{reader.path}: topic {internals} has type {itype or "(unknown)"}, '
                       f'expected {INTERNALS_TYPE}')
    joints = _topic(reader, T.TOPIC_JOINT_STATES)
    if joints is not None and reader.topics()[joints].type != JOINT_STATES_TYPE:
        joints = None
    stored = stored_configuration(reader.custom_data().get('arm_selforg.params') or '')
    arm = stored_arm(stored)
    params = criterion_params(stored, sets)
    mon = FollowingMonitor(criterion=criterion_of(params))
    rows, follow, js = [], [], []
    undecodable = 0
    for m in reader.messages(topics={internals} | ({joints} if joints else set())):
        try:
            if m.topic == internals:
                msg = deserialize(m.data, INTERNALS_TYPE)
                label = msg.layout.dim[0].label if msg.layout.dim else ''
                res = mon.update(msg.data, label or None)
                if keep_series and res is not None:
                    rows.append(mon.decoder.decode(msg.data))
                    follow.append(res.following)
            elif keep_series:
                msg = deserialize(m.data, JOINT_STATES_TYPE)
                t = msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec
                names, vel = list(msg.name), list(msg.velocity)
                if len(vel) == len(names) and all(j in names for j in arm.names):
                    js.append((t, m.log_time, *(vel[names.index(j)] for j in arm.names)))
        except DecodeError:
            undecodable += 1
    mon.finish()
    summary = mon.summary()
    summary['episode_list'] = [[int(a), int(b), int(c)] for a, b, c in mon.episodes]
    summary['undecodable'] = undecodable
    summary['reject_reason'] = mon.last_reject_reason
    summary['problems'] = list(reader.problems)
    summary['first_seen_s'] = {t.name: t.seen_after_s for t in reader.topics().values()
                               if t.seen_after_s is not None}
    summary['bag'] = reader.path
    summary['criterion'] = {k: params[k] for k in ('dt',) + CRITERION_PARAMETERS}
    if keep_series:
        summary['_series'] = {'rows': rows, 'following': np.array(follow, bool), 'arm': arm,
                              'joint_states': np.array(js) if js else
                              np.zeros((0, 2 + arm.n))}
    return summary


def stored_arm(stored):
    """The :class:`~arm_selforg.graph.joints.Joints` of a bag's stored configuration (None:
    the paper's arm); its joint_states are read by these names."""
    from .core.config import resolve
    from .graph.joints import joints_of
    return joints_of(stored.params if stored is not None else resolve([]).params)


def criterion_params(stored, sets=()):
    """The parameters the criterion is taken from: the stored configuration's (else the
    model's defaults) with ``sets`` (``NAME=VALUE``: only dt and the criterion's names)."""
    from .core.config import Layer, resolve, set_layer
    from .core.params import ParameterError
    layer = set_layer(sets)
    for name in layer.values:
        if name not in ('dt',) + CRITERION_PARAMETERS:
            raise ParameterError(f'--set {name}: analyze takes only the criterion\'s '
                                 f'parameters: {", ".join(("dt",) + CRITERION_PARAMETERS)}')
    base = {k: stored.params[k] for k in ('dt',) + CRITERION_PARAMETERS} if stored else {}
    if 'criterion' in layer.values:      # a new criterion derives its own band and tau_gap
        base = {k: v for k, v in base.items() if k == 'dt'}
    return resolve([Layer("the bag's stored parameters", base), layer]).params


def stored_variant(params_file: str) -> str | None:
    """The ``variant`` of the parameter file a recorder stored (None if it has none)."""
    import yaml

    from .core.config import load_yaml
    try:
        doc = load_yaml(params_file)
    except yaml.YAMLError:     # a damaged custom_data entry: no variant, not a crash
        return None
    for body in (doc or {}).values() if isinstance(doc, dict) else ():
        v = (body or {}).get('ros__parameters', {}).get('variant') \
            if isinstance(body, dict) else None
        if v is not None:
            return str(v)
    return None


def stored_configuration(params_file: str):
    """The resolved configuration (:class:`~arm_selforg.core.config.Resolved`: ``params``,
    node settings in ``extra``) of the parameter file a recorder stored; None if it is missing
    or cannot be resolved."""
    import yaml

    from .core.config import Layer, load_yaml, parameter_values, resolve
    from .core.params import ParameterError
    from .graph.parameters import ALL_SETTINGS
    try:
        values = parameter_values(load_yaml(params_file), "the bag's stored parameters")
        return resolve([Layer("the bag's stored parameters", values)], extra=ALL_SETTINGS,
                       strict=False)
    except (yaml.YAMLError, ParameterError):
        return None


def json_summary(summary: dict) -> dict:
    """JSON-safe copy (NaN -> null, no arrays)."""
    out = {}
    for k, v in summary.items():
        if k.startswith('_'):
            continue
        out[k] = None if isinstance(v, float) and math.isnan(v) else v
    return out


def plot(summary: dict, outdir: str) -> list[str]:
    """fig3_timeseries.png and fig2_rho_R.png (arm_selforg.figures) in ``outdir``."""
    from . import figures
    os.makedirs(outdir, exist_ok=True)
    ser = summary['_series']
    rows, js = ser['rows'], ser['joint_states']
    t = np.array([r.t for r in rows])
    R = np.array([r.distances for r in rows]) if rows else np.zeros((0, 0))
    velocities = None
    if len(js):
        tj = js[:, 0]
        if len(t) and not (tj.min() <= t.max() and tj.max() >= t.min()):
            tj = t[0] + (js[:, 1] - js[0, 1]) * 1e-9     # stamps on another clock: log time
        if ser['arm'].planar:
            # graph.topics: shoulder velocity = d alpha/dt, elbow velocity = -d beta/dt; these
            # are T(v_alpha), T(v_beta) of Eq. (5), not the unsquashed v of the paper's Fig. 3
            velocities = (tj, [(js[:, 2], r'$\dot\alpha = T(v_\alpha)$'),
                               (-js[:, 3], r'$\dot\beta = T(v_\beta)$')])
        else:
            velocities = (tj, [(js[:, 2 + i], name.replace('_', ' '))
                               for i, name in enumerate(ser['arm'].names)])
    series = figures.Series(t=t, v_arm=np.array([r.v_arm for r in rows]),
                            U=np.array([r.U for r in rows]), f=np.array([r.f for r in rows]),
                            following=ser['following'], R=R, velocities=velocities,
                            E_t=rows[-1].E_t if rows else None)
    p_close = summary['p_close']
    paths = [figures.timeseries(series, f'{os.path.basename(summary["bag"])}: P_close '
                                f'{p_close:.3f}, episodes {summary["episodes"]}; shaded: '
                                'Eq. (9) holds', os.path.join(outdir, 'fig3_timeseries.png'))]
    fig, ax = figures.figure(1, 1, size=(6, 4))
    if R.size:
        edges = np.linspace(0.0, max(float(R.max()), 1e-9), 61)
        dens = [np.histogram(R.ravel(), edges, density=True)[0]]
        labels = ['all objects']
        for i in range(R.shape[1]):
            dens.append(np.histogram(R[:, i], edges, density=True)[0])
            labels.append(f'$R_{i}$')
        figures.distance(ax[0, 0], edges, dens, labels)
    ax[0, 0].set_title('distribution of hand-object distances (Fig. 2)')
    paths.append(figures.save(fig, os.path.join(outdir, 'fig2_rho_R.png')))
    return paths
