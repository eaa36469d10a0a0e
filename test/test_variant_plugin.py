"""A variant is one module and one YAML: a dissipation variant written outside the package
runs through the ensemble engine (both loops, bit for bit), ``arm_selforg simulate`` and the
``controller`` node, with nothing in the package changed."""
import json
import os
import subprocess
import sys
import textwrap

import numpy as np
import pytest

from arm_selforg.core.config import Layer, preset, resolve
from arm_selforg.core.engine import Ensemble
from arm_selforg.core.kernels import evaluate

VARIANT = textwrap.dedent('''
    """RX: the dissipation relaxes towards a value set by the energy, our test variant:

        tau_r df/dt = f_s (E_t - U) / U_m - f.
    """
    from arm_selforg.core.jit import equation
    from arm_selforg.core.params import Spec

    NAME = 'RX'
    STATE = (('f_RX', '1/s', 'the dissipation'),)
    PARAMETERS = (
        Spec('tau_r', 's', 'relaxation time of f', 'test', lo=0.0, hi=100.0, lo_open=True),
        Spec('f_s', '1/s', 'scale of the energy drive', 'test', lo=0.0, hi=100.0),
    )


    def initial_state(params):
        return (0.0,)


    @equation
    def dissipation(s, U, p):
        return s[0]


    @equation
    def rates(s, U, p):
        return ((p.f_s * (p.E_t - U) / p.U_m - s[0]) / p.tau_r,)
''')

PRESET = textwrap.dedent('''
    /**:
      ros__parameters:
        variant: rx_variant
        kappa_v: 2.8
        s_v: 1.0
        tau_r: 10.0
        f_s: 20.0
''')


@pytest.fixture
def plugin(tmp_path, monkeypatch):
    """rx_variant.py and its preset rx_variant.yaml in a folder outside the package."""
    folder = tmp_path / 'plugins'
    folder.mkdir()
    (folder / 'rx_variant.py').write_text(VARIANT)
    (folder / 'rx_variant.yaml').write_text(PRESET)
    monkeypatch.syspath_prepend(str(folder))
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(
        [str(folder)] + [p for p in os.environ.get('PYTHONPATH', '').split(os.pathsep) if p]))
    return folder, env


def test_the_engine_runs_a_variant_from_outside_the_package(plugin):
    params = preset('rx_variant')
    assert (params.variant, params.tau_r, params.f_s, params.kappa_v) == \
        ('rx_variant', 10.0, 20.0, 2.8)
    assert params.variant_module.state_names == ('f_RX',)
    # its equation, evaluated by the kernels' right-hand side
    r = evaluate(params, [0.3, 1.9, 0.0, 0.0], [0.5], [0.1, 0.5, -1.0], [0.2, 0.1, 0.3])
    assert r['f'] == 0.5
    assert r['state_rates'][0] == pytest.approx(
        (20.0 * (params.E_t - r['U']) / params.U_m - 0.5) / 10.0, rel=1e-14)
    # both loops, bit for bit; the arm reaches objects (it follows only briefly: far from
    # every object f relaxes to about -f_s and damps the arm hard)
    plist = [params.replace(seed=s) for s in range(3)]
    runs = []
    for kernel in ('reference', 'fast'):
        ens = Ensemble(plist, kernel=kernel)
        ens.advance(100_000)
        runs.append(ens.results())
    for a, b in zip(*runs):
        assert np.array_equal(a.final_arm, b.final_arm) and np.array_equal(a.stats, b.stats)
        assert np.isfinite(a.final_arm).all() and -20.0 < a.final_state[0] < 20.0
    assert sum(r.n_episodes for r in runs[0]) > 10
    # unknown parameters of the new variant are errors with the closest name, as for any
    with pytest.raises(ValueError, match="did you mean 'tau_r'"):
        resolve([Layer('t', {'variant': 'rx_variant', 'tau_rr': 1.0})])


def test_simulate_runs_it_from_its_yaml(plugin, tmp_path):
    folder, env = plugin
    out = tmp_path / 'rx.json'
    res = subprocess.run([sys.executable, '-m', 'arm_selforg', 'simulate', '--config',
                          str(folder / 'rx_variant.yaml'), '--steps', '20000', '--json',
                          str(out)], env=env, capture_output=True, text=True, timeout=600)
    assert res.returncode == 0, res.stderr
    data = json.loads(out.read_text())
    assert data['params']['variant'] == 'rx_variant' and data['params']['tau_r'] == 10.0
    assert data['steps'] == 20000
    # and --variant switches to it from a built-in preset, its own preset loaded
    res = subprocess.run([sys.executable, '-m', 'arm_selforg', 'simulate', '--variant',
                          'rx_variant', '--steps', '2000', '--json', str(out)], env=env,
                         capture_output=True, text=True, timeout=600)
    assert res.returncode == 0, res.stderr
    assert json.loads(out.read_text())['params']['f_s'] == 20.0


@pytest.mark.ros
def test_the_controller_node_runs_it(plugin, ros_env, tmp_path):
    """``arm_selforg up`` with the plugin's YAML in lockstep: controller, targets and metrics
    as separate processes; the internals row carries the new variant's state."""
    folder, env = plugin
    env = dict(ros_env, PYTHONPATH=env['PYTHONPATH'])
    res = subprocess.run([sys.executable, '-m', 'arm_selforg', 'up', '--no-record', '--config',
                          str(folder / 'rx_variant.yaml'), '--set', 'time_mode=lockstep',
                          '--duration', '3', '--json', str(tmp_path / 'up.json'),
                          '--log-dir', str(tmp_path / 'logs')],
                         env=env, capture_output=True, text=True, timeout=600)
    assert res.returncode == 0, res.stderr[-3000:]
    summary = json.loads((tmp_path / 'up.json').read_text())
    assert summary['steps'] > 300 and summary['variant_state'] == ['f_RX']
    assert summary['variant'] == 'rx_variant'
    log = (tmp_path / 'logs' / 'controller.log').read_text()
    assert 'variant rx_variant' in log
