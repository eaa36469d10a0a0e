"""Issue 23 (trust every number and input, round 2), the parts without ROS: degenerate values
inside the declared ranges, outputs that cannot be written, a parameter set twice in a file,
and the small things of the metrics summary and the node help."""
import os
import subprocess
import sys

import pytest

from arm_selforg.core.config import read_parameter_file
from arm_selforg.core.params import ParameterError

from variant_helpers import OVERFLOW_VARIANT

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def cli(*args, cwd=None, timeout=300):
    return subprocess.run([sys.executable, '-m', 'arm_selforg', *args], capture_output=True,
                          text=True, cwd=cwd, timeout=timeout)


# --- item 3: one parameter set twice in a file --------------------------------------------
def test_a_parameter_file_setting_one_name_twice_is_refused_with_both_lines(tmp_path):
    path = tmp_path / 'twice.yaml'
    path.write_text('/**:\n  ros__parameters:\n    U_m: 17.0\n    dt: 0.01\n    U_m: 20.0\n')
    with pytest.raises(ParameterError, match=r"'U_m' is set twice \(lines 3 and 5\)"):
        read_parameter_file(str(path))
    r = cli('simulate', '--config', str(path), '--steps', '10')
    assert r.returncode == 2
    assert r.stderr.strip().count('\n') == 0 and 'lines 3 and 5' in r.stderr
    # two node blocks may set one name (the '/**' block first): that is merging, not a repeat
    path.write_text('/**:\n  ros__parameters:\n    U_m: 17.0\ncontroller:\n'
                    '  ros__parameters:\n    U_m: 20.0\n')
    assert read_parameter_file(str(path))['U_m'] == 20.0


# --- item 1: degenerate values inside the declared ranges ---------------------------------
@pytest.mark.parametrize('variant', ['ED', 'TP', 'AT', 'DT'])
def test_every_float_parameter_at_either_end_of_its_range_gives_finite_numbers(variant):
    """The smallest and the largest allowed value of each floating-point parameter, one at a
    time over the preset, is refused by a rule or runs 1000 steps with finite numbers (with
    (0, 1e4] for U_m the smallest was 5e-324, and every step was NaN)."""
    import math

    from arm_selforg.core.config import preset
    from arm_selforg.core.engine import run
    base = preset(variant)
    ran, broken = 0, []
    for name, spec in base.specs().items():
        if spec.kind != 'float':
            continue
        low = math.nextafter(spec.lo, math.inf) if spec.lo_open else spec.lo
        for value in (low, spec.hi):
            try:
                params = base.replace(**{name: float(value)})
            except ParameterError:
                continue            # a cross-parameter rule (e.g. tau_T >= dt / 2)
            ran += 1
            if run(params, 1000, episode_capacity=0).nonfinite:
                broken.append((name, value))
    assert ran > 30 and broken == []


@pytest.mark.parametrize('item, words', [
    ('U_m=5e-324', "'U_m' = 5e-324 is out of range: allowed [1e-06, 10000.0] J"),
    ('s_R=5e-324', "'s_R' = 5e-324 is out of range: allowed [0.0001, 100.0] m"),
    ('sigma_v=1e-310', "'sigma_v' = 1e-310 is subnormal"),
    ('kappa_R=0.001', "'kappa_R' = 0.001 is out of range: allowed [0.01, 100.0]"),
])
def test_degenerate_values_are_one_line_naming_parameter_and_range(item, words):
    r = cli('simulate', '--set', item, '--steps', '10')
    assert r.returncode == 2 and words in r.stderr and r.stderr.count('\n') == 1, r.stderr


def test_a_relaxation_faster_than_the_step_is_refused():
    """TP's U_T relaxes with tau_T (Eq. (7)); at tau_T < dt / 2 Euler's U_T grows without
    bound: refused naming tau_T and dt / 2 (it used to run into inf)."""
    r = cli('simulate', '--variant', 'TP', '--set', 'tau_T=0.001', '--steps', '10')
    assert r.returncode == 2 and "'tau_T' = 0.001 is below dt / 2 = 0.005" in r.stderr


