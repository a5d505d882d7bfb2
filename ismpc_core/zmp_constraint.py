"""Moving ZMP constraint (paper Sect. III-B, eq. (2)), linear in the footsteps.

The admissible ZMP region is a box of the footprint size ``d_z`` whose centre
moves along the anchors of the plan (feet midpoint, stance feet, final
midpoint) with piecewise-linear ramps sigma during each double support:

    mc(t) = a_0 + sum_m sigma_m(t) (a_m - a_{m-1}),
    sigma_m(t) = clip((t - t_s^m) / T_ds^m, 0, 1),

and, with ``a = W p`` (see :mod:`ismpc_core.plan`), ``mc(t) = row(t) . p``.
The constraint is ``|x_z(t) - mc(t)| <= d_z / 2``.

:class:`MovingBoxCentres` evaluates ``M`` at the horizon's samples ``t_k + i
delta``, i = 1..C, at a cost independent of the plan's length: only the ramps
that can move within the horizon (:class:`RampWindow`) are evaluated; the
earlier ones are complete (sigma = 1), so their increments sum to the anchor
where they end, ``a_0 + sum_{m < lo} (a_m - a_{m-1}) = a_lo``, and the later ones
are 0. The anchors are kept row by row (:class:`AnchorRows`, at most two
non-zeros each), not as the dense ``W`` of (steps x steps) entries.
:func:`centre_rows` is the dense formula for any times.
"""

from __future__ import annotations

import bisect
from dataclasses import dataclass, field
from typing import Any, Optional

import numpy as np


def ramps(times: np.ndarray, starts: np.ndarray, durations: np.ndarray) -> np.ndarray:
    """sigma_m(t) for every time (rows) and ramp (columns), in [0, 1]."""
    t = np.asarray(times, float)[:, None]
    return np.minimum(np.maximum((t - starts[None, :]) / durations[None, :], 0.0), 1.0)


def centre_rows(
    anchor_weights: Any, starts: np.ndarray, durations: np.ndarray, times: np.ndarray
) -> np.ndarray:
    """Matrix ``M`` with ``mc(times) = M p`` (shape: len(times) x len(p)); ``anchor_weights``: the
    dense ``W`` or :class:`AnchorRows`."""
    W = np.asarray(anchor_weights, float)
    sigma = ramps(times, starts, durations)
    return W[0][None, :] + sigma @ (W[1:] - W[:-1])


@dataclass(frozen=True)
class AnchorRows:
    """The anchors ``a = W p`` row by row: ``a_m = values[m] . p[indices[m]]``.

    A plan's anchors are a foot or the midpoint of two, so each row has one or two entries and
    a 100,000-step plan needs a few MB, where the dense ``W`` would take 80 GB.
    ``np.asarray`` gives the dense ``W``."""

    indices: tuple[np.ndarray, ...]  # per anchor: columns of p (int)
    values: tuple[np.ndarray, ...]  # per anchor: their weights [-]
    n_p: int  # length of p

    @classmethod
    def of(cls, anchor_weights: Any) -> "AnchorRows":
        """Rows of a dense ``W`` (or ``anchor_weights`` itself if it is already rows)."""
        if isinstance(anchor_weights, AnchorRows):
            return anchor_weights
        W = np.atleast_2d(np.asarray(anchor_weights, float))
        cols = [np.flatnonzero(row) for row in W]
        return cls(tuple(cols), tuple(W[m, c] for m, c in enumerate(cols)), W.shape[1])

    @property
    def shape(self) -> tuple[int, int]:
        return len(self.indices), self.n_p

    def dense(self) -> np.ndarray:
        W = np.zeros(self.shape)
        for m, (c, v) in enumerate(zip(self.indices, self.values)):
            W[m, c] = v
        return W

    def __array__(self, dtype: Any = None, copy: Any = None) -> np.ndarray:
        W = self.dense()
        return W if dtype is None else W.astype(dtype)


@dataclass(frozen=True)
class RampWindow:
    """Which ramps can move within a time interval: ramps in time order (starts and ends
    non-decreasing, as in every plan), found by bisection."""

    starts: list[float]  # [s]
    ends: list[float]  # [s] start + duration
    ordered: bool  # False: any order (then every ramp is evaluated)

    @classmethod
    def of(cls, starts: np.ndarray, durations: np.ndarray) -> "RampWindow":
        s = np.asarray(starts, float).reshape(-1)
        e = s + np.asarray(durations, float).reshape(-1)
        ordered = bool(np.all(np.diff(s) >= 0.0) and np.all(np.diff(e) >= 0.0))
        return cls(s.tolist(), e.tolist(), ordered)

    def active(self, t_first: float, t_last: float) -> tuple[int, int]:
        """``(lo, hi)``: ramps ``m < lo`` are complete at every t >= t_first, ramps ``m >= hi`` have
        not started at any t <= t_last. One more ramp on each side is kept, so that a ramp
        that ends or starts exactly at the interval's end is evaluated by the formula itself."""
        n = len(self.starts)
        if not self.ordered:
            return 0, n
        lo = max(bisect.bisect_right(self.ends, t_first) - 1, 0)
        hi = min(bisect.bisect_left(self.starts, t_last) + 1, n)
        return lo, max(hi, lo)


