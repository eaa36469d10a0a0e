"""`arm_selforg experiments`: every experiment runs (reduced statistics) and writes its files;
the report puts the paper's numbers beside ours; the cache resumes; Dask gives the local
numbers. Kept small: the whole file runs in well under three minutes on two shared cores."""
import csv
import glob
import json
import os

import numpy as np
import pytest

from arm_selforg.cli import main
from arm_selforg.experiments import EXPERIMENTS, run_experiments
from arm_selforg.core.config import preset
from arm_selforg.core.kernels import trace_columns
from arm_selforg.experiments.convergence import outliers
from arm_selforg.experiments.distinguishable import cyclic_fraction, visits
from arm_selforg.experiments.fixed import return_map_period
from arm_selforg.experiments.machinery.context import Context, point_tasks
from arm_selforg.experiments.machinery.executor import Cache, LocalExecutor, Runner, task_key
from arm_selforg.experiments.machinery.tasks import compute, poincare

SCALE = 0.15
"""Step counts of --quick times this: every code path, statistics too small to mean much."""

OUTPUTS = {
    'table': ['table.png', 'table.csv'],
    'distance': ['distance.png', 'distance.json'],
    'timeseries': ['timeseries.png', 'timeseries.csv'],
    'sweep-global': ['sweep-global.png', 'sweep-global.csv'],
    'sweep-ed': ['sweep-ed.png', 'sweep-ed.csv'],
    'targets': ['targets.png', 'targets.json'],
    'fixed': ['fixed.png', 'fixed.json'],
    'convergence': ['convergence.png', 'convergence.csv', 'convergence.json'],
    'criterion': ['criterion.png', 'criterion.csv', 'criterion.json'],
    'residence': ['residence.png', 'residence.csv', 'residence.json'],
    'distinguishable': ['distinguishable.png', 'distinguishable.json'],
    'noise': ['noise.png', 'noise.csv', 'noise.json'],
    'lyapunov': ['lyapunov.png', 'lyapunov.csv', 'lyapunov.json'],
    'order': ['order.png', 'order.json', 'order.csv'],
}


@pytest.fixture(scope='module')
def full_quick(tmp_path_factory):
    out = str(tmp_path_factory.mktemp('exp'))
    summary = run_experiments(out, [n for n in EXPERIMENTS if n != 'arms'], quick=True,
                              scale=SCALE, workers=2, progress=False, log=lambda s: None)
    return out, summary


def read_csv(path):
    with open(path, encoding='utf-8') as fh:
        return list(csv.DictReader(fh))


def test_every_experiment_writes_its_files_and_section(full_quick):
    out, summary = full_quick
    assert set(summary['experiments']) == set(EXPERIMENTS) - {'arms'}   # test_experiment_arms
    for name, files in OUTPUTS.items():
        for f in files:
            path = os.path.join(out, f)
            assert os.path.getsize(path) > 200, f'{name}: {f} missing or empty'
    for png in glob.glob(os.path.join(out, '*.png')):
        import imageio.v2 as imageio
        img = imageio.imread(png)
        assert img.shape[0] > 300 and img.shape[1] > 500
        assert img[..., :3].std() > 10, f'{png} looks blank'
    report = open(os.path.join(out, 'REPORT.md'), encoding='utf-8').read()
    for heading in ('## Table', '## Distance', '## Time series', '## Global parameter sweep',
                    '## ED parameter', '## Faster and more objects', '## A single resting',
                    '## Time-step convergence', '## One step past the paper',
                    '## A following criterion that converges', '## Residence and exploration',
                    '## Is the exploration chaotic', '## Ordered and weighted sequences'):
        assert heading in report
    assert summary['arm_steps'] > 0 and summary['tasks_computed'] > 0


