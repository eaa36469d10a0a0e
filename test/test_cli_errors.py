"""Every error is one line and exit status 2; every executable answers --help without starting
anything (issue 11, item 4 in part)."""
import os
import re
import subprocess
import sys

import pytest

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def cli(*args):
    return subprocess.run([sys.executable, '-m', 'arm_selforg', *args], capture_output=True,
                          text=True, timeout=120)


@pytest.mark.parametrize('args, words', [
    (['simulate', '--bogus'], ['unrecognized arguments: --bogus']),
    (['simulate', '--steps', 'nan'], ['--steps', 'nan']),
    (['simulate', '--dt', 'nan'], ['--dt', 'not a finite number']),
    (['play', 'x', '--rate', 'inf'], ['--rate', 'not a finite number']),
    (['up', '--duration', 'inf'], ['--duration', 'not a finite number']),
    (['animate', '--speed', 'nan'], ['--speed', 'not a finite number']),
    (['simulate', '--steps', '10', '--runs', '1000000000'], ['--runs 1000000000', 'GiB']),
    (['simulate', '--set', 'U_m=[1,'], ['not valid YAML']),
    (['simulate', '--set', 'sigma_v=-0.1'], ["'sigma_v'", 'out of range', '[0.0, 1000.0]']),
    (['simulate', '--set', 'sigma_x=-1.0'], ["'sigma_x'", 'out of range']),
    (['experiments', '--dt', '-0.01'], ['--dt -0.01', 'allowed [1e-06, 1.0] s']),
    (['experiments', '--integrator', 'leapfrog'], ['--integrator', 'leapfrog']),
])
def test_errors_are_one_line_and_exit_2(args, words):
    res = cli(*args)
    assert res.returncode == 2, (args, res.stderr)
    assert res.stderr.strip().count('\n') == 0 and 'Traceback' not in res.stderr, res.stderr
    for w in words:
        assert w in res.stderr, (args, res.stderr)


def entry_points():
    with open(os.path.join(REPO, 'setup.py'), encoding='utf-8') as fh:
        return re.findall(r"'(\w+) = arm_selforg\.nodes\.(\w+):main'", fh.read())


@pytest.mark.parametrize('name, module', entry_points())
def test_every_node_answers_help_and_starts_nothing(name, module, tmp_path):
    res = subprocess.run([sys.executable, '-m', f'arm_selforg.nodes.{module}', '--help'],
                         capture_output=True, text=True, timeout=120, cwd=tmp_path)
    assert res.returncode == 0, res.stderr
    assert res.stdout.startswith(f'usage: {name}') and 'ros2 param describe' in res.stdout
    assert os.listdir(tmp_path) == []            # e.g. the recorder made no bag
