"""Closed-form feasibility region F^k(K) (paper Sect. III-F, Proposition 1).

With the stability constraint written on the ZMP samples,
``x_u = w0 z0 + sum_i w_i z_i + t_known + tD . f``, the moving ZMP box
``z_i in mc_i(f) +- d_z/2`` and the footsteps as chained displacements
``f_j = f_0 + Delta_1 + ... + Delta_j`` with ``Delta_j`` in its kinematic region,
``x_u`` is affine in independent box-constrained quantities. Its range over the
QP's constraint set is therefore reached at box corners picked by the sign of
each coefficient (every ZMP weight ``w_i`` is positive, so each ``z_i`` sits at the end of its box
that the sign picks, and likewise each ``Delta_j``):

    x_u^{k,m} = base_min + min_{Delta_1 in K} c1 Delta_1,
    x_u^{k,M} = base_max + max_{Delta_1 in K} c1 Delta_1,

where ``base_*`` collects the current ZMP, the fixed footsteps, the ZMP-box
half width and the later footsteps' boxes, and ``c1 >= 0`` is the total
sensitivity of ``x_u`` to the first footstep. The QP (6) is solvable iff
``(x_u^k, y_u^k)`` lies in ``F^k(K)``.

For a box K, F^k(K) is the paper's rectangle. For a general convex polygon K
(x and y coupled through the first footstep) it is the convex polygon
``(base_min + c1 K) (+) [0, W_x] x [0, W_y]`` (Minkowski sum), which this
module also returns.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .axis_model import AxisModel
from .regions import ConvexRegion, convex_hull, halfspaces


#: below this many terms numpy's float64 sums run left to right (pairwise summation from 8 on)
_FLOAT_SUM_MAX = 8


@dataclass(frozen=True)
class AxisFeasibility:
    """x_u range of one axis without the first footstep's term, and that term's coefficient."""

    base_min: float  # [m]
    base_max: float  # [m]
    c1: float  # [-], d x_u / d Delta_1 (0 when no footstep is a decision variable)
    #: [-] d x_u^M / d (d_z/2) = -d x_u^m / d (d_z/2): the sum of |stability weights| of the ZMP samples
    box_gain: float = 1.0

    @classmethod
    def from_model(cls, m: AxisModel) -> "AxisFeasibility":
        w0, w = m.zmp_weights()
        const = float(w0 * m.z0 + w @ m.m_known + m.t_known)  # (Python floats from here: exact, faster)
        return cls._of(const, m.footstep_gains, m.stance, m.kin_lo, m.kin_hi, m.half_box, m.box_gain)

    @classmethod
    def from_dcm_row(
        cls, row: np.ndarray, w0: float, z0: float, p: np.ndarray, decision: np.ndarray, stance: float,
        kin_lo: np.ndarray, kin_hi: np.ndarray, half_box: float, box_gain: float,
    ) -> "AxisFeasibility":
        """The same from ``row = w . M + t_row`` (:meth:`ismpc_core.axis_model.Horizon.dcm_row`),
        ``x_u``'s coefficients of the footstep vector ``p`` [-]: what :meth:`from_model` computes
        without building the QP's matrices (the step-timing search evaluates F^k at several
        timings)."""
        pk = np.array(p, dtype=float)
        pk[decision] = 0.0
        return cls._of(float(w0 * z0 + row @ pk), row[decision], stance, kin_lo, kin_hi, half_box, box_gain)

    @classmethod
    def _of(
        cls, const: float, cf: np.ndarray, stance: float, kin_lo: np.ndarray, kin_hi: np.ndarray, half_box: float,
        gain: float,
    ) -> "AxisFeasibility":
        """``const``: x_u's part from the current ZMP and the fixed footsteps; ``cf``: the
        coefficients ``d x_u / d f_j`` of the decision footsteps."""
        spread = half_box * gain
        F = len(cf)
        if F == 0:
            return cls(const - spread, const + spread, 0.0, gain)
        if F < _FLOAT_SUM_MAX:
            return cls._of_floats(const, cf.tolist(), stance, kin_lo.tolist(), kin_hi.tolist(), spread, gain)
        return cls._of_arrays(const, cf, stance, kin_lo, kin_hi, spread, gain)

    @classmethod
    def _of_arrays(
        cls, const: float, cf: np.ndarray, stance: float, kin_lo: np.ndarray, kin_hi: np.ndarray, spread: float,
        gain: float,
    ) -> "AxisFeasibility":
        """:meth:`_of` on numpy arrays (from ``_FLOAT_SUM_MAX`` decision footsteps on, where numpy
        sums pairwise; the reference the float path is tested against)."""
        # coefficient of every footstep, then of every displacement (reverse cumulative sum)
        # (np.add.reduce / accumulate: what .sum() / np.cumsum compute, without their Python wrappers)
        const += float(np.add.reduce(cf)) * stance
        c = np.add.accumulate(cf[::-1])[::-1]
        at_lo, at_hi = c[1:] * kin_lo[1:], c[1:] * kin_hi[1:]
        lo = float(np.add.reduce(np.minimum(at_lo, at_hi)))
        hi = float(np.add.reduce(np.maximum(at_lo, at_hi)))
        return cls(const - spread + lo, const + spread + hi, float(c[0]), gain)

    @classmethod
    def _of_floats(
        cls, const: float, cf: list[float], stance: float, kin_lo: list[float], kin_hi: list[float], spread: float,
        gain: float,
    ) -> "AxisFeasibility":
        """:meth:`_of` for fewer than ``_FLOAT_SUM_MAX`` decision footsteps (2-3 in a walk) in Python
        floats: the same operations in numpy's order, so the same bits, for ~1/3 of the time of ~10
        ufunc calls on 2-element arrays. Under 8 elements ``np.add.reduce`` adds left to right onto
        +0.0 and ``np.add.accumulate`` runs in order; ``np.minimum(a, b)`` is ``a if a < b else
        b``, ``np.maximum`` alike (the second operand on ties, which keeps the sign of a zero)."""
        total = 0.0
        for x in cf:
            total += x
        const += total * stance
        c = list(cf)  # reverse cumulative sum: c_j = cf_j + c_{j+1}, from the last one
        for j in range(len(c) - 2, -1, -1):
            c[j] = c[j + 1] + c[j]
        lo = hi = 0.0
        for cj, kl, kh in zip(c[1:], kin_lo[1:], kin_hi[1:]):
            a, b = cj * kl, cj * kh
            lo += a if a < b else b
            hi += a if a > b else b
        return cls(const - spread + lo, const + spread + hi, c[0], gain)


@dataclass(frozen=True)
class FeasibilityRegion:
    """F^k(K) in the (x_u, y_u) plane: a convex polygon (a rectangle for box K)."""

    bounds: tuple[float, float, float, float]  # (xu_min, xu_max, yu_min, yu_max) [m]
    is_box: bool
    polygon: np.ndarray | None = None  # (n, 2) CCW vertices when not a box [m]

    @property
    def vertices(self) -> np.ndarray:
        """(n, 2) counter-clockwise vertices [m]."""
        if self.polygon is not None:
            return self.polygon
        x0, x1, y0, y1 = self.bounds
        return np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1]])

    def margin(self, u: np.ndarray) -> float:
        """Signed distance of the DCM ``u`` to the boundary, > 0 inside [m] (Sect. IV-C)."""
        if self.is_box:
            x0, x1, y0, y1 = self.bounds
            ux, uy = float(u[0]), float(u[1])
            return min(ux - x0, x1 - ux, uy - y0, y1 - uy)
        A, b = halfspaces(self.vertices)
        return float(np.min(b - A @ np.asarray(u, float)))

    def contains(self, u: np.ndarray, tol: float = 0.0) -> bool:
        return self.margin(u) >= -tol


def _box_region(x0: float, x1: float, y0: float, y1: float) -> FeasibilityRegion:
    return FeasibilityRegion((x0, x1, y0, y1), True)


def feasibility_region(
    fx: AxisFeasibility, fy: AxisFeasibility, region: ConvexRegion | None
) -> FeasibilityRegion:
    """F^k(K) for the first-footstep displacement region ``region`` (support frame, yaw 0)."""
    if region is None:
        return _box_region(fx.base_min, fx.base_max, fy.base_min, fy.base_max)
    if region.is_box:
        kx0, kx1, ky0, ky1 = region.bounds
        ax0, ax1 = fx.c1 * kx0, fx.c1 * kx1
        ay0, ay1 = fy.c1 * ky0, fy.c1 * ky1
        if ax0 > ax1:
            ax0, ax1 = ax1, ax0
        if ay0 > ay1:
            ay0, ay1 = ay1, ay0
        return _box_region(fx.base_min + ax0, fx.base_max + ax1, fy.base_min + ay0, fy.base_max + ay1)
    scaled = region.vertices * np.array([fx.c1, fy.c1]) + np.array([fx.base_min, fy.base_min])
    wx, wy = fx.base_max - fx.base_min, fy.base_max - fy.base_min
    corners = np.array([[0.0, 0.0], [wx, 0.0], [wx, wy], [0.0, wy]])
    hull = convex_hull((scaled[:, None, :] + corners[None, :, :]).reshape(-1, 2))
    b = (float(hull[:, 0].min()), float(hull[:, 0].max()), float(hull[:, 1].min()), float(hull[:, 1].max()))
    return FeasibilityRegion(b, False, hull)


def box_growth_needed(
    fk: FeasibilityRegion, fx: AxisFeasibility, fy: AxisFeasibility, u: np.ndarray, room: tuple[float, float]
) -> np.ndarray:
    """Growth ``(e_x, e_y)`` of the ZMP box's half widths [m] that brings the DCM ``u`` into F^k.

    Widening the box by ``e_a`` on each side widens F^k by ``e_a * box_gain_a`` on each side
    (the ZMP samples' range enters ``x_u`` through their weights), i.e. F^k(e) is F^k (+) the box
    ``[-e_x g_x, e_x g_x] x [-e_y g_y, e_y g_y]``. For a rectangle the axes are independent and
    ``e_a`` = distance outside along ``a`` / ``g_a``. For a polygon (x and y coupled) the growth is
    ``t * room`` with the smallest ``t >= 0``: in coordinates scaled by ``1 / (g_a room_a)`` that is
    the L-infinity distance of ``u`` to the polygon, from the polygon's facets (shifted by
    ``t ||a||_1``) and the box's (axis-aligned) facets. Zero inside F^k.
    """
    g = np.array([fx.box_gain, fy.box_gain])
    u = np.asarray(u, dtype=float)
    if fk.is_box:
        x0, x1, y0, y1 = fk.bounds
        outside = np.array([max(x0 - u[0], u[0] - x1, 0.0), max(y0 - u[1], u[1] - y1, 0.0)])
        return outside / g
    scale = g * np.maximum(np.asarray(room, dtype=float), 1e-12)
    v, us = fk.vertices / scale, u / scale
    A, b = halfspaces(v)
    t_facets = (A @ us - b) / np.abs(A).sum(axis=1)
    t_axes = np.concatenate([us - v.max(axis=0), v.min(axis=0) - us])
    t = max(float(t_facets.max()), float(t_axes.max()), 0.0)
    return t * np.asarray(room, dtype=float)
