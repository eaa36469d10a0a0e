"""`arm_selforg animate`: GIF/MP4 from a simulated run and from a recorded bag."""
import math
import os

import imageio.v2 as imageio
import numpy as np
import pytest

from arm_selforg.cli import main
from arm_selforg.core.arms.planar import arm_points
from arm_selforg.core.stability import limit_of

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
ED_YAML = os.path.join(ROOT, 'config', 'ed.yaml')


def frames_of(path):
    reader = imageio.get_reader(path)
    try:
        return [np.asarray(f) for f in reader]
    finally:
        reader.close()


def test_gif_from_config_moves_and_has_a_frame_png(tmp_path, capsys):
    out, png = str(tmp_path / 'ed.gif'), str(tmp_path / 'frame.png')
    assert main(['animate', '--config', ED_YAML, '--out', out, '--start', '70',
                 '--duration', '10', '--speed', '5', '--fps', '10', '--frame', png]) == 0
    assert 'wrote' in capsys.readouterr().out
    frames = frames_of(out)
    assert len(frames) == 20
    # the arm moves, so the frames differ; the picture is not blank
    assert np.abs(frames[0].astype(int) - frames[-1].astype(int)).sum() > 0
    img = imageio.imread(png)
    assert img.shape[0] >= 300 and img.shape[1] >= 600 and img[..., :3].std() > 20


def test_mp4_from_config(tmp_path):
    pytest.importorskip('imageio_ffmpeg')
    out = str(tmp_path / 'n8.mp4')
    assert main(['animate', '--config', ED_YAML, '--set', 'n_targets=8', '--set', 'v_max=0.5',
                 '--out', out, '--duration', '6', '--speed', '3', '--fps', '10']) == 0
    assert len(frames_of(out)) == 20


def test_user_errors(tmp_path, capsys):
    assert main(['animate', '--out', str(tmp_path / 'x.gif')]) == 2
    assert main(['animate', '--config', ED_YAML, '--out', str(tmp_path / 'x.avi')]) == 2
    assert main(['animate', str(tmp_path / 'nobag'), '--out', str(tmp_path / 'x.gif')]) == 2
    err = capsys.readouterr().err
    assert 'exactly one' in err and '.gif or .mp4' in err and 'nobag' in err
    gif = str(tmp_path / 'x.gif')
    for extra, words in ((['--dpi', '0'], '--dpi 0: allowed 10..600'),
                         (['--frame', str(tmp_path / 'f.txt')], 'must end in .png'),
                         (['--frame', str(tmp_path / 'no' / 'f.png')], 'does not exist'),
                         (['--duration', '1e9'], 'allowed <= 10000 s')):
        assert main(['animate', '--config', ED_YAML, '--out', gif, *extra]) == 2, extra
        assert words in capsys.readouterr().err, extra


