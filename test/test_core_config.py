"""Parameters: the paper's values (Table 1 as an oracle), one resolver for files and --set,
the variant switch, validation and bad input with one line each."""
import json
import math
import os
import subprocess
import sys

import pytest
import yaml

from arm_selforg.core import variants
from arm_selforg.core.config import (Layer, command_line, preset, preset_file,
                                     read_parameter_file, resolve, with_variant)
from arm_selforg.core.noise import noise_key
from arm_selforg.core import arms
from arm_selforg.core.params import COMMON, ParameterError, kernel_fields, kernel_vector
from arm_selforg.core.paths import config_dir
from arm_selforg.experiments.paper import PAPER_RESULTS
from arm_selforg.graph.parameters import ALL_SETTINGS

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))

TABLE_1 = {
    'ED': {'kappa_v': 2.8, 's_v': 1.0, 'mu_U_m': 25.0, 'tau_f': 1.2},
    'TP': {'kappa_v': 4.3, 's_v': 3.0, 'tau_f': 6.0, 'tau_T': 4.0},
    'AT': {'kappa_v': 4.0, 's_v': 2.0, 'mu_U_m': 34.0, 'tau_theta': 1.0, 'f_0': 0.5},
}
"""The paper's Table 1, transcribed here as the oracle the preset files are checked against."""


@pytest.mark.parametrize('variant', ['ED', 'TP', 'AT'])
def test_preset_files_carry_the_paper_values(variant):
    params = preset(variant)
    assert params.variant == variant
    for name, value in TABLE_1[variant].items():
        assert params[name] == value, name
    # section "Parameters" (config/model.yaml)
    assert (params.l1, params.l2, params.L) == (1.0, 1.0, 2.0)
    assert params.U_m == 17.0 and params.E_t == pytest.approx(0.85)
    assert params.s_R == 1.0 and params.kappa_R == 1.0 and params.dt == 0.01
    assert params.r_area == 2.0 and params.v_max == 0.1 and params.t_max == 10.0
    assert params.integrator == 'euler' and params.n_targets == 3


def test_each_value_has_one_home():
    """model.yaml holds the shared values, each preset only its variant's row; no key is in
    two of them, and every preset sets exactly its variant's parameters (and kappa_v, s_v)."""
    model = read_parameter_file(os.path.join(config_dir(), 'model.yaml'))
    for name in variants.builtin_names():
        row = read_parameter_file(preset_file(name))
        assert row['variant'] == name
        own = set(variants.load(name).parameters)
        assert set(row) - {'variant'} == own | {'kappa_v', 's_v'}, name
        assert not (set(row) - {'variant'}) & set(model), name
    # and no Spec row carries a preset value as a default (common rows and every variant's)
    for spec in COMMON.values():
        assert spec.default is None, spec.name
    for name in variants.builtin_names():
        for spec in variants.load(name).parameters.values():
            assert spec.default is None, (name, spec.name)


def test_the_kernel_parameter_tuple_follows_the_spec_tables():
    for name in variants.builtin_names():
        v = variants.load(name)
        arm = arms.module('planar')
        fields = kernel_fields(v, arm)
        floats = [k for k, s in {**COMMON, **arm.PARAMETERS, **v.parameters}.items()
                  if s.kind == 'float']
        assert fields == tuple(floats) + ('E_t', 'noise_key') + v.derived_names
    params = preset('ED', seed=5, noise_seed=2)
    vector = dict(zip(kernel_fields(params.variant_module, params.arm_module),
                      kernel_vector(params)))
    assert vector['noise_key'] == noise_key(2, 5) and vector['noise_key'] < 2 ** 53
    assert vector['noise_key'] == float(int(vector['noise_key']))       # exact in a double


def test_mu_is_given_in_units_of_one_over_Um():
    assert preset('ED').mu_U_m / preset('ED').U_m == pytest.approx(25 / 17)   # Fig. 5: 1.47
    assert preset('AT').mu_U_m / preset('AT').U_m == pytest.approx(34 / 17)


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
    ('dt', 0.0, ["'dt'", '[1e-06, 1.0]']),
    ('dt', -0.01, ["'dt'", 'out of range']),
    ('n_targets', 0, ["'n_targets'", '[1, 64]']),
    ('n_targets', 2.5, ["'n_targets'", 'integer']),
    ('n_targets', 3.0, ["'n_targets'", 'write 3']),
    ('tau_f', -1.0, ["'tau_f'", 'out of range']),
    ('s_R', 0.0, ["'s_R'", '[0.0001, 100.0]']),
    ('variant', 'XX', ["'variant'", 'ED, ', 'import path']),
    ('kappa_v', float('nan'), ["'kappa_v'", 'finite']),
    ('U_m', 'big', ["'U_m'", 'floating-point']),
    ('U_m', 17, ["'U_m'", 'write 17.0']),
    ('target_positions', [0.1, 0.2, 0.3], ["'target_positions'", '2 * n_targets']),
    ('target_positions', [1, 0, 0, 1, 1, 1], ["'target_positions'", 'write 1.0']),
])
def test_invalid_values_are_rejected_naming_parameter_and_range(name, value, words):
    with pytest.raises(ParameterError) as exc:
        resolve([Layer('test', {name: value})])
    for w in words:
        assert w in str(exc.value)


