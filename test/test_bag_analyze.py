"""analyze: the numbers of the metrics logic on the recorded internals, JSON keys as
``simulate --json``, and the figures."""
import json
import math

from arm_selforg.bag import BagReader
from arm_selforg.analysis import analyze
from arm_selforg.cli import main
from arm_selforg.core.config import as_parameter_file, preset
from arm_selforg.graph.monitor import monitor_rows

from bag_helpers import LABELS, synthetic_internals, write_internals_bag


def test_analyze_equals_the_monitor_of_the_metrics_node(tmp_path):
    rows = synthetic_internals(4000, seed=3)
    bag = tmp_path / 'run'
    write_internals_bag(str(bag), rows, compression='lz4')
    want = monitor_rows([(r, LABELS) for r in rows])
    got = analyze(BagReader(str(bag)), keep_series=False)
    for key in ('steps', 'following_steps', 'p_close', 'episodes', 'missed_steps'):
        assert got[key] == want[key], key
    assert got['p_new'] == want['p_new'] or (math.isnan(got['p_new']) and
                                             math.isnan(want['p_new']))
    assert got['episodes'] > 5 and 0.2 < got['p_close'] < 0.8
    assert len(got['episode_list']) == got['episodes']


def test_analyze_command_json_and_plots(tmp_path):
    bag = tmp_path / 'run'
    write_internals_bag(str(bag), synthetic_internals(2000), compression='zstd')
    out = tmp_path / 'a.json'
    plots = tmp_path / 'plots'
    assert main(['analyze', str(bag), '--json', str(out), '--plots', str(plots)]) == 0
    doc = json.loads(out.read_text())
    assert {'p_close', 'p_new', 'episodes'} <= set(doc)
    assert isinstance(doc['episodes'], int) and doc['steps'] == 2000
    for name in ('fig3_timeseries.png', 'fig2_rho_R.png'):
        data = (plots / name).read_bytes()
        assert data[:8] == b'\x89PNG\r\n\x1a\n' and len(data) > 10_000


def test_analyze_says_why_rows_are_rejected_and_reports_the_stored_variant(tmp_path, capsys):
    old = tmp_path / 'old'       # the row layout before the thresholds came with each row
    write_internals_bag(str(old), [[0.01 * k, k, 5.0, 0.1, 0.2, 1.0, 2.0, 0] for k in range(50)],
                        label='t,step,U,f,v_arm,d0,d1,nearest')
    assert main(['analyze', str(old)]) == 2
    err = capsys.readouterr().err
    assert '50 internals rows rejected' in err and 'no usable message' in err
    assert "internals label 't,step,U,f,v_arm,d0,d1,nearest'" in err      # the reason
    new = tmp_path / 'new'
    stored = as_parameter_file(preset('TP').public())
    write_internals_bag(str(new), synthetic_internals(500),
                        custom_data={'arm_selforg.params': stored})
    out = tmp_path / 'a.json'
    assert main(['analyze', str(new), '--json', str(out)]) == 0
    doc = json.loads(out.read_text())
    assert doc['variant'] == 'TP' and doc['params_file'] == stored and doc['rejected'] == 0