#: a ramp of the plan held back: ``(m, s)``, ramp ``m`` starts ``s`` seconds later than planned (the
#: running double support when the step-timing adaptation shortens the single support after it,
#: docs/timing.md); None: the plan's ramps
Held = Optional[tuple[int, float]]


def held_window(lo: int, hi: int, starts: np.ndarray, held: tuple[int, float]) -> tuple[int, int, np.ndarray]:
    """The window ``[lo, hi)`` of ramps widened to hold ramp ``m`` (a ramp moved later may still be
    running where the plan has it complete), and the window's starts with ``m``'s moved by ``s``."""
    m, shift = held
    lo = min(lo, m)
    hi = max(hi, lo)
    out = np.array(starts[lo:hi], dtype=float)
    if lo <= m < hi:
        out[m - lo] += shift
    return lo, hi, out


@dataclass(frozen=True)
class Banded:
    """Rows of an (r, n) matrix, row m non-zero only in columns ``offsets[m] .. offsets[m] + width - 1``:
    the anchors and their ramp increments are banded (a foot, the midpoint of two neighbours)."""

    offsets: np.ndarray  # (r,) int, offsets[m] + width <= n
    band: np.ndarray  # (r, width)
    n: int

    @classmethod
    def of(cls, rows: AnchorRows, increments: bool) -> "Banded":
        """The anchors a_0 .. a_{N+1}, or (``increments``) the ramps' a_{m+1} - a_m."""
        W = [(c, v) for c, v in zip(rows.indices, rows.values)]
        if increments:
            pairs = []
            for (c0, v0), (c1, v1) in zip(W[:-1], W[1:]):
                cols = np.union1d(c0, c1).astype(int)
                vals = np.zeros(len(cols))
                np.add.at(vals, np.searchsorted(cols, c1), v1)  # a_{m+1}, then minus a_m: W[1:] - W[:-1]
                vals_m = np.zeros(len(cols))
                np.add.at(vals_m, np.searchsorted(cols, c0), v0)
                pairs.append((cols, vals - vals_m))
            W = pairs
        n = rows.n_p
        width = max([int(c.max() - c.min()) + 1 for c, _ in W if len(c)] + [1])
        width = min(width, max(n, 1))
        offsets = np.array([min(int(c.min()) if len(c) else 0, max(n - width, 0)) for c, _ in W], dtype=int)
        band = np.zeros((len(W), width))
        for m, (c, v) in enumerate(W):
            band[m, np.asarray(c, int) - offsets[m]] = v
        return cls(offsets, band, n)

    def span(self, lo: int, hi: int) -> tuple[int, int]:
        """Columns ``[c0, c1)`` holding rows ``lo .. hi - 1``."""
        if hi <= lo:
            return 0, 0
        o = self.offsets[lo:hi]
        return int(o.min()), int(o.max()) + self.band.shape[1]

    def block(self, lo: int, hi: int, c0: int, c1: int) -> np.ndarray:
        """Rows ``lo .. hi - 1`` restricted to the columns ``[c0, c1)`` (which must hold them)."""
        out = np.zeros((hi - lo, c1 - c0))
        if hi > lo:
            cols = (self.offsets[lo:hi] - c0)[:, None] + np.arange(self.band.shape[1])
            out[np.arange(hi - lo)[:, None], cols] = self.band[lo:hi]
        return out


@dataclass(frozen=True)
class RampTerms:
    """What a window of ramps contributes: the anchor the complete ramps end at, ``a_lo``, and the
    increments of the ramps ``lo .. hi - 1``, both restricted to the columns they use."""

    anchors: Banded  # a_0 .. a_{N+1}
    increments: Banded  # a_{m+1} - a_m, m = 0 .. N
    # the last windows' blocks: t_k advances, so a window is asked for over many samples in a row
    _cache: dict = field(default_factory=dict, compare=False, repr=False)

    @classmethod
    def of(cls, rows: AnchorRows) -> "RampTerms":
        return cls(Banded.of(rows, False), Banded.of(rows, True))

    def columns(self, lo: int, hi: int) -> tuple[int, int]:
        c0, c1, _, _ = self.blocks(lo, hi)
        return c0, c1

    def blocks(self, lo: int, hi: int) -> tuple[int, int, np.ndarray, np.ndarray]:
        """``(c0, c1, a_lo, increments)`` on the columns ``[c0, c1)`` (read-only arrays)."""
        hit = self._cache.get((lo, hi))
        if hit is not None:
            return hit
        a0, a1 = self.anchors.span(lo, lo + 1)
        b0, b1 = self.increments.span(lo, hi)
        c0, c1 = (a0, a1) if hi <= lo else (min(a0, b0), max(a1, b1))
        first, steps = self.anchors.block(lo, lo + 1, c0, c1)[0], self.increments.block(lo, hi, c0, c1)
        first.setflags(write=False)
        steps.setflags(write=False)
        if len(self._cache) >= 16:  # bounded: arbitrary times (not on the grid) just recompute
            self._cache.clear()
        hit = self._cache[(lo, hi)] = (c0, c1, first, steps)
        return hit


