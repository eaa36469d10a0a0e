"""colcon builds the package like a ROS workspace does: every console script in
lib/arm_selforg/ (where `ros2 run arm_selforg <exe>` looks), package.xml, config (with the viewer
layouts), launch and urdf in share/arm_selforg, and the ament index marker."""
import os
import re
import shutil
import subprocess
import sys

import pytest

from nodes_helpers import REPO, copy_sources

NODES = ('targets', 'controller', 'metrics', 'mock_arm_driver')


@pytest.mark.slow
def test_colcon_build_installs_every_executable_and_share_file(tmp_path, ros_env):
    colcon = shutil.which('colcon') or os.path.join(os.path.dirname(sys.executable), 'colcon')
    src = tmp_path / 'src' / 'arm_selforg'
    copy_sources(str(src))
    res = subprocess.run([colcon, '--log-base', str(tmp_path / 'log'), 'build',
                          '--base-paths', str(tmp_path / 'src'),
                          '--build-base', str(tmp_path / 'build'),
                          '--install-base', str(tmp_path / 'install'),
                          '--event-handlers', 'console_direct-'],
                         cwd=tmp_path, capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stdout[-3000:] + res.stderr[-3000:]
    prefix = tmp_path / 'install' / 'arm_selforg'
    lib = prefix / 'lib' / 'arm_selforg'
    with open(os.path.join(REPO, 'setup.py'), encoding='utf-8') as fh:
        scripts = re.findall(r"'(\w+) = arm_selforg[\w.]*:\w+'", fh.read())
    assert set(NODES) <= set(scripts)
    for name in scripts:
        assert os.access(lib / name, os.X_OK), f'{name} not in {lib}'
    share = prefix / 'share' / 'arm_selforg'
    assert (share / 'package.xml').is_file()
    for name in ('ed.yaml', 'tp.yaml', 'at.yaml', 'external.yaml'):
        assert (share / 'config' / name).is_file()
    # the viewer layouts (test_viewers.py checks their contents)
    assert (share / 'config' / 'foxglove' / 'arm_selforg.json').is_file()
    assert (share / 'config' / 'plotjuggler' / 'arm_selforg.xml').is_file()
    assert (share / 'launch' / 'arm_selforg.launch.py').is_file()
    assert (share / 'urdf' / 'arm.urdf').is_file()
    assert (prefix / 'share' / 'ament_index' / 'resource_index' / 'packages' /
            'arm_selforg').is_file()
    # an installed executable runs: a bad parameter is its one-line error, status 2
    run = subprocess.run([str(lib / 'controller'), '--ros-args', '-p', 'variant:=XX'],
                         env=ros_env, capture_output=True, text=True, timeout=120)
    assert run.returncode == 2 and "'variant'" in run.stderr, run.stderr[-2000:]