def test_the_range_and_its_reason_are_written_in_the_spec_row():
    from arm_selforg.core.config import preset
    specs = preset('TP').specs()
    for name in ('U_m', 's_R', 's_v', 'dt', 'kappa_R', 'tau_f', 'tau_T', 'l1', 'kappa_v'):
        assert specs[name].lo > 0 and not specs[name].lo_open and specs[name].why, name


def test_a_run_whose_numbers_go_non_finite_says_so_and_fails(tmp_path):
    (tmp_path / 'ov_variant.py').write_text(OVERFLOW_VARIANT)
    (tmp_path / 'ov_variant.yaml').write_text(
        '/**:\n  ros__parameters:\n    variant: ov_variant\n    kappa_v: 2.8\n    s_v: 1.0\n'
        '    rate: 100.0\n')
    env = dict(os.environ, PYTHONPATH=f'{tmp_path}{os.pathsep}{REPO}')
    r = subprocess.run([sys.executable, '-m', 'arm_selforg', 'simulate', '--variant',
                        'ov_variant', '--steps', '2000', '--runs', '2', '--json',
                        str(tmp_path / 'ov.json')], capture_output=True, text=True, env=env,
                       timeout=600)
    assert r.returncode == 1, r.stderr
    assert 'NON-FINITE' in r.stdout and 'non-finite runs: 2 of 2' in r.stdout
    assert 'nan' not in r.stdout.lower()
    import json
    out = json.loads((tmp_path / 'ov.json').read_text())
    assert out['nonfinite_runs'] == 2 and out['p_close']['per_run'] == [None, None]


def test_no_result_is_printed_as_nan():
    """10 steps hold no episode: P_new is undefined, printed so (it was 'nan')."""
    r = cli('simulate', '--steps', '10')
    assert r.returncode == 0 and 'P_new undefined' in r.stdout
    assert 'nan' not in r.stdout.lower()


def test_a_stalled_arm_steps_again_once_the_parameters_are_sane():
    """A step that gives non-finite numbers keeps the state; with sane parameters the same
    arm steps on from there. Stepper.trial (the controller's test of a live change) sees
    such a change coming and leaves the arm alone."""
    import numpy as np

    from arm_selforg.core.config import preset
    from arm_selforg.core.params import Params
    from arm_selforg.core.stepper import Stepper
    sane = preset('ED')
    arm = Stepper(sane)
    tx, ty, zero = np.array([0.5, -0.5, 1.0]), np.array([0.5, 0.3, -1.0]), np.zeros(3)
    for _ in range(100):
        arm.advance(tx, ty, zero, zero)
    stall = Params({**sane.public(), 's_R': 5e-324}, sane.variant_module, sane.given,
                   sane.arm_module)
    before = arm.arm.copy()
    assert arm.trial(stall, 10, tx, ty, zero, zero) == 0 and (arm.arm == before).all()
    assert arm.trial(sane, 1000, tx, ty, zero, zero) is None and arm.step == 100
    arm.set_params(stall)
    assert all(arm.advance(tx, ty, zero, zero) is None for _ in range(5))
    assert (arm.arm == before).all() and arm.step == 100
    arm.set_params(sane)
    assert all(arm.advance(tx, ty, zero, zero) is not None for _ in range(5))
    assert arm.step == 105 and not (arm.arm == before).all()


# --- item 2: outputs that cannot be written -----------------------------------------------
UNWRITABLE = '/sys/arm_selforg_test'      # /sys takes no new files, even from root


