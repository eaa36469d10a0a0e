"""Compiled kernels from one cache compute each variant's own equations, in any process order.

Issue 19: numba names a compiled closure by its module, qualified name, argument types and a
per-process counter, so the block-loop helpers that ``kernels.build`` makes for two variants
got one symbol when two processes' counters coincided; loaded into one process from the
cache, the second variant then called the first one's helpers (its equations). Here a fresh
cache is filled by separate processes, one variant each, with numba's counter giving every
function the same number (the coincidence made certain); then every order of the variants runs
in one process, from the cache, and must give each variant's bits as computed alone; and the
check of ``arm_selforg cache --check`` finds no symbol defined from two sources. The control
compiles the helpers under their names before the fix and shows both checks fail.

The probes compile the right-hand side at one state (``kernels.evaluate``: the variant's
equations through the helpers of its one-arm family, 12-14 s a process here) rather than the
block loop (``fast_serial``, 41 s): every closure of a family is named the same way, and with
the names before the fix the control fails with either entry (measured 2026-12-24: ED then TP
in one process gave TP wrong, TP then ED gave ED wrong, for both).
"""
import itertools
import json
import os
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor

import pytest

from arm_selforg.core import jitcache

PROBE = os.path.join(os.path.dirname(os.path.abspath(__file__)), 'cache_probe.py')
VARIANTS = ('ED', 'TP', 'AT', 'DT')

pytestmark = pytest.mark.slow


def _probe(cache: str, *args) -> dict:
    env = dict(os.environ, NUMBA_CACHE_DIR=cache)
    env.pop('NUMBA_DISABLE_JIT', None)
    res = subprocess.run([sys.executable, PROBE, *args], env=env, capture_output=True,
                         text=True, timeout=900)
    assert res.returncode == 0, res.stderr[-3000:]
    return json.loads(res.stdout.strip().splitlines()[-1])


def _fill(cache: str, names, *flags) -> dict:
    """Each variant compiled alone in its own process (two at a time): name -> bits."""
    with ThreadPoolExecutor(2) as pool:
        outs = list(pool.map(lambda v: _probe(cache, 'fill', 'rhs', v, *flags), names))
    assert all(o['cache_misses'] == 1 for o in outs), 'each fill compiles its kernel'
    return {k: v for o in outs for k, v in o['results'].items()}


def _orders(cache: str, orders) -> list[dict]:
    with ThreadPoolExecutor(2) as pool:
        return list(pool.map(lambda o: _probe(cache, 'run', 'rhs', *o), orders))


def _folders(cache: str) -> list[str]:
    """The folders of the cache that hold files (numba keeps a function's cache by the folder
    of its source: core, core/arms, core/variants)."""
    return sorted(os.path.join(cache, d) for d in os.listdir(cache)
                  if os.listdir(os.path.join(cache, d)))


@pytest.fixture(scope='module')
def filled(tmp_path_factory):
    cache = str(tmp_path_factory.mktemp('numba_cache'))
    return cache, _fill(cache, VARIANTS)


def test_every_order_of_the_variants_in_one_process_gives_each_alone_bits(filled):
    """A process that loads two variants whose code shares a symbol gives the later one the
    earlier one's code (test_the_helpers_named_as_before_the_fix_fail_both_checks): so every
    ordered pair of variants is loaded, and each variant first once. The rotations of
    VARIANTS do both (4 processes; every permutation, 24, adds no pair)."""
    cache, alone = filled
    assert len(set(map(tuple, alone.values()))) == len(VARIANTS), 'a swap must show'
    orders = [VARIANTS[k:] + VARIANTS[:k] for k in range(len(VARIANTS))]
    assert {(a, b) for o in orders for i, a in enumerate(o) for b in o[i + 1:]} == \
        set(itertools.permutations(VARIANTS, 2))
    for order, out in zip(orders, _orders(cache, orders)):
        assert out['cache_misses'] == 0 and out['cache_hits'] == len(VARIANTS), \
            f'{order}: every kernel must come from the cache'
        wrong = [v for v in order if out['results'][v] != alone[v]]
        assert not wrong, f'order {order}: {wrong} differ from the variant run alone'


def test_no_symbol_of_the_filled_cache_is_defined_from_two_sources(filled):
    cache, _ = filled
    folders = _folders(cache)
    libs = jitcache.libraries(*folders)
    closures = {lib.key for lib in libs for s in lib.symbols if jitcache.from_template(s)}
    assert len(closures) == len(VARIANTS), 'each variant\'s library holds its closures'
    assert jitcache.conflicts(*folders) == {}


