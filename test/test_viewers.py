"""The viewer layouts (config/foxglove/arm_selforg.json, config/plotjuggler/arm_selforg.xml):
each parses in the structure its app reads, every topic it names is one the suite publishes
(arm_selforg/graph/topics.py, plus robot_state_publisher's robot_description and /tf), every
field path is valid for that topic's ROS message type (resolved with the message classes'
get_fields_and_field_types()), every index into controller/internals is a field of the row
(arm_selforg/graph/internals.py) under its own name, and the layouts show what they are for:
the arm from the URDF (Foxglove), the objects' markers, f, U, the phase and the hand. The
layouts `arm_selforg layouts` makes for a robot (graph/layouts.py: a Panda's) pass the same
checks with its joints and base frame. A running suite advertises those topics with those
types (the ROS test at the end)."""
import importlib
import json
import os
import re
import xml.etree.ElementTree as ET

import pytest

from arm_selforg.graph import internals
from arm_selforg.graph import topics as T

from common import wait_for
from nodes_helpers import REPO, Probe, log_text, start_node, stop

FOXGLOVE = os.path.join(REPO, 'config', 'foxglove', 'arm_selforg.json')
PLOTJUGGLER = os.path.join(REPO, 'config', 'plotjuggler', 'arm_selforg.xml')
ARMS = ('planar', 'panda')
"""The layouts checked: the package's (the paper's arm) and those made for a Panda."""

ROBOT_STATE_PUBLISHER = {'/robot_description': 'std_msgs/msg/String',
                         '/tf': 'tf2_msgs/msg/TFMessage', '/tf_static': 'tf2_msgs/msg/TFMessage'}
"""What robot_state_publisher (the launch file) adds for the 3D view: the URDF and the TF."""
PUBLISHED = {**{T.absolute(k): v for k, v in T.MESSAGE_TYPES.items()}, **ROBOT_STATE_PUBLISHER}
INTERNALS = T.absolute(T.TOPIC_INTERNALS)
PRIMITIVES = {'boolean', 'octet', 'char', 'float', 'double', 'int8', 'uint8', 'int16', 'uint16',
              'int32', 'uint32', 'int64', 'uint64', 'string', 'wstring'}


# --- message types ------------------------------------------------------------------------
def message_class(type_name: str):
    """'std_msgs/msg/Float64' or 'std_msgs/Float64' -> the Python message class."""
    pkg, *_, name = type_name.split('/')
    return getattr(importlib.import_module(f'{pkg}.msg'), name)


def element(field_type: str) -> tuple[str, bool]:
    """(element type, is an array) of a get_fields_and_field_types() type string:
    'sequence<double>', 'sequence<geometry_msgs/Pose, 5>', 'double[3]', 'string<=8'."""
    m = re.fullmatch(r'sequence<([^,>]+)(?:,\s*\d+)?>', field_type)
    if m:
        return m.group(1), True
    m = re.fullmatch(r'(.+)\[\d+\]', field_type)
    if m:
        return m.group(1), True
    return re.sub(r'<=\d+$', '', field_type), False


def leaf_type(type_name: str, steps) -> str:
    """The primitive type at ``steps`` ([(field, index or None), ...]) of ``type_name``;
    AssertionError naming the step that does not exist."""
    current = type_name
    for field, index in steps:
        assert current not in PRIMITIVES, f'{type_name}: {field!r} below primitive {current}'
        fields = message_class(current).get_fields_and_field_types()
        assert field in fields, f'{type_name}: no field {field!r} in {current} ({list(fields)})'
        current, is_array = element(fields[field])
        assert is_array == (index is not None), \
            f'{type_name}: {field!r} is {"an array: give an index" if is_array else "no array"}'
    assert current in PRIMITIVES, f'{type_name}: path ends at {current}, not a number/string'
    return current


def test_the_type_checker_rejects_what_the_apps_could_not_plot():
    """The resolver the layout tests rely on fails for bad paths (so it can catch a typo)."""
    assert leaf_type('std_msgs/msg/Float64MultiArray', [('data', 3)]) == 'double'
    assert leaf_type('sensor_msgs/msg/JointState', [('header', None), ('stamp', None),
                                                    ('sec', None)]) == 'int32'
    for steps in ([('date', 3)], [('data', None)], [('layout', None)],
                  [('layout', None), ('dim', 0), ('label', None), ('x', None)]):
        with pytest.raises(AssertionError):
            leaf_type('std_msgs/msg/Float64MultiArray', steps)


def internals_index(steps) -> int:
    """The row index of a controller/internals path (data[i]), checked against the row."""
    assert [f for f, _ in steps] == ['data'], f'internals path {steps}: only data[i] is a row field'
    index = steps[0][1]
    assert 0 <= index < len(internals.FIXED), \
        f'data[{index}] is beyond the fixed fields {internals.FIXED} (the rest depends on the ' \
        'variant and the number of objects)'
    return index