def test_report_table_has_paper_and_our_values(full_quick):
    out, _ = full_quick
    report = open(os.path.join(out, 'REPORT.md'), encoding='utf-8').read()
    section = report.split('## Table')[1].split('\n## ')[0]
    rows = [r for r in section.splitlines() if r.startswith('| ED') or r.startswith('| TP')
            or r.startswith('| AT')]
    assert len(rows) == 3
    assert section.count('ours - paper =') == 6        # every variant and statistic
    paper = {'ED': ('0.44', '0.17'), 'TP': ('0.69', '0.07'), 'AT': ('0.44', '0.14')}
    ours = {r['variant']: [] for r in read_csv(os.path.join(out, 'table.csv'))}
    for r in read_csv(os.path.join(out, 'table.csv')):
        ours[r['variant']].append(float(r['p_close']))
    for row in rows:
        cells = [c.strip() for c in row.strip('|').split('|')]
        v = cells[0]
        assert cells[1] == paper[v][0] and cells[4] == paper[v][1]
        se_seeds = float(cells[3].split('/')[0])
        assert se_seeds == pytest.approx(np.std(ours[v], ddof=1) / np.sqrt(len(ours[v])),
                                         abs=1e-4)
        mean = float(cells[2].split('±')[0])
        assert mean == pytest.approx(np.mean(ours[v]), abs=6e-4)
        assert 0.05 < mean < 0.95        # a working arm follows part of the time


def test_noise_breaks_following_and_fragments_episodes(full_quick):
    """The noise experiment at --quick (2 seeds x 150 s per point): every point present; its
    noise-free point is the engine's noise-free run; strong velocity noise breaks Eq. (9)'s
    following (P_close below half) while the hand stays near its objects more than half as
    much; moderate noise of either kind cuts the stays into more episodes. Margins from the
    full run (8 seeds x 5000 s): ED P_close 0.44 -> 0.01, near 0.72 -> 0.55 (sigma_v = 1),
    episodes x6 at sigma_v = 0.03, x7 at sigma_x = 0.01 m."""
    from arm_selforg.core.engine import run_many
    from arm_selforg.experiments import noise
    out, _ = full_quick
    rows = read_csv(os.path.join(out, 'noise.csv'))
    assert len(rows) == len(noise.VARIANTS) * (len(noise.SIGMA_V) + len(noise.SIGMA_X))
    by = {(r['variant'], r['noise'], float(r['sigma'])): r for r in rows}
    ed0 = by[('ED', 'sigma_v', 0.0)]
    steps = int(ed0['steps'])
    free = run_many([preset('ED', seed=s) for s in (0, 1)], steps)
    assert float(ed0['p_close']) == pytest.approx(np.mean([r.p_close for r in free]),
                                                  abs=1e-6)
    assert float(by[('ED', 'sigma_v', 1.0)]['p_close']) < 0.5 * float(ed0['p_close'])
    assert float(by[('ED', 'sigma_v', 1.0)]['near']) > 0.5 * float(ed0['near'])
    for kind, sigma in (('sigma_v', 0.03), ('sigma_x', 0.01)):
        assert float(by[('ED', kind, sigma)]['episodes_mean']) > \
            2 * float(ed0['episodes_mean']), kind
    with open(os.path.join(out, 'REPORT.md'), encoding='utf-8') as fh:
        report = fh.read()
    assert '## Noise' in report and 'halves at' in report


def test_sweeps_with_rk4_run_euler_beside_and_say_which_trends_survive(tmp_path):
    """experiments --integrator rk4 (quick, tiny scale): the sweep's CSV holds the RK4 points
    and the Euler dt = 0.01 reference over the same physical time, and the section has the
    per-figure table of the paper's trends with both schemes."""
    out = str(tmp_path / 'rk4')
    run_experiments(out, ['sweep-ed'], quick=True, scale=0.05, workers=1, progress=False,
                    log=lambda s: None, integrator='rk4', dt=0.01)
    rows = read_csv(os.path.join(out, 'sweep-ed.csv'))
    schemes = {(r['integrator'], float(r['dt']), r['series'] == 'main') for r in rows}
    assert schemes == {('rk4', 0.01, True), ('euler', 0.01, False)}
    assert len({r['steps'] for r in rows}) == 1       # the same dt: the same steps
    with open(os.path.join(out, 'sections', '04_sweep-ed.md'), encoding='utf-8') as fh:
        md = fh.read()
    assert 'Fig. 5: which trends survive with RK4 dt = 0.01' in md
    trend_rows = [ln for ln in md.splitlines() if ln.startswith('| n (objects)') and
                  ('| P_close |' in ln or '| P_new |' in ln)]
    assert len(trend_rows) == 2                # P_close flat, P_new up: both judged
    assert all(ln.rstrip(' |').endswith(('survives', 'does not survive', 'holds only here',
                                         'holds with neither')) for ln in trend_rows)


