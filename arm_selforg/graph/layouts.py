"""The viewer layouts of one arm (no ROS): the package's Foxglove and PlotJuggler layouts
(config/foxglove/arm_selforg.json, config/plotjuggler/arm_selforg.xml, drawn for the paper's
arm) made for another arm's joints and size.

Foxglove's 3D view draws any arm from ``/robot_description`` and ``/tf``; what changes is its
base frame (the view follows it), the camera's distance and the grid (both about 4 reaches
across, as the paper's 2 m arm has 8 m; the grid in cells of 1, 2 or 5 x 10^k m).
PlotJuggler names a JointState series by its joint: the joint-position panel gets one curve
per joint of the arm. Everything else (U, f, the phase,
the hand, P_close, P_new) is the same topics and fields for every arm.
"""
from __future__ import annotations

import copy
import math
import xml.etree.ElementTree as ET

from .topics import TOPIC_JOINT_STATES, absolute

SPAN = 4.0
"""The 3D view's camera distance and grid size, in reaches of the arm (the paper's: 8 m)."""
COLOURS = ('#17becf', '#bcbd22', '#e377c2', '#8c564b', '#7f7f7f', '#9467bd', '#d62728',
           '#2ca02c', '#ff7f0e', '#1f77b4')


def foxglove_layout(template: dict, base: str, reach: float) -> dict:
    """The Foxglove layout ``template`` for an arm with the base frame ``base`` and the reach
    ``reach`` (m)."""
    out = copy.deepcopy(template)
    cell = grid_cell(SPAN * reach / 8)
    divisions = math.ceil(SPAN * reach / cell - 1e-9)
    size = round(divisions * cell, 6)
    for panel_id, cfg in out['configById'].items():
        if not panel_id.startswith('3D!'):
            continue
        cfg['followTf'] = base
        cfg['cameraState']['distance'] = size
        for layer in cfg['layers'].values():
            if layer.get('layerId') == 'foxglove.Grid':
                layer['frameId'] = base
                layer['size'], layer['divisions'] = size, divisions
                layer['label'] = f'Grid ({cell:g} m)'
    return out


def grid_cell(raw: float) -> float:
    """The smallest of 1, 2, 5 x 10^k m that is at least ``raw`` (m)."""
    k = math.floor(math.log10(raw))
    return next(round(m * 10.0 ** k, 12) for m in (1, 2, 5, 10) if m * 10.0 ** k >= raw - 1e-12)


def plotjuggler_layout(template: str, names) -> str:
    """The PlotJuggler layout ``template`` (its XML text) with the joint-position curves of the
    joints ``names``."""
    root = ET.fromstring(template)
    prefix = absolute(TOPIC_JOINT_STATES) + '/'
    for plot in root.iter('plot'):
        curves = [c for c in plot.findall('curve') if c.get('name', '').startswith(prefix)]
        if not curves:
            continue
        field = curves[0].get('name').rsplit('/', 1)[1]
        for c in curves:
            plot.remove(c)
        for i, name in enumerate(names):
            ET.SubElement(plot, 'curve', name=f'{prefix}{name}/{field}',
                          color=COLOURS[i % len(COLOURS)])
    ET.indent(root, space=' ')
    head = template[:template.index('<root')]       # the declaration and the comment
    return head + ET.tostring(root, encoding='unicode') + '\n'