def write_bag(path, seconds=8.0, custom_data=None, reverse_joints=False):
    """A bag as the nodes record it, from an engine run (joint_states, targets, internals);
    ``custom_data`` for its metadata, ``reverse_joints``: joint_states name the elbow first."""
    from rosbags.typesys import Stores, get_typestore

    from arm_selforg.bag.writer import BagWriter
    from arm_selforg.core.config import preset
    from arm_selforg.core.engine import run
    from arm_selforg.graph import internals
    from arm_selforg.graph.topics import (TOPIC_INTERNALS, TOPIC_JOINT_STATES, TOPIC_TARGETS,
                                          joint_positions_from_angles)
    ts = get_typestore(Stores.ROS2_HUMBLE)
    T = ts.types
    params = preset('ED')
    every = 5
    steps = int(seconds / params.dt)
    res = run(params, steps, trace_every=every, trace_rows=steps // every)
    tr, col = res.trace, res.columns
    label = ','.join(internals.labels(('f0',), 3))
    Time = T['builtin_interfaces/msg/Time']
    Header = T['std_msgs/msg/Header']
    Point = T['geometry_msgs/msg/Point']
    Quat = T['geometry_msgs/msg/Quaternion']
    Pose = T['geometry_msgs/msg/Pose']
    Layout = T['std_msgs/msg/MultiArrayLayout']
    Dim = T['std_msgs/msg/MultiArrayDimension']
    with BagWriter(path, custom_data=custom_data) as bag:
        bag.add_topic(TOPIC_JOINT_STATES, 'sensor_msgs/msg/JointState')
        bag.add_topic(TOPIC_TARGETS, 'geometry_msgs/msg/PoseArray')
        bag.add_topic(TOPIC_INTERNALS, 'std_msgs/msg/Float64MultiArray')
        for row in tr:
            t = row[col['t']]
            ns = int(round((1000.0 + t) * 1e9))
            stamp = Time(sec=ns // 10**9, nanosec=ns % 10**9)
            hdr = Header(stamp=stamp, frame_id='base_link')
            q = joint_positions_from_angles(row[col['alpha']], row[col['beta']])
            names = ['shoulder_joint', 'elbow_joint']
            if reverse_joints:
                q, names = q[::-1], names[::-1]
            js = T['sensor_msgs/msg/JointState'](
                header=hdr, name=names,
                position=np.array(q), velocity=np.zeros(2), effort=np.zeros(0))
            bag.write(TOPIC_JOINT_STATES, ts.serialize_cdr(js, 'sensor_msgs/msg/JointState'), ns)
            poses = [Pose(position=Point(x=row[col[f'x_{i}']], y=row[col[f'y_{i}']], z=0.0),
                          orientation=Quat(x=0.0, y=0.0, z=0.0, w=1.0)) for i in range(3)]
            pa = T['geometry_msgs/msg/PoseArray'](header=hdr, poses=poses)
            bag.write(TOPIC_TARGETS, ts.serialize_cdr(pa, 'geometry_msgs/msg/PoseArray'), ns)
            # the row's t is the controller's stamp, as in the node (arm_outputs)
            data = internals.encode(ns * 1e-9, round(t / params.dt), row[col['U']], row[col['f']],
                                    row[col['v_arm']], params.E_t, params.v_tar_max,
                                    row[col['nearest']], (row[col['f0']],),
                                    [row[col[f'R_{i}']] for i in range(3)],
                                    f_limit=limit_of(params), hand=(0.0, 0.0, 0.0))
            arr = T['std_msgs/msg/Float64MultiArray'](
                layout=Layout(dim=[Dim(label=label, size=len(data), stride=len(data))],
                              data_offset=0),
                data=np.array(data))
            bag.write(TOPIC_INTERNALS, ts.serialize_cdr(arr, 'std_msgs/msg/Float64MultiArray'),
                      ns)
    return tr


def test_gif_from_a_bag(tmp_path):
    pytest.importorskip('rosbags')
    bag = str(tmp_path / 'run')
    write_bag(bag)
    out, png = str(tmp_path / 'bag.gif'), str(tmp_path / 'bag.png')
    assert main(['animate', bag, '--out', out, '--duration', '6', '--speed', '2', '--fps', '10',
                 '--frame', png]) == 0
    frames = frames_of(out)
    assert len(frames) == 30
    assert np.abs(frames[0].astype(int) - frames[-1].astype(int)).sum() > 0
    assert imageio.imread(png)[..., :3].std() > 20
    assert math.isfinite(frames[0].mean())


def test_a_bag_is_drawn_with_its_own_arm_and_joint_order(tmp_path):
    """The stored parameters give the arm's lengths (not config/model.yaml's) and joints are
    read by name, whatever their order in the message."""
    import argparse
    pytest.importorskip('rosbags')
    from arm_selforg.commands.animate import movie_from_bag
    bag = str(tmp_path / 'run')
    stored = '/**:\n  ros__parameters:\n    variant: ED\n    l1: 1.5\n    l2: 0.5\n'
    tr = write_bag(bag, seconds=2.0, custom_data={'arm_selforg.params': stored},
                   reverse_joints=True)
    args = argparse.Namespace(bag=bag, start=0.0, duration=1.0, speed=1.0, fps=10)
    movie = movie_from_bag(args)
    base, elbow, hand = movie.points[0]
    assert np.linalg.norm(elbow - base) == pytest.approx(1.5)
    assert np.linalg.norm(hand - elbow) == pytest.approx(0.5)
    ex, ey, hx, hy = arm_points(tr[:1, 1], tr[:1, 2], 1.5, 0.5)       # the trace's alpha, beta
    assert (elbow[0], elbow[1], hand[0], hand[1]) == pytest.approx((ex[0], ey[0], hx[0], hy[0]))
    assert movie.planar and movie.E_t == pytest.approx(0.05 * 17.0)
