"""analyze: the numbers of the metrics logic on the recorded internals, JSON keys as
``simulate --json``, and the figures."""
import json
import math

from arm_selforg.bag import BagReader
from arm_selforg.bag.analysis import analyze
from arm_selforg.cli import main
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
