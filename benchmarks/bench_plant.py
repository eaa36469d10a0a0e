"""The physical arm's speed: control steps per second of the headless seam loop
(arm_selforg.plant.loop.run_plant: the model's step, then one 10 ms period of MuJoCo at the
default 1 ms physics step), one arm, and several arms in parallel processes, against the
kinematic engine's single arm measured in the same run.

    .venv/bin/python benchmarks/bench_plant.py [--steps 20000] [--arms 4]
"""
from __future__ import annotations

import argparse
import os
import statistics
import sys
import time
from concurrent.futures import ProcessPoolExecutor

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

from arm_selforg.core.config import preset  # noqa: E402
from arm_selforg.core.engine import run  # noqa: E402
from arm_selforg.graph.parameters import HEADLESS_SETTINGS  # noqa: E402
from arm_selforg.plant.loop import run_plant  # noqa: E402
from arm_selforg.plant.mujoco_arm import PlantConfig  # noqa: E402


def plant_rate(seed: int, steps: int) -> float:
    cfg = PlantConfig.from_settings({k: s.default for k, s in HEADLESS_SETTINGS.items()})
    run_plant(preset('ED', seed=seed), cfg, 200)            # warm-up: compile, load MuJoCo
    return run_plant(preset('ED', seed=seed), cfg, steps)['steps_per_s']


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    ap.add_argument('--steps', type=int, default=20_000)
    ap.add_argument('--arms', type=int, default=os.cpu_count() or 2)
    ap.add_argument('--repeats', type=int, default=3)
    a = ap.parse_args(argv)
    print(f'os.cpu_count() = {os.cpu_count()}, load average {os.getloadavg()[0]:.1f}')
    single = [plant_rate(0, a.steps) for _ in range(a.repeats)]
    run(preset('ED'), 1000)
    kin = []
    for _ in range(a.repeats):
        t0 = time.perf_counter()
        run(preset('ED'), 200 * a.steps)
        kin.append(200 * a.steps / (time.perf_counter() - t0))
    with ProcessPoolExecutor(a.arms) as pool:
        t0 = time.perf_counter()
        rates = list(pool.map(plant_rate, range(a.arms), [a.steps] * a.arms))
        wall = time.perf_counter() - t0
    print(f'single arm, MuJoCo plant: {statistics.median(single):.3g} steps/s '
          f'(median of {a.repeats})')
    print(f'single arm, kinematic engine: {statistics.median(kin):.3g} steps/s '
          f'(ratio {statistics.median(kin) / statistics.median(single):.0f}x)')
    print(f'{a.arms} arms in {a.arms} processes: {sum(rates):.3g} steps/s together '
          f'({a.arms * (a.steps + 200) / wall:.3g} incl. start-up, {wall:.1f} s wall)')
    return 0


if __name__ == '__main__':
    sys.exit(main())