def test_unknown_names_are_errors_with_the_closest_name():
    with pytest.raises(ParameterError, match=r"unknown parameter 'tau_ff' \(did you mean "
                                             r"'tau_f'\?\)"):
        preset('ED', tau_ff=1.0)
    with pytest.raises(ParameterError, match="did you mean 'time_mode'"):
        resolve([Layer('f', {'time_mod': 'lockstep'})], extra=ALL_SETTINGS)
    # node settings and ROS's own parameters are known names, other variants' are ignored
    res = resolve([Layer('f', {'time_mode': 'lockstep', 'use_sim_time': True,
                               'qos_overrides./clock.publisher.depth': 10, 'tau_T': 2.0})],
                  extra=ALL_SETTINGS)
    assert res.extra == {'time_mode': 'lockstep'}
    assert any('has no tau_T' in n for n in res.notes)
    with pytest.raises(ParameterError, match='outside the disc'):
        preset('ED', n_targets=1, target_positions=[3.0, 0.0])


def test_switching_variant_loads_its_preset_and_keeps_own_changes():
    ed = preset('ED', U_m=20.0, tau_f=2.0)
    tp = with_variant(ed, 'TP')
    assert tp.variant == 'TP'
    assert {k: tp[k] for k in TABLE_1['TP']} == TABLE_1['TP']   # tau_f 2.0 was ED's
    assert tp.U_m == 20.0                                       # a change of the user's: kept
    assert 'mu_U_m' not in tp
    # the same through files: a file written for ED, then --variant TP
    res = command_line([preset_file('ED')], 'TP', ['U_m=20.0'])
    assert {k: res.params[k] for k in TABLE_1['TP']} == TABLE_1['TP']
    assert res.params.U_m == 20.0
    assert any('written for variant ED' in n for n in res.notes)
    assert any('U_m = 20.0 (TP preset 17.0)' in n for n in res.notes)


def test_overrides_of_a_merged_layer_are_kept_and_said():
    """What a node sees (files and -p merged into one layer): variant TP with ED's values.
    They are kept, and one note says which differ from TP's preset."""
    merged = {**read_parameter_file(preset_file('ED')), 'variant': 'TP'}
    res = resolve([Layer('the parameters of /controller', merged)], extra=ALL_SETTINGS)
    assert res.params.tau_f == 1.2 and res.params.kappa_v == 2.8
    note = next(n for n in res.notes if n.startswith('differs from the TP preset'))
    assert 'tau_f = 1.2 (TP preset 6.0)' in note and 'kappa_v = 2.8 (TP preset 4.3)' in note
    assert any('has no mu_U_m' in n for n in res.notes)


def test_dt_preset_and_switch_to_dt_are_dissipative():
    switched = with_variant(preset('ED'), 'DT')
    assert switched.variant == 'DT' and switched.f_0 == preset('DT').f_0 < 0
    assert switched == preset('DT')


def _simulate(*args, cwd=None):
    return subprocess.run([sys.executable, '-m', 'arm_selforg', 'simulate', *args],
                          capture_output=True, text=True, cwd=cwd, timeout=300)


def test_simulate_bad_input_gives_one_clear_line(tmp_path):
    bad = tmp_path / 'bad.yaml'
    bad.write_text('/**:\n  ros__parameters:\n    variant: ED\n    dt: -0.5\n')
    cases = [
        (['--config', str(bad)], ["'dt'", '[1e-06, 1.0]']),
        (['--config', str(tmp_path / 'missing.yaml')], ['does not exist']),
        (['--set', 'n_targets=0'], ["'n_targets'"]),
        (['--set', 'U_m=17'], ["'U_m'", 'write 17.0']),
        (['--set', 'U_mm=17.0'], ["unknown parameter 'U_mm'", "'U_m'"]),
        (['--set', 'U_m=[1,'], ['--set', 'not valid YAML']),
        (['--set', 'novalue'], ['NAME=VALUE']),
        (['--variant', 'nope'], ["'variant' = 'nope'"]),
        (['--json', str(tmp_path / 'no' / 'out.json')], ['does not exist']),
    ]
    broken = tmp_path / 'broken.yaml'
    broken.write_text('/**: [ros__parameters\n')
    cases.append((['--config', str(broken)], ['not valid YAML']))
    for args, words in cases:
        out = _simulate(*args, '--steps', '100')
        assert out.returncode == 2, args
        assert out.stderr.strip().count('\n') == 0 and 'Traceback' not in out.stderr, args
        assert not out.stdout, args
        for w in words:
            assert w in out.stderr, (args, out.stderr)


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


