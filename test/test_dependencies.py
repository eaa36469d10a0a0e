"""The dependency lists agree with the code: package.xml parses (catkin_pkg, the parser of
rosdep and colcon), every import of the package is declared where it has to be (package.xml
when rosdep has a key, requirements*.txt for pip), and nothing is declared that nothing uses.
Whether the keys resolve is scripts/check_rosdep.py's job (it needs ros/rosdistro)."""
import ast
import os
import re
import sys

import pytest
from catkin_pkg.package import parse_package

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))

ROS = {'rclpy', 'builtin_interfaces', 'rcl_interfaces', 'std_msgs', 'sensor_msgs',
       'geometry_msgs', 'rosgraph_msgs', 'visualization_msgs', 'launch', 'launch_ros',
       'ament_index_python'}
"""Imports that are ROS packages: the rosdep key is the package name."""

PYTHON = {
    # import: (pip requirement, rosdep key or None when rosdep has none)
    'numpy': ('numpy', 'python3-numpy'),
    'numba': ('numba', 'python3-numba'),
    'yaml': ('pyyaml', 'python3-yaml'),
    'tqdm': ('tqdm', 'python3-tqdm'),
    'matplotlib': ('matplotlib', 'python3-matplotlib'),
    'imageio': ('imageio', 'python3-imageio'),
    'imageio_ffmpeg': ('imageio-ffmpeg', None),
    'mcap': ('mcap', None),
    'distributed': ('dask', None),
    'mujoco': ('mujoco', None),
    'llvmlite': ('numba', 'python3-numba'),      # numba's own compiler, comes with it
}
TEST_PYTHON = {
    'pytest': ('pytest', 'python3-pytest'),
    'psutil': ('psutil', 'python3-psutil'),
    'rosbags': ('rosbags', 'python3-rosbags-pip'),
    'catkin_pkg': ('catkin-pkg', 'python3-catkin-pkg'),
    'flake8': ('flake8', 'python3-flake8'),
}
INDIRECT = {'zstandard', 'lz4'}
"""pip requirements that nothing imports: mcap loads them for chunk compression."""
RUNTIME_ONLY = {'robot_state_publisher', 'controller_manager', 'hardware_interface',
                'joint_state_broadcaster', 'forward_command_controller',
                'python3-pytest-timeout', 'python3-flake8'}
"""Keys no import names: nodes and plugins the launch files start (robot_state_publisher;
ros2_control.launch.py's controller manager, mock hardware and controllers), a pytest plugin,
a linter run as ``python -m flake8`` (test/test_flake8.py)."""


def third_party_imports(*folders) -> dict[str, set]:
    """Top-level module -> files that import it, for the .py files below ``folders``."""
    std = set(sys.stdlib_module_names)
    local = {'arm_selforg', 'common', 'nodes_helpers', 'bag_helpers', 'variant_helpers',
             'conftest'}
    out: dict[str, set] = {}
    for folder in folders:
        for root, _dirs, files in os.walk(os.path.join(REPO, folder)):
            for name in files:
                if not name.endswith('.py'):
                    continue
                path = os.path.join(root, name)
                with open(path, encoding='utf-8') as fh:
                    tree = ast.parse(fh.read(), path)
                for node in ast.walk(tree):
                    mods = [a.name for a in node.names] if isinstance(node, ast.Import) else \
                        [node.module] if isinstance(node, ast.ImportFrom) and node.level == 0 \
                        and node.module else []
                    for m in mods:
                        top = m.split('.')[0]
                        if top not in std and top not in local:
                            out.setdefault(top, set()).add(os.path.relpath(path, REPO))
    return out


def requirement_names(path: str) -> set[str]:
    """The package names a pip requirements file lists, those of the files it includes
    (``-r FILE``) too."""
    names = set()
    with open(os.path.join(REPO, path), encoding='utf-8') as fh:
        for line in fh:
            line = line.split('#')[0].strip()
            if line.startswith('-r'):
                names |= requirement_names(line[2:].strip())
            elif line:
                names.add(re.split(r'[\[<>=!~;\s]', line)[0].lower().replace('_', '-'))
    return names