@dataclass(frozen=True)
class MovingBoxCentres:
    """``M(t_k)`` with ``mc(t_k + i delta) = M p``, i = 1..C, for one plan."""

    sample_offsets: np.ndarray  # (C,) i delta, i = 1..C [s]
    ramp_starts: np.ndarray  # (N+1,) [s]
    ramp_durations: np.ndarray  # (N+1,) [s]
    terms: RampTerms  # the N+2 anchors and the N+1 ramp increments, banded
    window: RampWindow
    n_p: int

    @classmethod
    def for_plan(
        cls, delta: float, C: int, anchor_weights: Any, starts: np.ndarray, durations: np.ndarray
    ) -> "MovingBoxCentres":
        """``anchor_weights``: :class:`AnchorRows` (``FootstepPlan.anchor_rows``) or the dense ``W``."""
        s, d = np.asarray(starts, float), np.asarray(durations, float)
        rows = AnchorRows.of(anchor_weights)
        return cls(delta * np.arange(1, C + 1), s, d, RampTerms.of(rows), RampWindow.of(s, d), rows.n_p)

    def _window(self, t_k: float) -> tuple[int, int]:
        return self.window.active(t_k + float(self.sample_offsets[0]), t_k + float(self.sample_offsets[-1]))

    def _ramps(self, t_k: float, held: Held) -> tuple[int, int, np.ndarray]:
        """The window of ramps at ``t_k`` and their starts [s]; ``held = (m, s)``: ramp ``m``
        starts ``s`` seconds later than in the plan (it is then always in the window)."""
        lo, hi = self._window(t_k)
        if held is None:
            return lo, hi, self.ramp_starts[lo:hi]
        return held_window(lo, hi, self.ramp_starts, held)

    def rows(self, t_k: float, held: Held = None) -> np.ndarray:
        """``M`` at ``t_k`` [-], (C, n_p): the same as :func:`centre_rows` at ``t_k + i delta``
        (``held``: see :meth:`_ramps`)."""
        return self.rows_and_columns(t_k, held)[0]

    def rows_and_columns(self, t_k: float, held: Held = None) -> tuple[np.ndarray, slice]:
        """:meth:`rows` and :meth:`columns` at ``t_k`` from one look-up of the window (the horizon's
        model needs both at every sample)."""
        lo, hi, starts = self._ramps(t_k, held)
        c0, c1, first, steps = self.terms.blocks(lo, hi)
        # sigma = clip((t - starts) / durations, 0, 1), t = t_k + i delta: the same ufuncs, in place
        sigma = np.subtract(t_k + self.sample_offsets[:, None], starts)
        np.divide(sigma, self.ramp_durations[lo:hi], out=sigma)
        np.maximum(sigma, 0.0, out=sigma)
        np.minimum(sigma, 1.0, out=sigma)
        M = np.zeros((len(self.sample_offsets), self.n_p))
        M[:, c0:c1] = first + sigma @ steps  # a_lo: the complete ramps folded into the first anchor
        return M, slice(c0, c1)

    def weighted_row(self, t_k: float, w: np.ndarray, held: Held = None) -> np.ndarray:
        """``w . M(t_k)`` (n_p,) [-] for sample weights ``w`` (C,), without forming ``M``."""
        t = t_k + self.sample_offsets
        lo, hi, starts = self._ramps(t_k, held)
        c0, c1, first, steps = self.terms.blocks(lo, hi)
        sigma = np.minimum(np.maximum((t[:, None] - starts) / self.ramp_durations[lo:hi], 0.0), 1.0)
        out = np.zeros(self.n_p)
        out[c0:c1] = float(np.add.reduce(w)) * first + (w @ sigma) @ steps
        return out

    def columns(self, t_k: float, held: Held = None) -> slice:
        """Columns of p outside which :meth:`rows` at ``t_k`` is zero."""
        lo, hi, _ = self._ramps(t_k, held)
        return slice(*self.terms.columns(lo, hi))
