"""The ``arms`` experiment (issue 21 item 10) at --quick on three of its arms: the paper's
planar arm, the same arm through the chain path (urdf/arm.urdf) and the UR5 (compiling every
robot's kernels for three variants would take minutes here; the others run the same code with
another URDF). Its files, its table and claims, and its numbers against the engine run
directly."""
import csv
import os

import numpy as np
import pytest

from arm_selforg.experiments import arms, run_experiments

SHOWN = (arms.PLANAR, arms.PLANAR_URDF, 'ur5')


@pytest.fixture(scope='module')
def quick(tmp_path_factory):
    out = str(tmp_path_factory.mktemp('arms'))
    mp = pytest.MonkeyPatch()
    mp.setattr(arms, 'ARMS', SHOWN)
    try:
        summary = run_experiments(out, ['arms'], quick=True, workers=2, progress=False,
                                  log=lambda s: None)
    finally:
        mp.undo()
    with open(os.path.join(out, 'arms.csv'), encoding='utf-8') as fh:
        rows = list(csv.DictReader(fh))
    return out, summary, rows


def test_every_arm_variant_and_time_step_has_its_runs(quick):
    out, summary, rows = quick
    got = {(r['arm'], r['variant'], float(r['dt'])) for r in rows}
    want = set()
    for a in SHOWN:
        for v in arms.VARIANTS:
            dt = arms.arm_params(a, v).dt
            want |= {(a, v, dt), (a, v, dt / 2)}
    assert got == want
    assert len(rows) == 2 * len(want)                 # --quick: 2 seeds
    for r in rows:
        assert abs(float(r['dt']) * int(r['steps']) - arms.RUN_S[1]) < 1e-6   # same time
        assert 0.0 <= float(r['limit_share']) <= 1.0
        if r['arm'] == arms.PLANAR:
            assert float(r['limit_share']) == 0.0     # the paper's arm has no limits
    import imageio.v2 as imageio
    img = imageio.imread(os.path.join(out, 'arms.png'))
    assert img.shape[0] > 300 and img.shape[1] > 500 and img[..., :3].std() > 10


def test_its_numbers_are_the_engines(quick):
    """The CSV's ED runs on the planar arm and the UR5 at the preset's dt are what the engine
    gives for the same parameters and seeds."""
    from arm_selforg.core.engine import run
    _, _, rows = quick
    for a in (arms.PLANAR, 'ur5'):
        prm = arms.arm_params(a, 'ED')
        for r in rows:
            if r['arm'] == a and r['variant'] == 'ED' and float(r['dt']) == prm.dt:
                res = run(prm.replace(seed=int(r['seed'])), int(r['steps']))
                assert float(r['p_close']) == pytest.approx(res.p_close, abs=1e-6)
                assert int(r['episodes']) == res.n_episodes
                assert float(r['limit_share']) == pytest.approx(res.limit_share, abs=1e-6)


def test_the_report_has_the_table_and_claims(quick):
    out, _, _ = quick
    report = open(os.path.join(out, 'REPORT.md'), encoding='utf-8').read()
    section = report.split('## Any serial arm')[1]
    rows = [r for r in section.splitlines() if r.startswith('| ') and
            r.split('|')[2].strip() in arms.VARIANTS]
    assert len(rows) == len(SHOWN) * len(arms.VARIANTS)
    assert 'UR5: follows and switches' in section
    assert "through the chain path against the planar path" in section
    assert 'from dt to dt / 2' in section


def test_the_papers_arm_is_the_same_through_the_chain_path(quick):
    """planar and planar-urdf run the same trajectory to 1e-9 over 10^3 steps (test_arms);
    over 200 s chaos separates them, so their P_close agree in distribution only: here within
    0.3 (2 seeds x 200 s; seed spread of the planar arm's P_close about 0.1)."""
    _, _, rows = quick
    for v in arms.VARIANTS:
        dt = arms.arm_params(arms.PLANAR, v).dt
        pc = {a: np.mean([float(r['p_close']) for r in rows if r['arm'] == a and
                          r['variant'] == v and float(r['dt']) == dt])
              for a in (arms.PLANAR, arms.PLANAR_URDF)}
        assert abs(pc[arms.PLANAR] - pc[arms.PLANAR_URDF]) < 0.3, (v, pc)