@pytest.fixture(scope='module')
def manifest():
    return parse_package(os.path.join(REPO, 'package.xml'))


def test_package_xml_parses_as_colcon_and_rosdep_read_it(manifest):
    assert manifest.name == 'arm_selforg' and manifest.package_format == 3
    assert [e.content for e in manifest.exports if e.tagname == 'build_type'] == \
        ['ament_python']
    manifest.validate()          # raises InvalidPackage on a malformed manifest


def test_every_import_is_declared_where_it_must_be(manifest):
    runtime = {d.name for d in manifest.exec_depends}
    tests = {d.name for d in manifest.test_depends}
    venv, ros_pip = requirement_names('requirements.txt'), requirement_names(
        'requirements-python.txt')
    used = third_party_imports('arm_selforg', 'launch')
    for module, files in sorted(used.items()):
        assert module in ROS or module in PYTHON, \
            f'{module} (imported by {sorted(files)}) is in no dependency list: add it to ' \
            'package.xml (if rosdep has a key) or requirements-python.txt, and to this test'
        if module in ROS:
            assert module in runtime, f'package.xml lacks <exec_depend>{module}'
            continue
        pip, key = PYTHON[module]
        if key:
            assert key in runtime, f'package.xml lacks <exec_depend>{key} ({module})'
            assert pip in venv, f'requirements.txt lacks {pip} ({module})'
        else:
            assert pip in ros_pip, f'requirements-python.txt lacks {pip} ({module})'
    for module, files in sorted(third_party_imports('test', 'benchmarks', 'scripts').items()):
        if module in ROS or module in PYTHON:
            continue
        assert module in TEST_PYTHON, f'{module} (imported by {sorted(files)}) is undeclared'
        pip, key = TEST_PYTHON[module]
        assert key in tests and pip in venv, (module, key, pip)


def test_nothing_is_declared_that_nothing_uses(manifest):
    used = set(third_party_imports('arm_selforg', 'launch'))
    used_tests = set(third_party_imports('test', 'benchmarks', 'scripts'))
    keys = {m for m in used if m in ROS} | {PYTHON[m][1] for m in used if m in PYTHON}
    test_keys = {TEST_PYTHON[m][1] for m in used_tests if m in TEST_PYTHON}
    for d in manifest.exec_depends + manifest.test_depends:
        assert d.name in keys | test_keys | RUNTIME_ONLY, f'package.xml: {d.name} is unused'
    pips = {PYTHON[m][0] for m in used if m in PYTHON}
    for name in requirement_names('requirements-python.txt'):
        assert name in pips | INDIRECT, f'requirements-python.txt: {name} is unused'
        key = next((k for m, (p, k) in PYTHON.items() if p == name), None)
        assert key is None, f'{name} has the rosdep key {key}: package.xml, not pip'


def test_the_test_extra_is_requirements_txts_test_tools():
    """setup.py's ``test`` extra (pip install -e .[test]) lists the test tools of
    requirements.txt, no more, no less; tests_require (deprecated) is gone."""
    with open(os.path.join(REPO, 'setup.py'), encoding='utf-8') as fh:
        tree = ast.parse(fh.read())
    extra = next(ast.literal_eval(n.value) for n in ast.walk(tree) if isinstance(n, ast.Assign)
                 and getattr(n.targets[0], 'id', '') == 'TEST_REQUIRES')
    names = {re.split(r'[\[<>=!~;\s]', r)[0].lower() for r in extra}
    tools = {pip for pip, _key in TEST_PYTHON.values()} | {  # plugins and tools, not imports
        'pytest-timeout', 'pytest-xdist', 'colcon-common-extensions'}
    assert names == tools and names <= requirement_names('requirements.txt')
    assert not any(isinstance(n, ast.keyword) and n.arg == 'tests_require'
                   for n in ast.walk(tree))