def test_criterion_scores_the_convergence_runs_and_merges_the_flicker(full_quick):
    """criterion: eq9 is the convergence experiment's runs (pooled = their mean); at every
    setting gap has fewer episodes, no same-object re-entry after < 1 s, and at least eq9's
    P_close (the same trajectories, gaps counted); hysteresis lies in between in episodes."""
    out, _ = full_quick
    rows = read_csv(os.path.join(out, 'criterion.csv'))
    conv = read_csv(os.path.join(out, 'convergence.csv'))
    by = {(r['criterion'], r['variant'], r['integrator'], r['dt']): r for r in rows}
    assert len(rows) == 3 * 3 * 5
    for (c, v, m, dt), r in by.items():
        mine = [float(x['p_close']) for x in conv if (x['variant'], x['integrator'], x['dt'])
                == (v, m, dt)]
        if c == 'eq9':
            assert float(r['p_close']) == pytest.approx(np.mean(mine), abs=2e-6)
            continue
        e = by[('eq9', v, m, dt)]
        assert float(r['episodes_per_1e4_s']) < float(e['episodes_per_1e4_s'])
        if c == 'gap':
            assert float(r['flicker_per_1e4_s']) == 0.0 < float(e['flicker_per_1e4_s'])
            assert float(r['p_close']) >= float(e['p_close'])
            h = by[('hysteresis', v, m, dt)]
            assert float(r['episodes_per_1e4_s']) <= float(h['episodes_per_1e4_s'])
    report = open(os.path.join(out, 'REPORT.md'), encoding='utf-8').read()
    assert report.count('all five settings agree (p > 0.05) for') == 3


def test_residence_times_and_transitions_add_up(full_quick):
    """residence: the transition matrix's rows are distributions over every pair of
    consecutive episodes, its off-diagonal share is the criterion experiment's P_new of the
    same runs (ED: no runaway), and gap merges eq9's episodes (fewer, longer)."""
    import json
    out, _ = full_quick
    doc = json.load(open(os.path.join(out, 'residence.json'), encoding='utf-8'))
    res = {(r['criterion'], r['variant']): r for r in doc['results']}
    crit = {(r['criterion'], r['variant'], r['integrator'], r['dt']): r
            for r in json.load(open(os.path.join(out, 'criterion.json')))['results']}
    for v in ('ED', 'TP', 'AT'):
        g, e = res[('gap', v)], res[('eq9', v)]
        assert g['residence']['count'] < e['residence']['count']
        assert g['residence']['mean'] > e['residence']['mean']
        for r in (g, e):
            P = np.array(r['transition_matrix'])
            assert np.allclose(P.sum(axis=1)[np.array(r['transitions']).sum(axis=1) > 0], 1.0)
            assert r['exploration']['count'] <= r['residence']['count'] - 1
    ed = np.array(res[('gap', 'ED')]['transitions'])
    runs = len(doc['seeds'])
    assert res[('gap', 'ED')]['runaway_runs'] == 0
    assert ed.sum() == res[('gap', 'ED')]['residence']['count'] - runs   # every pair once
    # criterion's P_new pools the batches, which end before each run's last (open) episode
    p_new = crit[('gap', 'ED', 'euler', 0.01)]['p_new']
    assert abs(1 - np.trace(ed) / ed.sum() - p_new) <= 2 * runs / (ed.sum() - runs)


def test_lyapunov_quick_checks_its_method(full_quick):
    """--quick lyapunov (2 seeds x 75 s at the test scale): the resting constant-f arm gives
    the linearised exponent (negative, to 0.02 1/s) at both RK4 steps; the three
    renormalisation intervals agree to 5 %; every cell is finite."""
    out, _ = full_quick
    import json
    data = json.load(open(os.path.join(out, 'lyapunov.json'), encoding='utf-8'))
    theory = data['fixpoint_theory']
    assert theory < -0.1
    res = data['results']
    for dt in ('0.01', '0.005'):
        assert res[f'fixpoint rk4 {dt}']['mean'] == pytest.approx(theory, abs=0.02)
    tr = [res[f'renorm {x}']['mean'] for x in ('0.25', '1.0', '4.0')]
    assert max(tr) - min(tr) < 0.05 * abs(np.mean(tr))
    rows = read_csv(os.path.join(out, 'lyapunov.csv'))
    assert len(rows) == 4 * 3 + 2 + 2
    assert all(np.isfinite(float(r['exponent'])) for r in rows)