def test_the_check_counts_our_closures_and_not_numbas():
    """numba's own closures (np.zeros's implementation, in every family's step entry) are
    named by the argument types their symbol carries: one code under any key, so no conflict
    (a fresh clone's test run left one under two keys, and the check failed on it)."""
    ours = ('_ZN11arm_selforg4core7kernels6_build12_3clocals_3e6blocks12_3clocals_3e'
            '42rates_block__AT_planar_w1_8d31730bd97f995dB3v22')
    numbas = ('_ZN5numba2np8arrayobj11ol_np_zeros12_3clocals_3e4implB3v16B54c8tJTIeFIjxB2'
              'IKSgI4CrvQCk0Z4yRYcWsBAw4hWqFpgsIBZmgA_3dE8UniTupleIxLi2EE')
    assert jitcache.symbol_path(ours)[-1] == 'rates_block__AT_planar_w1_8d31730bd97f995d'
    assert jitcache.symbol_path(numbas)[:4] == ('numba', 'np', 'arrayobj', 'ol_np_zeros')
    assert jitcache.from_template(ours) and not jitcache.from_template(numbas)


def test_the_helpers_named_as_before_the_fix_fail_both_checks(tmp_path):
    cache = str(tmp_path / 'numba_cache')
    alone = _fill(cache, ('ED', 'TP'), '--unnamed')
    assert jitcache.conflicts(*_folders(cache)), 'the check must see the shared symbols'
    wrong = []
    for order, out in zip([('ED', 'TP'), ('TP', 'ED')],
                          _orders(cache, [('ED', 'TP'), ('TP', 'ED')])):
        wrong += [(order, v) for v in order if out['results'][v] != alone[v]]
    assert (('ED', 'TP'), 'TP') in wrong and (('TP', 'ED'), 'ED') in wrong, wrong


def test_robots_and_variants_from_one_cache_keep_their_own_code(tmp_path):
    """Issue 21 item 9: a chain's kernels are named by its content (core/arms/chain.py), so
    UR5 ED, UR5 TP and Panda ED, compiled in three processes whose counters coincide, share no
    symbol, and one process that loads all three from the cache, in either order, gives each
    the bits it had alone (the right-hand side at one state: a cheap compile)."""
    cache = str(tmp_path / 'numba_cache')
    names = ('ED@ur5', 'TP@ur5', 'ED@panda')
    with ThreadPoolExecutor(2) as pool:
        outs = list(pool.map(lambda v: _probe(cache, 'fill', 'rhs', v), names))
    alone = {k: v for o in outs for k, v in o['results'].items()}
    assert len(set(map(tuple, alone.values()))) == 3
    assert jitcache.conflicts(*_folders(cache)) == {}
    for order in (names, names[::-1]):
        out = _probe(cache, 'run', 'rhs', *order)
        assert out['cache_misses'] == 0 and out['cache_hits'] == len(names), order
        assert {v: out['results'][v] for v in order} == {v: alone[v] for v in order}, order


def test_a_compiled_closure_without_a_family_is_refused():
    from arm_selforg.core import jit

    def make():
        def inner(x):
            return x + 1.0
        return inner
    with pytest.raises(TypeError, match='needs a jit.Family'):
        jit.helper(make())
    named = jit.Family('X', 'some key').helper(make())
    assert named.py_func.__qualname__.endswith('__X_' + jit.digest('some key'))
    assert named(1.0) == 2.0


def test_the_cache_command_checks_and_clears(filled, tmp_path):
    cache, _ = filled
    copy = tmp_path / 'copy'
    copy.mkdir()
    subs = []
    for folder in _folders(cache):
        sub = copy / os.path.basename(folder)
        sub.mkdir()
        for name in os.listdir(folder):
            with open(os.path.join(folder, name), 'rb') as src, open(sub / name, 'wb') as dst:
                dst.write(src.read())
        (sub / 'keep.txt').write_text('not ours')
        subs.append(sub)
    assert len(subs) > 1, 'the equations of core/variants are cached in their own folder'
    env = dict(os.environ, NUMBA_CACHE_DIR=str(copy))
    cmd = [sys.executable, '-m', 'arm_selforg', 'cache']
    res = subprocess.run(cmd + ['--check'], env=env, capture_output=True, text=True)
    assert res.returncode == 0, res.stdout + res.stderr
    n_libraries = sum(name.endswith('.nbc') for sub in subs for name in os.listdir(sub))
    assert f'{n_libraries} libraries' in res.stdout and 'check: 0 conflicting' in res.stdout
    res = subprocess.run(cmd + ['--clear'], env=env, capture_output=True, text=True)
    assert res.returncode == 0 and 'cleared:' in res.stdout
    assert all(sorted(os.listdir(sub)) == ['keep.txt'] for sub in subs)


