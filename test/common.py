"""Helpers for tests: waiting on a steady clock; the controller's internals rows without ROS."""
import time


def wait_for(predicate, timeout: float = 10.0, period: float = 0.05):
    """Poll ``predicate`` until it returns a truthy value or ``timeout`` (s) passes."""
    deadline = time.monotonic() + timeout
    while True:
        value = predicate()
        if value or time.monotonic() > deadline:
            return value
        time.sleep(period)


def internals_stream(params, steps):
    """(data, label) per step, built as the controller builds them, from the core's stepper
    and object stream (no ROS)."""
    import numpy as np

    from arm_selforg.core.objects import ObjectStream
    from arm_selforg.core.stepper import Stepper
    from arm_selforg.graph import internals
    arm, objs = Stepper(params), ObjectStream(params)
    label = ','.join(internals.labels(arm.state_names, params.n_targets))
    out = []
    zero = np.zeros(params.n_targets)
    for k in range(steps):
        state = arm.state.copy()
        hand = arm.hand() + (0.0,) * (3 - arm.kind.DIM)
        obs = arm.advance(objs.tx, objs.ty, zero, zero)
        out.append((internals.encode(k * params.dt, k, obs.U, obs.f, obs.v_arm, params.E_t,
                                     params.v_tar_max, obs.nearest, state, obs.distances,
                                     f_limit=obs.f_limit, hand=hand),
                    label))
        objs.advance()
    return out
