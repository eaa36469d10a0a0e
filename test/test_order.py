"""Ordered and weighted sequences of the DT variant (b_sequence, b_shares): validation with one
line naming the parameter, the same bits on every path, the mechanism on resting objects."""
import math

import numpy as np
import pytest

from arm_selforg.cli import main
from arm_selforg.core.config import preset
from arm_selforg.core.engine import Ensemble, run
from arm_selforg.core.objects import ObjectStream
from arm_selforg.core.params import ParameterError
from arm_selforg.core.stepper import Stepper
from arm_selforg.experiments.machinery.tasks import compute
from arm_selforg.experiments.order import achieved_shares, forward_fraction, kl

ORDERED = dict(b_sequence='cyclic', b_shares=[0.5, 0.3, 0.2], b_max=0.8, tau_b_down=5.0)


@pytest.mark.parametrize('bad, word', [
    ({'b_shares': [0.5, 0.5]}, 'exactly n_targets = 3'),
    ({'b_shares': [0.5, 0.6, -0.1]}, 'each > 0'),
    ({'b_shares': [0.5, 0.3, 0.3]}, 'sum to 1'),
    ({'b_shares': [0.5, 0.3, 0.2], 'b_weights': [1.0, 1.0, 1.0]}, 'cannot be combined'),
    ({'b_shares': [0.9998, 0.0001, 0.0001]}, 'below dt'),
    ({'b_sequence': 'backwards'}, 'one of free, cyclic')])
def test_bad_order_parameters_are_one_line_naming_them(bad, word):
    with pytest.raises(ParameterError) as exc:
        preset('DT', **bad)
    msg = str(exc.value)
    assert word in msg and '\n' not in msg
    assert ('b_shares' if 'b_shares' in bad else 'b_sequence') in msg


def test_simulate_exits_2_on_impossible_shares(capsys):
    code = main(['simulate', '--variant', 'DT', '--set', 'b_shares=[0.7, 0.7, 0.1]',
                 '--steps', '100'])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2
    assert len(err) == 1 and "'b_shares'" in err[0] and 'sum to 1' in err[0]


def test_order_parameters_give_the_same_bits_in_both_loops_and_the_stepper():
    """The cyclic sequence with shares: the per-arm loop, the SIMD loop and the nodes' stepper
    (the controller's path) give the same biases and arm state, bit for bit."""
    p = preset('DT', seed=4, **ORDERED)
    plist = [p.replace(seed=s) for s in range(3)]
    ens = [Ensemble(plist, kernel=k) for k in ('reference', 'fast')]
    for e in ens:
        e.advance(4_000)
    for name in ('arm', 'bias', 'stats', 'tx'):
        assert np.array_equal(getattr(ens[0], name), getattr(ens[1], name)), name
    assert ens[0].bias.max() > 0.1          # the biases charged
    res = run(p, 3_000)
    arm, objects = Stepper(p), ObjectStream(p)
    for _ in range(3_000):
        arm.advance(objects.tx.copy(), objects.ty.copy(), objects.vx.copy(), objects.vy.copy())
        objects.advance()
    assert np.array_equal(arm.arm, res.final_arm)


TRIANGLE = [v for k in range(3) for v in (1.2 * math.cos(2 * math.pi * k / 3 + 0.3),
                                          1.2 * math.sin(2 * math.pi * k / 3 + 0.3))]


def resting(**kw):
    p = preset('DT', target_motion='fixed', target_positions=TRIANGLE, v_tar_max=0.1, **kw)
    return compute({'params': p.public(), 'steps': 150_000, 'seeds': [0],
                    'options': {'geometric': True, 'geo_every': 10}})['runs'][0]


def test_the_cyclic_sequence_visits_resting_objects_in_index_order():
    """Three resting objects on a triangle (r = 1.2 m), 1500 s, deterministic: the cyclic
    sequence (b_max 1.5 m, tau_b_down 5 s) goes 0 -> 1 -> 2 -> 0 at every change of object,
    at least 10 of them; prescribed shares there are met to KL < 0.05."""
    r = resting(b_sequence='cyclic', b_max=1.5, tau_b_down=5.0)
    changes = int(np.sum(np.diff(r['geo']['targets']) != 0))
    assert changes >= 10
    assert forward_fraction(r['geo']['targets'], 3) == 1.0
    s = [0.5, 0.3, 0.2]
    r = resting(b_sequence='cyclic', b_max=1.5, tau_b_down=5.0, b_shares=s)
    got = achieved_shares(r)
    assert forward_fraction(r['geo']['targets'], 3) == 1.0
    assert got[0] > got[1] > got[2]
    assert kl(s, got) < 0.05


def test_helpers():
    assert forward_fraction([0, 1, 2, 0, 1], 3) == 1.0
    assert forward_fraction([0, 2, 1, 0], 3) == 0.0
    assert forward_fraction([0, 0, 1, 1, 0], 3) == 0.5
    assert kl([0.5, 0.5], [0.5, 0.5]) == 0.0
    assert kl([0.5, 0.5], [1.0, 0.0]) == math.inf
    assert kl([0.5, 0.3, 0.2], [0.4, 0.4, 0.2]) == pytest.approx(
        0.5 * math.log(0.5 / 0.4) + 0.3 * math.log(0.3 / 0.4))