# --- Foxglove ---------------------------------------------------------------------------------
def foxglove_path(path: str) -> tuple[str, list]:
    """A Foxglove message path '/topic.field[i].sub' -> (topic, [(field, index), ...])."""
    m = re.fullmatch(r'(/[\w/]+)((?:\.\w+(?:\[\d+\])?)+)', path)
    assert m, f'message path {path!r} is not /topic.field[i]...'
    steps = [(f, None if i == '' else int(i))
             for f, i in re.findall(r'\.(\w+)(?:\[(\d+)\])?', m.group(2))]
    return m.group(1), steps


def foxglove_leaves(node) -> list[str]:
    if isinstance(node, str):
        return [node]
    assert set(node) >= {'first', 'second', 'direction'}, node
    assert node['direction'] in ('row', 'column')
    assert 0 < node.get('splitPercentage', 50) < 100
    return foxglove_leaves(node['first']) + foxglove_leaves(node['second'])


def arm_of(name):
    from arm_selforg.core.config import command_line
    from arm_selforg.graph.joints import joints_of
    files = [] if name == 'planar' else [os.path.join(REPO, 'config', f'{name}.yaml')]
    params = command_line(files).params
    return params, joints_of(params)


def package_foxglove():
    with open(FOXGLOVE, encoding='utf-8') as fh:
        return json.load(fh)


@pytest.fixture(scope='module', params=ARMS)
def foxglove(request):
    """(the layout, the arm's Joints, its reach L in m)."""
    from arm_selforg.graph.layouts import foxglove_layout
    params, arm = arm_of(request.param)
    layout = package_foxglove()
    if request.param != 'planar':
        layout = foxglove_layout(layout, arm.base, params.L)
        assert layout != package_foxglove()
    return layout, arm, params.L


def test_foxglove_layout_has_the_structure_foxglove_imports(foxglove):
    foxglove = foxglove[0]
    assert set(foxglove) >= {'configById', 'layout', 'globalVariables', 'userNodes',
                             'playbackConfig'}
    panels = foxglove_leaves(foxglove['layout'])
    assert len(panels) == len(set(panels))
    assert set(panels) == set(foxglove['configById'])     # every panel placed, none dangling
    for panel_id in panels:
        kind, sep, _ = panel_id.partition('!')
        assert sep and kind in ('3D', 'Plot', 'StateTransitions', 'Indicator'), panel_id


def foxglove_paths(foxglove) -> list[tuple[str, str, dict]]:
    """(panel id, message path, its entry) of every plotted path."""
    out = []
    for panel_id, cfg in foxglove['configById'].items():
        kind = panel_id.partition('!')[0]
        if kind in ('Plot', 'StateTransitions'):
            assert cfg['paths'], panel_id
            out += [(panel_id, p['value'], p) for p in cfg['paths']]
            for p in cfg['paths']:
                assert p['timestampMethod'] in ('receiveTime', 'headerStamp')
        elif kind == 'Indicator':
            out.append((panel_id, cfg['path'], cfg))
            for rule in cfg['rules']:
                assert rule['operator'] in ('=', '<', '<=', '>', '>=')
    return out


def test_foxglove_paths_are_fields_of_what_the_suite_publishes(foxglove):
    foxglove = foxglove[0]
    paths = foxglove_paths(foxglove)
    assert paths
    for panel_id, path, entry in paths:
        topic, steps = foxglove_path(path)
        assert topic in PUBLISHED, f'{panel_id}: {topic} is not published by the suite'
        leaf_type(PUBLISHED[topic], steps)
        if topic == INTERNALS:     # the label says which row field it is
            assert entry['label'] == internals.FIXED[internals_index(steps)], (panel_id, path)
        if 'headerStamp' == entry.get('timestampMethod'):
            assert 'header' in message_class(PUBLISHED[topic]).get_fields_and_field_types()
    for panel_id, cfg in foxglove['configById'].items():
        if panel_id.startswith('3D!'):
            for topic in cfg['topics']:
                assert topic in PUBLISHED, f'{panel_id}: {topic} is not published'


