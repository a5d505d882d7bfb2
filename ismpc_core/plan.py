"""Footstep plan: candidate footsteps and their timing (paper Sect. II, III).

Step ``n`` (1-based, as in the paper's "the fourth step") starts at ``t_s^n``
with a double support of ``T_ds^n`` seconds, during which the ZMP moves from the
previous support foot to the *stance* foot of the step; then a single support
of ``T_ss^n`` seconds on the stance foot, while the *swing* foot travels to the
step's target (the candidate footstep ``hat f``). The first step's double
support moves the ZMP from the midpoint of the initial feet; after the last
step a final double support of ``T_ds`` brings it to the midpoint of the last
two footsteps, where it stays.

Footstep positions are kept as one vector per axis,
``p = [left_init, right_init, target_1, ..., target_N]`` [m]; the ZMP-centre
anchors ``a_m`` are fixed linear combinations ``a = W p`` of it, so that every
constraint of the MPC stays linear in the footsteps.
"""

from __future__ import annotations

import bisect
from dataclasses import dataclass
from typing import Iterable, Literal, Sequence

import numpy as np

from .params import ISMPCParams
from .zmp_constraint import AnchorRows

Foot = Literal["left", "right"]
_EPS_T = 1e-9  # s, tolerance of time comparisons (times are multiples of delta)


def other_foot(foot: Foot) -> Foot:
    return "right" if foot == "left" else "left"


@dataclass(frozen=True)
class Step:
    """One step of the plan (times in s, positions in m, yaw in rad)."""

    swing_foot: Foot
    target: tuple[float, float]
    yaw: float
    t_start: float
    T_ds: float
    T_ss: float

    @property
    def t_ss_start(self) -> float:
        return self.t_start + self.T_ds

    @property
    def t_end(self) -> float:
        return self.t_start + self.T_ds + self.T_ss

    @property
    def stance_foot(self) -> Foot:
        return other_foot(self.swing_foot)


def _check_xy(name: str, v: Sequence[float]) -> tuple[float, float]:
    a = np.asarray(v, dtype=float).reshape(-1)
    if a.shape != (2,) or not np.all(np.isfinite(a)):
        raise ValueError(f"{name}: expected two finite numbers (x, y) in metres, got {v!r}")
    return float(a[0]), float(a[1])