@pytest.mark.parametrize('args, words', [
    (['simulate', '--steps', '2000000', '--json', UNWRITABLE + '.json'], '--json'),
    (['animate', '--simulate', '--duration', '2', '--out', UNWRITABLE + '.gif'], '--out'),
    (['experiments', '--quick', '--only', 'table', '--out', UNWRITABLE], '--out'),
    (['up', '--duration', '1', '--record', UNWRITABLE], '--record'),
    (['up', '--duration', '1', '--no-record', '--json', UNWRITABLE + '.json'], '--json'),
])
def test_an_output_that_cannot_be_written_is_one_line_before_any_work(args, words):
    import time
    t0 = time.monotonic()
    r = cli(*args)
    assert r.returncode == 2, (r.stdout[-500:], r.stderr[-2000:])
    assert r.stderr.count('\n') == 1 and 'cannot be written' in r.stderr and words in r.stderr
    assert 'Traceback' not in r.stderr and r.stdout == ''      # no run, no analyze hint
    assert time.monotonic() - t0 < 60


# --- item 7: small things -----------------------------------------------------------------
def _rows(steps, t0=0.0):
    from arm_selforg.graph.internals import encode
    return [encode(t0 + 0.01 * k, k, 1.0, -1.0, 0.0, 0.85, 0.1, 0, (0.0,), (0.5, 1.0, 1.5),
                   f_limit=-200.0, hand=(0.0, 0.0, 0.0)) for k in steps]


def test_repeated_rows_are_not_a_controller_restart():
    """An old row published again and again (``ros2 topic pub`` of one message, a re-sent
    sample) is out of order: its repeat confirmed the step back as a restarted controller."""
    from arm_selforg.graph.internals import labels
    from arm_selforg.graph.monitor import FollowingMonitor
    label = ','.join(labels(('f0',), 3))
    rows = _rows(range(200))
    mon = FollowingMonitor()
    for data in rows + rows[50:51] * 3 + _rows(range(200, 300)) + rows[120:121] * 2:
        mon.update(data, label)
    mon.finish()
    s = mon.summary()
    # 3 + 1 out of order; the last row 120 is still held (the next row decides)
    assert s['segments'] == 1 and s['steps'] == 300 and s['out_of_order'] == 4
    # a real restart (step 0, then 1, 2, ...) still starts a segment
    for data in _rows(range(5)):
        mon.update(data, label)
    assert mon.summary()['segments'] == 2


def test_the_summary_names_the_clock_of_the_stamps():
    from arm_selforg.graph.internals import labels
    from arm_selforg.graph.monitor import format_summary, monitor_rows
    label = ','.join(labels(('f0',), 3))
    wall = monitor_rows([(r, label) for r in _rows(range(100), t0=1.8e9)])
    sim = monitor_rows([(r, label) for r in _rows(range(100))])
    assert '(wall time 1.00 s)' in format_summary(wall)
    assert '(sim time 1.00 s)' in format_summary(sim)


@pytest.mark.parametrize('node', ['controller', 'metrics', 'targets'])
def test_node_help_is_plain_text(node):
    r = subprocess.run([sys.executable, '-m', f'arm_selforg.nodes.{node}', '--help'],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 0 and f'usage: {node}' in r.stdout
    assert '``' not in r.stdout and ':class:' not in r.stdout and ':mod:' not in r.stdout


PYBIND_LIKE = '''
import os, signal, sys
sys.argv[0] = 'controller'          # as the console script
import arm_selforg.nodes            # the node program's early signal handling
try:                                # an extension's init that turns errors into ImportError,
    os.kill(os.getpid(), signal.SIGINT)     # as pybind11 does for rclpy's _rclpy_pybind11
except BaseException as exc:
    raise ImportError('initialization failed') from exc
from arm_selforg.nodes import entry
built = []
sys.exit(entry.run('controller', lambda: built.append(1), ['controller']) or len(built))
'''


def test_a_signal_during_an_extensions_import_exits_quietly():
    """Ctrl-C while rclpy's C extension initialises: recorded, exit 0 once the imports are
    done, nothing built (it raised SystemExit inside the import: 'ImportError:
    initialization failed', exit 1)."""
    r = subprocess.run([sys.executable, '-c', PYBIND_LIKE], capture_output=True, text=True,
                       timeout=120)
    assert r.returncode == 0 and 'Traceback' not in r.stderr, r.stderr
