"""Parameters, presets and the simulate command: the paper's values, validation, bad input."""
import json
import math
import os
import subprocess
import sys

import pytest
import yaml

from arm_selforg.core.params import (SPECS, ParameterError, load_params, make_params,
                                     read_parameter_file)
from arm_selforg.core.presets import PAPER_RESULTS, TABLE_1, preset, preset_path

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


@pytest.mark.parametrize('variant', ['ED', 'TP', 'AT'])
def test_preset_files_carry_the_paper_values(variant):
    params = load_params(preset_path(variant))
    assert params.variant == variant
    assert params == preset(variant)             # file == TABLE_1 + defaults: one source
    for name, value in TABLE_1[variant].items():
        assert params.values[name] == value
    # section "Parameters"
    assert (params.l1, params.l2, params.L) == (1.0, 1.0, 2.0)
    assert params.U_m == 17.0 and params.E_t == pytest.approx(0.85)
    assert params.s_R == 1.0 and params.kappa_R == 1.0 and params.dt == 0.01
    assert params.r_area == 2.0 and params.v_max == 0.1 and params.t_max == 10.0
    assert params.integrator == 'euler' and params.n_targets == 3


def test_mu_is_given_in_units_of_one_over_Um():
    assert preset('ED').mu == pytest.approx(25 / 17)        # Fig. 5 caption: 1.47
    assert preset('AT').mu == pytest.approx(34 / 17)


def test_s_R_follows_the_paper_rule_unless_given():
    assert preset('ED', n_targets=8).s_R == pytest.approx(math.sqrt(3 / 8))
    assert preset('ED', n_targets=1).s_R == pytest.approx(math.sqrt(3))
    assert preset('ED', n_targets=8, s_R=0.5).s_R == 0.5
    # a derived value given once survives later changes
    assert preset('ED', s_R=0.5).replace(n_targets=8).s_R == 0.5
    assert preset('ED').replace(n_targets=8).s_R == pytest.approx(math.sqrt(3 / 8))


def test_v_tar_max_follows_the_object_motion():
    assert preset('ED').v_tar_max == pytest.approx(0.1)
    assert preset('ED', target_motion='M-CV').v_tar_max == pytest.approx(0.1 * math.sqrt(2))


@pytest.mark.parametrize('name, value, words', [
    ('dt', 0.0, ["'dt'", '(0.0, 1.0]']),
    ('dt', -0.01, ["'dt'", 'out of range']),
    ('n_targets', 0, ["'n_targets'", '[1, 64]']),
    ('n_targets', 2.5, ["'n_targets'", 'whole number']),
    ('tau_f', -1.0, ["'tau_f'", 'out of range']),
    ('s_R', 0.0, ["'s_R'", '(0.0, 100.0]']),
    ('variant', 'XX', ["'variant'", 'ED, TP, AT']),
    ('kappa_v', float('nan'), ["'kappa_v'", 'finite']),
    ('U_m', 'big', ["'U_m'", 'number']),
    ('target_positions', [0.1, 0.2, 0.3], ["'target_positions'", '2 * n_targets']),
])
def test_invalid_values_are_rejected_naming_parameter_and_range(name, value, words):
    with pytest.raises(ParameterError) as exc:
        make_params({name: value})
    for w in words:
        assert w in str(exc.value)


def test_unknown_parameter_and_object_outside_the_disc():
    with pytest.raises(ParameterError, match='unknown parameter'):
        make_params({'tau_ff': 1.0})
    with pytest.raises(ParameterError, match='outside the disc'):
        make_params({'n_targets': 1, 'target_positions': [3.0, 0.0]})


def test_every_spec_documents_unit_source_and_range():
    for spec in SPECS.values():
        assert spec.description and spec.source
        assert spec.range_text()
        if spec.default is not None and not spec.derived:
            assert spec.check(spec.default) == spec.default


def _simulate(*args, cwd=None):
    return subprocess.run([sys.executable, '-m', 'arm_selforg', 'simulate', *args],
                          capture_output=True, text=True, cwd=cwd, timeout=300)


def test_simulate_bad_yaml_gives_one_clear_line(tmp_path):
    bad = tmp_path / 'bad.yaml'
    bad.write_text('/**:\n  ros__parameters:\n    variant: ED\n    dt: -0.5\n')
    out = _simulate('--config', str(bad), '--steps', '100')
    assert out.returncode == 2
    assert out.stderr.strip().count('\n') == 0 and 'Traceback' not in out.stderr
    assert "'dt'" in out.stderr and '(0.0, 1.0]' in out.stderr
    broken = tmp_path / 'broken.yaml'
    broken.write_text('/**: [ros__parameters\n')
    out = _simulate('--config', str(broken))
    assert out.returncode == 2 and 'not valid YAML' in out.stderr and 'Traceback' not in out.stderr
    out = _simulate('--config', str(tmp_path / 'missing.yaml'))
    assert out.returncode == 2 and 'does not exist' in out.stderr
    out = _simulate('--set', 'n_targets=0')
    assert out.returncode == 2 and "'n_targets'" in out.stderr
    out = _simulate('--json', str(tmp_path / 'no' / 'out.json'))   # refused before the run
    assert out.returncode == 2 and 'does not exist' in out.stderr and not out.stdout