def test_the_compile_log_names_what_a_cold_process_compiles_and_a_warm_one_does_not(tmp_path):
    """ARM_SELFORG_COMPILE_LOG: a process with an empty cache logs each entry it compiles
    (depth 0, its seconds, the test it compiled for); a second one on the filled cache loads
    them and logs nothing, the equation called from Python (``sqrt``, cached on disk as the
    entries are) too."""
    log = tmp_path / 'compile.log'
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path / 'cache'),
               ARM_SELFORG_COMPILE_LOG=str(log))
    env.pop('NUMBA_DISABLE_JIT', None)
    code = ('from arm_selforg.core.mathfn import flush_subnormals_on, restore, sqrt\n'
            'restore(flush_subnormals_on())\n'
            'assert sqrt(2.25) == 1.5\n')
    for _ in range(2):
        res = subprocess.run([sys.executable, '-c', code], env=env, capture_output=True,
                             text=True, timeout=300)
        assert res.returncode == 0, res.stderr[-3000:]
    rows = [line.split('\t') for line in log.read_text().splitlines()]
    top = {r[4]: float(r[2]) for r in rows if r[3] == '0'}
    assert set(top) == {'flush_subnormals_on', 'restore', 'sqrt'}, rows
    assert all(s > 0 for s in top.values())
    assert len({r[1] for r in rows}) == 1, 'the second process compiled nothing'
    here = os.environ['PYTEST_CURRENT_TEST'].rsplit(' ', 1)[0]      # this test, by its id
    assert {r[6] for r in rows} == {here}, rows


def test_cache_warm_compiles_what_a_node_needs_and_a_second_run_compiles_nothing(tmp_path):
    """``arm_selforg cache --warm`` (scripts/setup.sh runs it): on an empty cache it compiles
    the controller's step, the targets' motion and the metrics' criterion of a configuration;
    a second process then compiles nothing (the compile log, not the command's own report,
    says so). Options of --warm without it are one clear error."""
    log = tmp_path / 'compile.log'
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path / 'cache'),
               ARM_SELFORG_COMPILE_LOG=str(log))
    env.pop('NUMBA_DISABLE_JIT', None)
    cmd = [sys.executable, '-m', 'arm_selforg', 'cache']
    outs = []
    for _ in range(2):
        res = subprocess.run(cmd + ['--warm', '--variant', 'ED'], env=env, capture_output=True,
                             text=True, timeout=600)
        assert res.returncode == 0, res.stderr[-3000:]
        outs.append([line for line in res.stdout.splitlines() if line.startswith('warm: ED_')])
    pieces = ('controller step', 'targets motion', 'metrics criterion')
    assert [line.split(': ')[2] for line in outs[0]] == list(pieces), outs
    assert 'compiled' in outs[0][0] and 'functions' in outs[0][0], outs
    assert all('nothing to compile' in line for line in outs[1]) and len(outs[1]) == 3, outs
    rows = [line.split('\t') for line in log.read_text().splitlines()]
    assert len({r[1] for r in rows}) == 1, 'the second process compiled nothing'
    assert any(r[3] == '0' and '.step__ED_planar_' in r[4] for r in rows), rows
    res = subprocess.run(cmd + ['--variant', 'ED'], env=env, capture_output=True, text=True)
    assert res.returncode == 2 and '--config, --variant and --set go with --warm' in res.stderr


def test_cache_warm_engine_runs_the_engines_three_loops():
    """``--warm engine``: the per-arm loop and the block loops of one thread and of all cores,
    each run once (compiled here or loaded: test_core_kernels compiles the same ones); a
    second warm-up in the process has nothing left to compile."""
    from arm_selforg.commands.cache import warm
    from arm_selforg.core import arms, config
    from arm_selforg.core.kernels import build
    params = config.preset('ED')
    labels = [label for label, _, _ in warm(params, 'engine')]
    assert labels == ['per-arm loop', 'block loop', 'block loop, all cores']
    kernels = build(params.variant_module, arms.of(params))
    assert all(k.signatures for k in (kernels.reference, kernels.fast_serial, kernels.fast))
    assert [compiled for _, _, compiled in warm(params, 'engine')] == [0, 0, 0]


def test_processes_that_want_one_entry_at_once_compile_it_once(tmp_path):
    """An entry's compile holds its lock file (core/jit.py: _compiled_once): two processes
    started together on an empty cache both want ED's right-hand side; one compiles it, the
    other waits and loads it from the cache, and both give the same bits."""
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path / 'cache'))
    env.pop('NUMBA_DISABLE_JIT', None)
    procs = [subprocess.Popen([sys.executable, PROBE, 'run', 'rhs', 'ED'], env=env,
                              stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
             for _ in range(2)]
    outs = []
    for p in procs:
        out, err = p.communicate(timeout=900)
        assert p.returncode == 0, err[-3000:]
        outs.append(json.loads(out.strip().splitlines()[-1]))
    assert sorted(o['cache_misses'] for o in outs) == [0, 1], outs
    assert outs[0]['results'] == outs[1]['results']