def test_order_quick_reports_order_shares_and_geometries(full_quick):
    """--quick order: every prescribed share vector has achieved shares summing to 1 and a
    finite KL; the resting geometries keep their objects >= 0.5 m apart; every part has its
    rows (the mechanism itself: test/test_order.py)."""
    out, _ = full_quick
    import json
    data = json.load(open(os.path.join(out, 'order.json'), encoding='utf-8'))
    for key, d in data['shares'].items():
        assert sum(d['achieved_mean']) == pytest.approx(1.0, abs=1e-6), key
        assert np.isfinite(d['kl_of_mean']) and d['kl_of_mean'] >= 0
        assert len(d['achieved_mean']) == len(d['prescribed'])
    for g in data['geometries']:
        xy = np.asarray(g).reshape(-1, 2)
        d = np.hypot(*(xy[:, None] - xy[None]).transpose(2, 0, 1))
        assert d[np.triu_indices(3, 1)].min() >= 0.5
    assert len(data['cycle']) == 9 and len(data['shares']) == 8 and len(data['resting']) == 7


def test_second_run_recomputes_nothing_and_resumes_after_loss(full_quick):
    out, first = full_quick
    before = open(os.path.join(out, 'table.csv')).read()
    again = run_experiments(out, ['table', 'sweep-ed'], quick=True, scale=SCALE, workers=1,
                            progress=False, log=lambda s: None)
    assert again['tasks_computed'] == 0 and again['tasks_cached'] > 0
    assert open(os.path.join(out, 'table.csv')).read() == before
    # an interrupted sweep: lose some finished points, only those are computed again
    files = sorted(glob.glob(os.path.join(out, 'cache', '*', '*.pkl')))
    sweep_keys = set()
    from arm_selforg.experiments import sweep_ed
    from arm_selforg.experiments.machinery.sweep import BATCHES
    ctx = Context(out=out, runner=None, quick=True, scale=SCALE)
    steps = ctx.steps(1_000_000, 100_000)
    for sw in sweep_ed.sweeps():
        for v in sw.values:
            for t in point_tasks(sw.build(v), steps, ctx.seeds(4, 2), {'batches': BATCHES}):
                sweep_keys.add(task_key(t))
    lost = [f for f in files if os.path.basename(f)[:-4] in sweep_keys][:3]
    assert len(lost) == 3
    for f in lost:
        os.remove(f)
    resumed = run_experiments(out, ['sweep-ed'], quick=True, scale=SCALE, workers=1,
                              progress=False, log=lambda s: None)
    assert resumed['tasks_computed'] == 3


def test_every_task_records_the_code_that_ran_it_and_a_foreign_one_is_refused(
        full_quick, tmp_path):
    from arm_selforg.core.kernels import code_name
    from arm_selforg.core.variants import builtin_names, load
    from arm_selforg.experiments.machinery.executor import ExecutorError
    from arm_selforg.core import arms
    from arm_selforg.experiments.arms import arm_params
    out, summary = full_quick
    names = {code_name(load(v)): v for v in builtin_names()}
    assert len(names) == len(builtin_names())       # one name per variant
    # the plant experiment also runs the UR5 (its own code per variant, named by the chain)
    ur5 = {code_name(load(v), arms.of(arm_params('ur5', v))): v for v in ('ED', 'TP', 'AT')}
    assert not set(ur5) & set(names)
    for exp, info in summary['experiments'].items():     # as benchmark.json has it
        allowed = set(names) | (set(ur5) if exp == 'plant' else set())
        assert info['code'] and set(info['code']) <= allowed, exp
    assert {ur5[c] for c in summary['experiments']['plant']['code'] if c in ur5} == {'ED'}
    assert {'ED', 'TP', 'AT'} <= {names[c] for c in summary['experiments']['table']['code']}
    again = run_experiments(out, ['table'], quick=True, scale=SCALE, workers=1,
                            progress=False, log=lambda s: None)      # cached: files anew
    assert again['tasks_computed'] == 0
    with open(os.path.join(out, 'benchmark.json'), encoding='utf-8') as fh:
        assert json.load(fh)['experiments']['table']['code'] == again['experiments']['table'][
            'code'] == summary['experiments']['table']['code']
    assert '`' + code_name(load('TP')) + '`' in open(os.path.join(out, 'REPORT.md')).read()
    # a cached result that another variant's code computed is refused, naming both
    cache = Cache(str(tmp_path / 'cache'))
    task = point_tasks(preset('TP'), 2000, [0])[0]
    runner = Runner(LocalExecutor(1), cache, progress=False)
    try:
        (res,) = runner.map([task])
        assert res['code'] == [code_name(load('TP'))]
        res['code'] = [code_name(load('ED'))]
        cache.put(task_key(task), res)
        with pytest.raises(ExecutorError, match='TP was computed by code .*ED_.* not TP_'):
            runner.map([task])
    finally:
        runner.close()


