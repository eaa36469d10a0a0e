"""One arm advanced one step at a time, for the controller node (no ROS).

Each :meth:`Stepper.advance` is one call of the variant's compiled ``step`` entry
(:mod:`.kernels`), the same equations as the engine's loops: a lockstep run through the
graph gives the engine's numbers bit for bit.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import arms
from .integrators import INTEGRATOR_CODE
from .kernels import STEP_OBS, build
from .params import Params, kernel_vector
from .stability import limit_of


@dataclass(frozen=True)
class Observables:
    """What Eq. (9) and the internals topic need, at the start of a step."""

    U: float            # potential (J)
    f: float            # dissipation (1/s)
    v_arm: float        # hand speed (m/s)
    nearest: int        # object nearest to the hand
    following: bool     # Eq. (9)
    distances: tuple    # R_i (m)
    f_limit: float      # the scheme's stability limit of f (1/s), .stability
    hand: tuple         # the hand (m), as :meth:`Stepper.hand` before the step
    joint_speeds: tuple  # dq/dt (rad/s), as :meth:`Stepper.joint_speeds` before the step

    @property
    def runaway(self) -> bool:
        """f is below the scheme's stability limit (:mod:`.stability`)."""
        return self.f < self.f_limit


class Stepper:
    """State of one arm (angles, velocities, the variant's state, the biases) and its step."""

    def __init__(self, params: Params):
        n = params.n_targets
        variant = params.variant_module
        self.kind = arms.of(params)
        q0, v0 = self.kind.initial(params)
        self.arm = np.array(list(q0) + list(v0), dtype=float)
        """The joint positions then velocities (rad, rad/s)."""
        self.state = np.array(variant.initial_state(params), dtype=float)
        self.bias = np.zeros(n)
        self._obs = np.zeros(STEP_OBS + self.kind.DIM + self.kind.NQ)
        self.limit_steps = 0
        """Steps that started in a limit's zone (core/arms: the kind's contact)."""
        self._R = np.zeros(n)
        self.step = 0
        self.set_params(params)

    def set_params(self, params: Params) -> None:
        """Take changed parameters from the next step on (variant and n_targets fixed)."""
        self.params = params
        self._kernels = build(params.variant_module, self.kind)
        self._p = np.array(kernel_vector(params))
        self._method = INTEGRATOR_CODE[params.integrator]
        self._weights = np.array(params.variant_module.weights(params), dtype=float)
        self._block = np.zeros(self._kernels.step_size)
        self.f_limit = limit_of(params)

    def warm_up(self) -> None:
        """Compile (or load from the cache) the step now, on a throw-away copy of the state
        (compiled on first call: a real-time node counted that as a stall and skipped about
        100 steps). A node must not spend its first step's time compiling."""
        copy = Stepper(self.params)
        n = self.params.n_targets
        copy.advance(np.zeros(n), np.zeros(n), np.zeros(n), np.zeros(n))

    def trial(self, params: Params, steps: int, tx, ty, vx, vy) -> int | None:
        """Step a copy of this arm ``steps`` times with ``params``, the objects held at (tx, ty)
        (moving with (vx, vy) for RK4): the first step that gives non-finite numbers, or None.
        The controller refuses a parameter change that would stall the arm so; this arm is
        not touched."""
        copy = Stepper(params)
        copy.arm[:], copy.state[:], copy.bias[:] = self.arm, self.state, self.bias
        copy.step = self.step
        for k in range(steps):
            if copy.advance(tx, ty, vx, vy) is None:
                return k
        return None

    @property
    def state_names(self) -> tuple[str, ...]:
        return self.params.variant_module.state_names

    def joint_speeds(self) -> tuple[float, ...]:
        """dq/dt of each joint (rad/s), Eq. (5) as the arm kind keeps it (its limits too)."""
        kind, nq = self.kind, self.kind.NQ
        rates = kind.rates(tuple(self.arm[:nq]), tuple(self.arm[nq:2 * nq]), 0.0,
                           (0.0,) * nq, kind.kinematics(tuple(self.arm[:nq]), self._tuple()),
                           self._tuple())
        return tuple(float(r) for r in rates[:nq])

    def hand(self) -> tuple[float, ...]:
        """The hand position (m), the arm kind's kinematics (Eqs. (1)-(2) for the paper's)."""
        kind = self.kind
        r = kind.kinematics(tuple(self.arm[:kind.NQ]), self._tuple())
        return tuple(float(v) for v in r[:kind.DIM])

    def _tuple(self):
        return self._kernels.parameters(*self._p)

    def advance(self, tx, ty, vx, vy) -> Observables | None:
        """One step with the objects at (tx, ty) moving with (vx, vy) (m, m/s; RK4 uses the
        velocity). Returns the observables at its start, or None when the step would leave
        non-finite numbers (the state is then kept: the compiled step checks and keeps it)."""
        ok = self._kernels.step(self._p, self._method, self.arm, self.state, _floats(tx),
                                _floats(ty), _floats(vx), _floats(vy), self.bias, self._weights,
                                self._block, self._obs, self._R, self.step)
        if not ok:
            return None
        self.step += 1
        obs, hand_at = self._obs.tolist(), STEP_OBS + self.kind.DIM
        U, f, v_arm, nearest, follow, contact = obs[:STEP_OBS]
        self.limit_steps += int(contact)
        return Observables(U, f, v_arm, int(nearest), bool(follow), tuple(self._R.tolist()),
                           self.f_limit, tuple(obs[STEP_OBS:hand_at]), tuple(obs[hand_at:]))


def _floats(x) -> np.ndarray:
    """``x`` as a contiguous float64 array (itself when it is one)."""
    return np.ascontiguousarray(x, dtype=np.float64)