def test_foxglove_shows_the_arm_from_the_urdf_the_markers_f_u_the_phase_and_hand(foxglove):
    foxglove, arm, reach = foxglove
    views = {k: v for k, v in foxglove['configById'].items() if k.startswith('3D!')}
    assert len(views) == 1
    view = next(iter(views.values()))
    assert view['followTf'] == arm.base          # the frame the suite stamps in
    # the grid and the camera span about 4 reaches (the paper's 2 m arm: 8 m in 1 m cells)
    (grid,) = [la for la in view['layers'].values() if la['layerId'] == 'foxglove.Grid']
    cell = grid['size'] / grid['divisions']
    assert grid['frameId'] == arm.base and 4 * reach <= grid['size'] < 4 * reach + cell
    assert grid['label'] == f'Grid ({cell:g} m)' and view['cameraState']['distance'] == \
        grid['size']
    urdf = [layer for layer in view['layers'].values() if layer['layerId'] == 'foxglove.Urdf']
    assert len(urdf) == 1 and urdf[0]['visible']
    # robot_state_publisher publishes urdf/arm.urdf on robot_description (latched) and its
    # links on /tf from joint_states: the layer draws the arm where the joints are
    assert urdf[0]['sourceType'] == 'topic' and urdf[0]['topic'] == '/robot_description'
    assert view['topics'][T.absolute(T.TOPIC_TARGET_MARKERS)]['visible'] is True
    plotted = {(foxglove_path(path)[0], tuple(foxglove_path(path)[1]))
               for _, path, _ in foxglove_paths(foxglove)}
    for name in ('U', 'f'):
        assert (INTERNALS, (('data', internals.FIXED.index(name)),)) in plotted, name
    assert (T.absolute(T.TOPIC_PHASE), (('data', None),)) in plotted
    assert (T.absolute(T.TOPIC_RUNAWAY), (('data', None),)) in plotted
    hand = T.absolute(T.TOPIC_HAND)
    assert {(hand, (('point', None), (c, None))) for c in 'xyz'} <= plotted


# --- PlotJuggler ----------------------------------------------------------------------------
def plotjuggler_curve(name: str, joints=T.JOINT_NAMES) -> tuple[str, list]:
    """A PlotJuggler series name -> (topic, steps). Its ROS 2 parser names a field
    /topic/field[i]/sub; sensor_msgs/JointState is parsed specially, as
    /topic/<joint name>/position|velocity|effort (the step is then (that array, the joint),
    ``joints`` the arm's names)."""
    topic = max((t for t in PUBLISHED if name.startswith(t + '/')), key=len, default=None)
    assert topic, f'curve {name!r}: no published topic is a prefix'
    rest = name[len(topic) + 1:].split('/')
    if PUBLISHED[topic] == 'sensor_msgs/msg/JointState':
        assert len(rest) == 2 and rest[0] in joints, f'curve {name!r}: joint {rest[0]}?'
        assert rest[1] in ('position', 'velocity', 'effort'), name
        return topic, [(rest[1], list(joints).index(rest[0]))]
    steps = []
    for part in rest:
        m = re.fullmatch(r'(\w+)(?:\[(\d+)\])?', part)
        assert m, f'curve {name!r}: {part!r}'
        steps.append((m.group(1), None if m.group(2) is None else int(m.group(2))))
    return topic, steps


@pytest.fixture(scope='module', params=ARMS)
def plotjuggler(request):
    """(the layout's root element, the arm's joint names)."""
    from arm_selforg.graph.layouts import plotjuggler_layout
    _, arm = arm_of(request.param)
    if request.param == 'planar':
        return ET.parse(PLOTJUGGLER).getroot(), arm.names
    with open(PLOTJUGGLER, encoding='utf-8') as fh:
        return ET.fromstring(plotjuggler_layout(fh.read(), arm.names)), arm.names


def dock_areas(splitter) -> list:
    """The DockAreas of a DockSplitter, checked as PlotJuggler restores it (plot_docker.cpp):
    orientation '|' or '-', count children, count sizes."""
    assert splitter.get('orientation') in ('|', '-')
    children = list(splitter)
    assert int(splitter.get('count')) == len(children) >= 1
    sizes = [float(s) for s in splitter.get('sizes').split(';')]
    assert len(sizes) == len(children) and abs(sum(sizes) - 1) < 1e-6
    areas = []
    for child in children:
        if child.tag == 'DockSplitter':
            areas += dock_areas(child)
        else:
            assert child.tag == 'DockArea' and child.find('plot') is not None
            areas.append(child)
    return areas


def test_plotjuggler_layout_has_the_structure_plotjuggler_loads(plotjuggler):
    plotjuggler, _ = plotjuggler
    assert plotjuggler.tag == 'root'
    tabbed = plotjuggler.findall('tabbed_widget')
    assert [t.get('parent') for t in tabbed] == ['main_window']
    tabs = tabbed[0].findall('Tab')
    assert tabs
    for tab in tabs:
        containers = tab.findall('Container')
        assert int(tab.get('containers')) == len(containers) >= 1
        for container in containers:
            for area in dock_areas(container.find('DockSplitter')):
                plot = area.find('plot')
                assert plot.get('mode') == 'TimeSeries'
                assert plot.get('style') in ('Lines', 'LinesAndDots', 'Dots', 'Sticks', 'Steps',
                                             'StepsInv')
                assert plot.findall('curve'), area.get('name')
    streamer = plotjuggler.find('previouslyLoaded_Streamer').get('name')
    assert plotjuggler.find(f"Plugins/plugin[@ID='{streamer}']") is not None