def test_each_compiled_code_family_sends_its_other_packs_once_its_first_is_done():
    """A cold numba cache compiles a family's kernels once: its first pack alone, the others
    after it (sent together, every worker that took one compiled the same kernels)."""
    import concurrent.futures as cf
    from arm_selforg.experiments.machinery.executor import compile_order, pack
    tasks = [t for v, seeds in (('ED', range(16)), ('TP', range(4)), ('ED', range(16, 20)))
             for t in point_tasks(preset(v), 1000, list(seeds))]
    packs = [[tasks[i] for i in p] for p in pack(tasks)]
    variants = [p[0]['params']['variant'] for p in packs]
    assert variants == ['ED', 'ED', 'ED', 'TP']          # ED: 8 + 8 + 4 seeds, TP: 4
    after = compile_order(packs)
    assert after == {0: [1, 2]}                          # TP's one pack waits for nothing

    class Pool:                                          # completes each pack at once
        def __init__(self):
            self.sent, self.futures = [], {}

        def submit(self, fn, job):
            i = next(k for k, p in enumerate(packs) if p is job)
            for lead, rest in after.items():             # a follower: its first is done
                if i in rest:
                    assert self.futures[lead].done()
            fut = cf.Future()
            fut.set_result([i])
            self.sent.append(i)
            self.futures[i] = fut
            return fut
    ex = LocalExecutor(2)
    ex._pool = pool = Pool()
    got = dict(ex.submit_all(packs, after))
    assert got == {i: [i] for i in range(4)}
    assert pool.sent == [0, 3, 1, 2]                     # every first pack before the rest
    ex._pool = None


def test_dask_cluster_gives_the_local_numbers(tmp_path):
    distributed = pytest.importorskip('distributed')
    # ED in two packs (16 seeds): the second is sent once the first is done (compile_order)
    tasks = [t for v, seeds in (('ED', range(16)), ('TP', [0, 1]))
             for t in point_tasks(preset(v), 20_000, list(seeds))]
    local = Runner(LocalExecutor(1), Cache(None), progress=False)
    try:
        ref = local.map(tasks)
    finally:
        local.close()
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  host='127.0.0.1', dashboard_address=None) as cluster:
        out = str(tmp_path / 'dask')
        summary = run_experiments(out, ['table'], quick=True, scale=0.05,
                                  scheduler=cluster.scheduler_address, progress=False,
                                  log=lambda s: None)
        assert summary['executor'] == 'dask' and summary['tasks_computed'] == 3
        from arm_selforg.experiments.machinery.executor import DaskExecutor
        dask = Runner(DaskExecutor(cluster.scheduler_address), Cache(None), progress=False)
        try:
            got = dask.map(tasks)
        finally:
            dask.close()
    for a, b in zip(ref, got):
        for ra, rb in zip(a['runs'], b['runs']):
            assert (ra['seed'], ra['p_close'], ra['episodes']) == \
                (rb['seed'], rb['p_close'], rb['episodes'])
            assert ra['p_new'] == rb['p_new'] or (np.isnan(ra['p_new']) and np.isnan(rb['p_new']))
    local_out = str(tmp_path / 'local')
    run_experiments(local_out, ['table'], quick=True, scale=0.05, workers=2, progress=False,
                    log=lambda s: None)
    assert read_csv(os.path.join(out, 'table.csv')) == \
        read_csv(os.path.join(local_out, 'table.csv'))