class FootstepPlan:
    """Candidate footsteps with timing, plus the linear maps the MPC needs."""

    def __init__(
        self,
        steps: Sequence[Step],
        left_foot: Sequence[float],
        right_foot: Sequence[float],
        final_ds: float,
    ) -> None:
        self.left_foot = _check_xy("left_foot", left_foot)
        self.right_foot = _check_xy("right_foot", right_foot)
        self.steps: tuple[Step, ...] = tuple(steps)
        self.final_ds = float(final_ds)
        for i, s in enumerate(self.steps):
            if s.swing_foot not in ("left", "right"):
                raise ValueError(f"step {i + 1}: swing_foot must be 'left' or 'right', got {s.swing_foot!r}")
            if i and s.swing_foot == self.steps[i - 1].swing_foot:
                raise ValueError(f"step {i + 1}: feet must alternate (two {s.swing_foot} swings in a row)")
            if i and abs(s.t_start - self.steps[i - 1].t_end) > 1e-9:
                raise ValueError(f"step {i + 1}: t_start must equal the previous step's end")
        self._build_indices()

    # -- constructors ------------------------------------------------------
    @classmethod
    def from_footsteps(
        cls,
        params: ISMPCParams,
        footsteps: Iterable[Sequence],
        left_foot: Sequence[float],
        right_foot: Sequence[float],
    ) -> "FootstepPlan":
        """Plan from explicit footsteps ``(x, y, foot)`` or ``(x, y, yaw, foot)``.

        ``foot`` is the foot that lands there ("left"/"right"); feet must
        alternate. Timing comes from ``params`` (the first step's double support
        lasts ``initial_double_support_duration``).
        """
        steps: list[Step] = []
        t = 0.0
        for i, fs in enumerate(footsteps):
            fs = tuple(fs)
            if len(fs) == 3:
                x, y, foot = fs
                yaw = 0.0
            elif len(fs) == 4:
                x, y, yaw, foot = fs
            else:
                raise ValueError(f"footstep {i + 1}: expected (x, y, foot) or (x, y, yaw, foot), got {fs!r}")
            if foot not in ("left", "right"):
                raise ValueError(f"footstep {i + 1}: foot must be 'left' or 'right', got {foot!r}")
            tx, ty = _check_xy(f"footstep {i + 1}", (x, y))
            if not np.isfinite(float(yaw)):
                raise ValueError(f"footstep {i + 1}: yaw must be finite")
            T_ds = params.initial_double_support_duration if i == 0 else params.double_support_duration
            T_ss = params.single_support_duration
            steps.append(Step(foot, (tx, ty), float(yaw), t, T_ds, T_ss))
            t += T_ds + T_ss
        return cls(steps, left_foot, right_foot, params.double_support_duration)

    @classmethod
    def from_walk(
        cls,
        params: ISMPCParams,
        stride_x: float = 0.2,
        stride_y: float = 0.0,
        n_steps: int = 12,
        first_swing: Foot = "right",
        left_foot: Sequence[float] | None = None,
        right_foot: Sequence[float] | None = None,
    ) -> "FootstepPlan":
        """Straight walk: each target is the stance foot + (stride_x, -+ell + stride_y)."""
        if not isinstance(n_steps, (int, np.integer)) or n_steps < 0:
            raise ValueError(f"n_steps: must be an integer >= 0, got {n_steps!r}")
        if first_swing not in ("left", "right"):
            raise ValueError(f"first_swing: must be 'left' or 'right', got {first_swing!r}")
        for name, v in (("stride_x", stride_x), ("stride_y", stride_y)):
            if not np.isfinite(v):
                raise ValueError(f"{name}: must be finite, got {v!r}")
        ell = params.lateral_displacement
        lf = _check_xy("left_foot", left_foot if left_foot is not None else (0.0, ell / 2))
        rf = _check_xy("right_foot", right_foot if right_foot is not None else (0.0, -ell / 2))
        pos = {"left": lf, "right": rf}
        swing: Foot = first_swing
        footsteps = []
        for _ in range(int(n_steps)):
            sx, sy = pos[other_foot(swing)]
            side = -1.0 if swing == "right" else 1.0
            target = (sx + stride_x, sy + side * ell + stride_y)
            footsteps.append((target[0], target[1], swing))
            pos[swing] = target
            swing = other_foot(swing)
        return cls.from_footsteps(params, footsteps, lf, rf)

    # -- index bookkeeping -------------------------------------------------
    def _build_indices(self) -> None:
        """Indices into p of each step's stance foot and of its swing foot's start."""
        last = {"left": 0, "right": 1}
        self.stance_index: list[int] = []
        self.swing_start_index: list[int] = []
        for n, s in enumerate(self.steps):
            self.stance_index.append(last[s.stance_foot])
            self.swing_start_index.append(last[s.swing_foot])
            last[s.swing_foot] = 2 + n
        self.final_index = dict(last)
        N = len(self.steps)
        n_p = 2 + N
        # anchors: a_0 = feet midpoint, a_n = stance of step n, a_{N+1} = final midpoint; kept row by
        # row (the dense W of a long plan would not fit in memory: 80 GB for 100,000 steps)
        mid, half = np.array([0, 1]), np.array([0.5, 0.5])
        one = np.array([1.0])
        indices = [mid] + [np.array([i]) for i in self.stance_index]
        values = [half] + [one] * N
        if N:
            indices.append(np.array([last["left"], last["right"]]))
            values.append(half)
        else:
            indices.append(mid)
            values.append(half)
        self.anchor_rows = AnchorRows(tuple(indices), tuple(values), n_p)
        self._anchor_weights: np.ndarray | None = None
        self.ramp_starts = np.array([s.t_start for s in self.steps] + [self.end_time])
        self.ramp_durations = np.array([s.T_ds for s in self.steps] + [self.final_ds])
        # step n runs while t < t_end^n - eps (increasing in n: found by bisection)
        self._end_thresholds = [s.t_end - _EPS_T for s in self.steps]

    @property
    def anchor_weights(self) -> np.ndarray:
        """The dense ``W`` (N+2, n_p) with ``a = W p`` (built on first use; the MPC uses
        :attr:`anchor_rows`, the same rows without the zeros)."""
        if self._anchor_weights is None:
            self._anchor_weights = self.anchor_rows.dense()
            self._anchor_weights.setflags(write=False)
        return self._anchor_weights

    def candidate_vector(self, axis: int) -> np.ndarray:
        """``p`` for one axis (0 = x, 1 = y) with the candidate targets [m]."""
        return np.array(
            [self.left_foot[axis], self.right_foot[axis]] + [s.target[axis] for s in self.steps]
        )

    # -- time queries ------------------------------------------------------
    @property
    def n_steps(self) -> int:
        return len(self.steps)

    @property
    def end_time(self) -> float:
        """End of the last step's single support [s] (0 for an empty plan)."""
        return self.steps[-1].t_end if self.steps else 0.0

    def step_index_at(self, t: float) -> int:
        """0-based index of the step running at ``t`` (the first with ``t < t_end - eps``);
        ``n_steps`` once the plan is over."""
        return bisect.bisect_right(self._end_thresholds, t)

    def phase_at(self, t: float) -> Literal["double", "single"]:
        n = self.step_index_at(t)
        if n >= len(self.steps):
            return "double"
        return "double" if t < self.steps[n].t_ss_start - _EPS_T else "single"

    def support_foot_at(self, t: float) -> Foot:
        """Stance foot of the step running at ``t`` (the foot the ZMP moves onto in
        double support); after the plan, the foot that landed last."""
        n = self.step_index_at(t)
        if n >= len(self.steps):
            return self.steps[-1].swing_foot if self.steps else "left"
        return self.steps[n].stance_foot