def test_simulate_reports_a_runaway_run(tmp_path):
    """TP with s_v = 0.01 puts the stability limit at -0.47 1/s: the run is flagged in the
    output, warned about on stderr and marked in the JSON with the time of entry."""
    out_file = tmp_path / 'out.json'
    out = _simulate('--variant', 'TP', '--set', 's_v=0.01', '--steps', '20000', '--runs', '2',
                    '--json', str(out_file))
    assert out.returncode == 0, out.stderr
    assert out.stdout.count('RUNAWAY from t =') == 2 and 'runaway runs: 2 of 2' in out.stdout
    assert out.stderr.count('below the stability limit -0.4651 1/s of euler') == 2
    data = json.loads(out_file.read_text())
    assert data['runaway'] == [True, True] and data['runaway_runs'] == 2
    assert all(0 < t < 200 for t in data['runaway_t'])
    assert data['p_close']['se_batches'] is None        # 10 s batches: too short
    ok = _simulate('--variant', 'ED', '--steps', '20000', '--json', str(out_file))
    assert 'RUNAWAY' not in ok.stdout and 'stability limit' not in ok.stderr
    assert json.loads(out_file.read_text())['runaway'] is False


def test_simulate_variant_switch_takes_its_table_1_row(tmp_path):
    # two runs: the block loop, which other tests compile for AT and DT too (one run would
    # take the per-arm loop, compiled for these two variants by this test only)
    out_file = tmp_path / 'at.json'
    out = _simulate('--config', preset_file('ED'), '--variant', 'AT', '--steps', '1000',
                    '--runs', '2', '--json', str(out_file))
    assert out.returncode == 0, out.stderr
    params = json.loads(out_file.read_text())['params']
    assert params['variant'] == 'AT'
    assert {k: params[k] for k in TABLE_1['AT']} == TABLE_1['AT']
    assert 'note: ' in out.stderr and 'written for variant ED' in out.stderr
    dt_file = tmp_path / 'dt.json'      # --variant alone loads that variant's own preset
    out = _simulate('--variant', 'DT', '--steps', '1000', '--runs', '2', '--json',
                    str(dt_file))
    assert out.returncode == 0, out.stderr
    params = json.loads(dt_file.read_text())['params']
    assert params['variant'] == 'DT' and params['f_0'] == preset('DT').f_0 < 0   # dissipative


def test_parameter_file_merges_ros_blocks(tmp_path):
    f = tmp_path / 'p.yaml'
    f.write_text(yaml.safe_dump({'/**': {'ros__parameters': {'variant': 'TP', 'U_m': 10.0}},
                                 'controller': {'ros__parameters': {'U_m': 12.0}}}))
    params = command_line([str(f)]).params
    assert params.variant == 'TP' and params.U_m == 12.0
    f.write_text('controller: {rate: 5}\n')
    with pytest.raises(ParameterError, match='ros__parameters'):
        command_line([str(f)])


def test_params_command_prints_a_file_that_resolves_to_the_same(tmp_path):
    out = subprocess.run([sys.executable, '-m', 'arm_selforg', 'params', '--variant', 'TP',
                          '--set', 'U_m=20.0', '--set', 'time_mode=lockstep'],
                         capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    f = tmp_path / 'resolved.yaml'
    f.write_text(out.stdout)
    again = command_line([str(f)], extra=ALL_SETTINGS)
    assert again.params == preset('TP', U_m=20.0)
    assert again.extra == {'time_mode': 'lockstep'}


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


def test_a_parameter_file_is_read_again_after_each_change(tmp_path):
    """Parses are kept per text, not per file: a file rewritten at once with a text of the
    same length (same size, and a modification time that may not have moved) gives the new
    values, and a caller's change to what it got does not reach the next reader."""
    f = tmp_path / 'p.yaml'
    for u_m in (10.0, 12.0, 10.0):
        f.write_text(f'/**:\n  ros__parameters:\n    U_m: {u_m}\n')
        got = read_parameter_file(str(f))
        assert got == {'U_m': u_m}
        got['U_m'] = -1.0
        assert read_parameter_file(str(f)) == {'U_m': u_m}
    assert command_line([str(f)]).params.U_m == 10.0


def test_unreadable_parameter_file_is_a_parameter_error(tmp_path):
    binary = tmp_path / 'binary.yaml'
    binary.write_bytes(b'\xff\xfe\x00')
    with pytest.raises(ParameterError, match='not UTF-8'):
        read_parameter_file(str(binary))
    with pytest.raises(ParameterError, match='cannot be read'):
        read_parameter_file(str(tmp_path))


def test_exponent_notation_is_a_number_in_files_and_set(tmp_path):
    """PyYAML (YAML 1.1) would read 2e1 as the string '2e1'; ROS 2's parser reads a double."""
    f = tmp_path / 'e.yaml'
    f.write_text("/**:\n  ros__parameters:\n    U_m: 2e1\n    dt: 1.0e-3\n    variant: 'ED'\n")
    params = command_line([str(f)]).params
    assert params.U_m == 20.0 and params.dt == 0.001
    out = _simulate('--set', 'tau_f=1e0', '--set', 'n_targets=2', '--steps', '100',
                    '--json', str(tmp_path / 'o.json'))
    assert out.returncode == 0, out.stderr
    got = json.loads((tmp_path / 'o.json').read_text())['params']
    assert got['tau_f'] == 1.0 and got['n_targets'] == 2