def test_task_key_changes_with_what_matters():
    t = point_tasks(preset('ED'), 1000, [0, 1])[0]
    k = task_key(t)
    assert task_key(dict(t)) == k
    assert task_key(point_tasks(preset('ED', U_m=18.0), 1000, [0, 1])[0]) != k
    assert task_key(point_tasks(preset('ED'), 1001, [0, 1])[0]) != k
    assert task_key(point_tasks(preset('ED'), 1000, [0, 2])[0]) != k


def test_geometric_score_and_helpers():
    res = compute({'params': preset('DT', f_0=-1.0).public(), 'steps': 20_000, 'seeds': [0],
                   'options': {'geometric': True, 'geo_every': 10}})
    g = res['runs'][0]['geo']
    assert 0.0 < g['p_close'] < 1.0
    assert sum(g['share']) == pytest.approx(g['p_close'], abs=0.02)
    assert max(g['bias_mean']) > 0.0          # the biases charged
    assert list(visits([0, 0, 1, 1, 0, 2])) == [0, 1, 0, 2]
    assert cyclic_fraction([0, 1, 2, 0, 1, 2]) == 1.0
    assert cyclic_fraction([0, 1, 0, 1, 0]) == 0.0
    assert outliers([0.40, 0.41, 0.42, 0.43, 0.90]) == [4]
    assert outliers([0.40, 0.41, 0.42, 0.43, 0.44]) == []


def test_return_map_period_finds_a_period_3_cycle_and_no_period_in_noise():
    """A section sequence repeating every 3 crossings (tiny jitter, seed 0) has period 3 and
    the sum of 3 intervals; a random one (seed 1) has none up to K_MAX."""
    rng = np.random.default_rng(0)
    base = rng.normal(size=(3, 5))
    state = np.tile(base, (40, 1)) + 1e-5 * rng.normal(size=(120, 5))
    gaps = np.tile([5.0, 6.0, 7.5], 40)
    per = return_map_period(np.cumsum(gaps), state)
    assert per['period_crossings'] == 3 and per['period_s'] == pytest.approx(18.5)
    assert per['intervals_s'] == pytest.approx([5.0, 6.0, 7.5])
    noise = return_map_period(np.arange(120.0), np.random.default_rng(1).normal(size=(120, 5)))
    assert noise['period_crossings'] is None and len(noise['errors']) == 10


def test_poincare_section_interpolates_upward_crossings():
    t = np.arange(0, 100, 0.05)
    columns = trace_columns(preset('ED').variant_module, 1)
    col = {c: i for i, c in enumerate(columns)}
    tr = np.zeros((len(t), len(columns)))
    tr[:, col['t']] = t
    tr[:, col['R_0']] = 0.5 + 0.5 * np.sin(2 * np.pi * t / 12.5)
    tr[:, col['v_alpha']] = t
    sec = poincare(tr, col, 'R_0', 0.5, 30.0, ('f0',))
    assert sec['t'] == pytest.approx(np.arange(37.5, 100, 12.5), abs=1e-4)
    assert sec['state'][:, 4] == pytest.approx(sec['t'], abs=1e-9)    # v_alpha = t, linear
    assert sec['names'][-1] == 'f0'


def test_cli_user_errors(tmp_path, capsys):
    assert main(['experiments', '--out', str(tmp_path), '--workers', '0']) == 2
    assert '--workers 0' in capsys.readouterr().err
    with pytest.raises(SystemExit) as exc:
        main(['experiments', '--only', 'nonsense'])
    assert exc.value.code == 2
    a_file = tmp_path / 'a_file'
    a_file.write_text('x')
    for opt in ('--out', '--cache'):
        assert main(['experiments', opt, str(a_file), '--only', 'table', '--quick']) == 2
        assert 'is not a folder' in capsys.readouterr().err
    assert main(['experiments', '--out', str(tmp_path / 'o'), '--scheduler', 'nonsense',
                 '--only', 'table', '--quick']) == 2
    assert '--scheduler nonsense' in capsys.readouterr().err