def plotjuggler_curves(plotjuggler) -> list[tuple[str, str]]:
    return [(area.get('name'), c.get('name')) for area in plotjuggler.iter('DockArea')
            for c in area.find('plot').findall('curve')]


def test_plotjuggler_curves_are_fields_of_what_the_suite_publishes(plotjuggler):
    plotjuggler, joints = plotjuggler
    used = set()
    for area, name in plotjuggler_curves(plotjuggler):
        topic, steps = plotjuggler_curve(name, joints)
        leaf_type(PUBLISHED[topic], steps)
        if topic == INTERNALS:     # the area's title names the row field
            assert internals.FIXED[internals_index(steps)] in area, (area, name)
        used.add(topic)
    selected = plotjuggler.find("Plugins/plugin/selected_topics").get('value').split(';')
    assert set(selected) == used     # the streamer subscribes to exactly what is plotted


def test_plotjuggler_shows_f_u_the_phase_and_the_arm(plotjuggler):
    plotjuggler, joints = plotjuggler
    curves = set()
    for _, name in plotjuggler_curves(plotjuggler):
        topic, steps = plotjuggler_curve(name, joints)
        curves.add((topic, tuple(steps)))
    for name in ('U', 'f'):
        assert (INTERNALS, (('data', internals.FIXED.index(name)),)) in curves, name
    # the phase as a number: the followed object, -1 while exploring
    assert (T.absolute(T.TOPIC_TARGET), (('data', None),)) in curves
    js = T.absolute(T.TOPIC_JOINT_STATES)
    assert {(js, (('position', i),)) for i in range(len(joints))} <= curves    # every joint
    hand = T.absolute(T.TOPIC_HAND)
    assert {(hand, (('point', None), (c, None))) for c in 'xyz'} <= curves


# --- against a running suite ----------------------------------------------------------------
@pytest.mark.ros
def test_a_running_suite_advertises_every_layout_topic_with_its_type(ros_env, tmp_path):
    """targets, controller and metrics (ED, real time) advertise each topic the layouts read
    with the type MESSAGE_TYPES gives (robot_state_publisher's are not started here)."""
    foxglove, plotjuggler = package_foxglove(), ET.parse(PLOTJUGGLER).getroot()
    wanted = {foxglove_path(p)[0] for _, p, _ in foxglove_paths(foxglove)}
    wanted |= {plotjuggler_curve(n)[0] for _, n in plotjuggler_curves(plotjuggler)}
    wanted |= {t for k, v in foxglove['configById'].items() if k.startswith('3D!')
               for t in v['topics']}
    wanted -= set(ROBOT_STATE_PUBLISHER)
    probe = Probe(ros_env, 'viewer_probe')
    procs = [start_node(name, ros_env, tmp_path) for name in ('targets', 'controller', 'metrics')]
    try:
        def advertised():
            graph = dict(probe.node.get_topic_names_and_types())
            return all(t in graph for t in wanted) and graph
        graph = wait_for(advertised, timeout=90)
        assert graph, ([log_text(p)[-800:] for p in procs], probe.node.get_topic_names_and_types())
    finally:
        codes = stop(*procs)
        probe.close()
    assert codes == [0, 0, 0], [log_text(p)[-1500:] for p in procs]
    for topic in wanted:
        assert graph[topic] == [PUBLISHED[topic]], topic


def test_the_layouts_command_writes_both_for_a_robot_and_refuses_a_bad_file(tmp_path, capsys):
    from arm_selforg.cli import main
    out = tmp_path / 'ur5'
    assert main(['layouts', '--config', os.path.join(REPO, 'config', 'ur5.yaml'),
                 '--out', str(out)]) == 0
    fox = json.loads((out / 'arm_selforg.json').read_text())
    assert fox['configById']['3D!arm']['followTf'] == 'world'       # ur5.urdf's root
    curves = [c.get('name') for c in ET.parse(out / 'arm_selforg.xml').getroot().iter('curve')]
    assert '/joint_states/wrist_3_joint/position' in curves
    assert '/joint_states/shoulder_joint/position' not in curves
    bad = tmp_path / 'bad.yaml'
    with open(os.path.join(REPO, 'config', 'ur5.yaml'), encoding='utf-8') as fh:
        bad.write_text(fh.read().replace('robot_description: ur5', 'robot_description: ur6'))
    assert main(['layouts', '--config', str(bad), '--out', str(tmp_path / 'x')]) == 2
    assert 'robot_description' in capsys.readouterr().err