def test_simulate_writes_json_with_mean_and_per_run(tmp_path):
    out_file = tmp_path / 'out.json'
    out = _simulate('--variant', 'TP', '--steps', '20000', '--runs', '3', '--seed', '5',
                    '--json', str(out_file))
    assert out.returncode == 0, out.stderr
    data = json.loads(out_file.read_text())
    assert data['seeds'] == [5, 6, 7]
    for key in ('p_close', 'p_new', 'episodes'):
        assert len(data[key]['per_run']) == 3
    assert data['p_close']['mean'] == pytest.approx(sum(data['p_close']['per_run']) / 3)
    assert data['params']['variant'] == 'TP' and data['params']['kappa_v'] == 4.3
    assert 'P_close' in out.stdout and 'mean over 3 runs' in out.stdout


def test_variant_switch_takes_its_table_1_row(tmp_path):
    out_file = tmp_path / 'at.json'
    out = _simulate('--config', preset_path('ED'), '--variant', 'AT', '--steps', '1000',
                    '--json', str(out_file))
    assert out.returncode == 0, out.stderr
    params = json.loads(out_file.read_text())['params']
    assert params['variant'] == 'AT'
    assert {k: params[k] for k in TABLE_1['AT']} == TABLE_1['AT']


def test_parameter_file_merges_ros_blocks(tmp_path):
    f = tmp_path / 'p.yaml'
    f.write_text(yaml.safe_dump({'/**': {'ros__parameters': {'variant': 'TP', 'U_m': 10.0}},
                                 'controller': {'ros__parameters': {'U_m': 12.0}}}))
    params = load_params(str(f))
    assert params.variant == 'TP' and params.U_m == 12.0
    f.write_text('controller: {rate: 5}\n')
    with pytest.raises(ParameterError, match='ros__parameters'):
        load_params(str(f))


def test_statistics_smoke_test():
    """Seeds 0..3, 2e5 steps (2000 s) each: the 4-run means of P_close and P_new lie within
    0.06 of the paper's values for every variant. Measured per-run spread at this length
    (16 other seeds): P_close 0.019-0.032, P_new 0.021-0.026, so the mean of four has a
    standard deviation of at most 0.016 and the tolerance is about 4 of them."""
    from arm_selforg.core.engine import run_many
    plist = [preset(v, seed=s) for v in ('ED', 'TP', 'AT') for s in range(4)]
    res = run_many(plist, 200_000, episode_capacity=0)
    for k, variant in enumerate(('ED', 'TP', 'AT')):
        runs = res[4 * k:4 * k + 4]
        pc = sum(r.p_close for r in runs) / 4
        pn = sum(r.p_new for r in runs) / 4
        assert abs(pc - PAPER_RESULTS[variant]['p_close']) < 0.06, (variant, pc)
        assert abs(pn - PAPER_RESULTS[variant]['p_new']) < 0.06, (variant, pn)
        assert all(r.n_episodes > 50 for r in runs)


def test_unreadable_parameter_file_is_a_parameter_error(tmp_path):
    binary = tmp_path / 'binary.yaml'
    binary.write_bytes(b'\xff\xfe\x00')
    with pytest.raises(ParameterError, match='not UTF-8'):
        read_parameter_file(str(binary))
    with pytest.raises(ParameterError, match='cannot be read'):
        read_parameter_file(str(tmp_path))


def test_simulate_variant_dt_without_config_uses_its_preset_file(tmp_path):
    out_file = tmp_path / 'dt.json'
    out = _simulate('--variant', 'DT', '--steps', '1000', '--json', str(out_file))
    assert out.returncode == 0, out.stderr
    params = json.loads(out_file.read_text())['params']
    assert params == load_params(preset_path('DT')).public()
    assert params['variant'] == 'DT' and params['f_0'] < 0      # dissipative, config/dt.yaml


def test_exponent_notation_is_a_number_in_files_and_set(tmp_path):
    """PyYAML (YAML 1.1) would read 2e1 as the string '2e1'; ROS 2's parser reads a double."""
    f = tmp_path / 'e.yaml'
    f.write_text("/**:\n  ros__parameters:\n    U_m: 2e1\n    dt: 1.0e-3\n    variant: 'ED'\n")
    params = load_params(str(f))
    assert params.U_m == 20.0 and params.dt == 0.001
    out = _simulate('--set', 'tau_f=1e0', '--set', 'n_targets=2', '--steps', '100',
                    '--json', str(tmp_path / 'o.json'))
    assert out.returncode == 0, out.stderr
    got = json.loads((tmp_path / 'o.json').read_text())['params']
    assert got['tau_f'] == 1.0 and got['n_targets'] == 2


def test_dt_preset_and_switch_to_dt_are_dissipative():
    from arm_selforg.core.presets import with_variant
    assert preset('DT') == load_params(preset_path('DT'))      # preset == config/dt.yaml
    switched = with_variant(load_params(preset_path('ED')), 'DT')
    assert switched.variant == 'DT' and switched.f_0 == preset('DT').f_0 < 0
