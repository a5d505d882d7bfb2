"""The IS-MPC quadratic program (paper eq. (6)), solver-agnostic.

Per axis, decision vector ``v = (Zdot, f)`` (C ZMP velocities [m/s], F footsteps [m]):

    min  ||Zdot||^2 + beta ||f - fhat||^2  [+ gamma ||z - mc||^2, optional ZMP centring]
    s.t. g . Zdot + tD . f = rhs                              stability (4)
         mc - d_z/2 <= z0 + delta L Zdot <= mc + d_z/2,        ZMP (2), mc = m_known + Md f
         f_1 - f_0 in K (first footstep), f_j - f_{j-1} in [lo_j, hi_j]   kinematic (5)

x and y are independent QPs when the first-footstep region K is a box (the
paper's case); a polygonal K couples them through ``f_1`` and one stacked QP
is solved. For the fallbacks (state outside F^k) the ZMP box can be grown by
``box_growth`` on each side (``|z - mc| <= d_z/2 + e``), and the *relaxed* QP
adds a slack ``s`` to the stability constraint, weighted by
``fallback_slack_weight``: it is always feasible and returns finite references.

:class:`QPProblem` is plain data (``lb <= A v <= ub``, first ``n_eq`` rows
equalities); :class:`QPSolution` carries its own residual check (computed when asked for).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from .axis_model import AxisModel
from .regions import ConvexRegion

DAQP_OPTIMAL = (1, 2)
DAQP_INFEASIBLE = -1


@dataclass
class QPProblem:
    """``min 0.5 v'Hv + q'v`` s.t. ``lb <= A v <= ub``; rows ``< n_eq`` are equalities."""

    H: np.ndarray
    q: np.ndarray
    A: np.ndarray
    lb: np.ndarray
    ub: np.ndarray
    n_eq: int

    def residual(self, v: np.ndarray) -> float:
        """Largest constraint violation of ``v`` (0 when feasible)."""
        Av = self.A @ v
        if not len(Av):
            return 0.0
        return float(max(0.0, np.maximum.reduce(self.lb - Av), np.maximum.reduce(Av - self.ub)))


@dataclass
class QPSolution:
    """A solver's answer; :attr:`residual` checks ``v`` against the problem on first access."""

    v: np.ndarray | None
    status: str  # "optimal", "infeasible", "failed"
    solver: str
    solve_time_s: float
    exitflag: int = 0
    dual: np.ndarray | None = None  # Lagrange multipliers, one per row of A (daqp only; its sign convention)
    problem: QPProblem | None = field(default=None, repr=False)  # the QP ``v`` solves
    parts: tuple["QPSolution", ...] = field(default=(), repr=False)  # of a combined (per-axis) answer

    @property
    def ok(self) -> bool:
        return self.status == "optimal"

    @cached_property
    def residual(self) -> float:
        """Largest constraint violation of ``v`` (0 when feasible; nan without a solution). Of a
        combined answer, the largest of its parts' (inf if one of them failed)."""
        if self.parts:
            return max(p.residual if p.ok else np.inf for p in self.parts)
        if self.v is None or self.problem is None:
            return float("nan")
        return self.problem.residual(self.v)


def solve_qp(
    problem: QPProblem, solver: str = "daqp", warm_start: np.ndarray | None = None, tol: float = 1e-6,
    dual_start: np.ndarray | None = None,
) -> QPSolution:
    """Solve with daqp directly (exit flag kept) or any qpsolvers backend.

    Warm starts (daqp only; the optimum does not depend on them): ``warm_start`` is a primal
    point, from which daqp takes the constraints active there (within 1e-9) as its initial working
    set; ``dual_start`` gives the working set directly, by the signs of multipliers (e.g. a
    previous :attr:`QPSolution.dual`), which also works when the bounds have moved."""
    t0 = time.perf_counter()
    if solver == "daqp":
        import daqp

        sense = np.zeros(len(problem.lb), dtype=np.int32)
        sense[: problem.n_eq] = 5
        kwargs = {} if warm_start is None else {"primal_start": warm_start}
        if dual_start is not None:
            kwargs["dual_start"] = dual_start
        ub = np.minimum(problem.ub, 1e30)
        lb = np.maximum(problem.lb, -1e30)
        v, _, flag, info = daqp.solve(problem.H, problem.q, problem.A, ub, lb, sense, **kwargs)
        dt = time.perf_counter() - t0
        if flag in DAQP_OPTIMAL:
            v = np.asarray(v)
            return QPSolution(v, "optimal", solver, dt, int(flag), info["lam"], problem)
        status = "infeasible" if flag == DAQP_INFEASIBLE else "failed"
        return QPSolution(None, status, solver, dt, int(flag))
    import qpsolvers

    ne = problem.n_eq
    Ai, lbi, ubi = problem.A[ne:], problem.lb[ne:], problem.ub[ne:]
    G = np.vstack([Ai, -Ai])
    h = np.concatenate([ubi, -lbi])
    fin = np.isfinite(h)
    qp = qpsolvers.Problem(
        problem.H, problem.q, G[fin], h[fin], problem.A[:ne] if ne else None, problem.lb[:ne] if ne else None
    )
    sol = qpsolvers.solve_problem(qp, solver=solver, initvals=warm_start)
    dt = time.perf_counter() - t0
    if sol.found and sol.x is not None and np.all(np.isfinite(sol.x)):
        res = problem.residual(sol.x)
        if res <= 1e3 * tol:
            return QPSolution(np.asarray(sol.x), "optimal", solver, dt, 1, problem=problem)
    return QPSolution(None, "infeasible", solver, dt, -1)


class AxisQPBuilder:
    """Assembles the per-axis QP.

    Most of ``A`` is the same at every iteration: the ZMP rows' ``delta L`` block, the kinematic
    chain's +-1 entries, the slack's column and the stability row's ``g`` (the same array at every
    ``t_k`` of a plan). They are written once per QP layout ``(F, relaxed, first-footstep row)``
    into a template that :meth:`build` copies and completes with the iteration's data (the
    stability row's ``tD``, the ``-Md`` columns, the bounds).
    """

    def __init__(self, C: int, delta: float, beta: float, slack_weight: float, centering: float = 0.0) -> None:
        self.C = C
        self.beta = beta
        self.slack_weight = slack_weight
        self.centering = centering
        self.dL = delta * np.tril(np.ones((C, C)))
        self._dLtdL = centering * self.dL.T @ self.dL
        self._hessians: dict[tuple[int, bool], np.ndarray] = {}
        self._templates: dict[tuple[int, bool, bool], tuple[np.ndarray, np.ndarray]] = {}

    def _hessian(self, F: int, relaxed: bool) -> np.ndarray:
        key = (F, relaxed)
        H = self._hessians.get(key)
        if H is None:
            h = np.ones(self.C + F + (1 if relaxed else 0))
            h[self.C : self.C + F] = self.beta
            if relaxed:
                h[-1] = self.slack_weight
            H = self._hessians[key] = np.diag(h)
        return H

    def _template(self, F: int, relaxed: bool, first: bool, g: np.ndarray) -> np.ndarray:
        """The constant entries of ``A`` for one layout, with the stability row's ``g`` (read-only;
        rows as in :meth:`build`; rebuilt for another ``g`` object)."""
        key = (F, relaxed, first)
        hit = self._templates.get(key)
        A = hit[0] if hit is not None and hit[1] is g else None
        if A is None:
            C = self.C
            n_kin = F if first else F - 1
            A = np.zeros((1 + C + max(n_kin, 0), C + F + (1 if relaxed else 0)))
            if relaxed:
                A[0, -1] = 1.0  # the stability slack
            A[1 : 1 + C, :C] = self.dL
            r = 1 + C
            if F and first:
                A[r, C] = 1.0
                r += 1
            for j in range(1, F):
                A[r, C + j] = 1.0
                A[r, C + j - 1] = -1.0
                r += 1
            A[0, :C] = g  # stability (equality)
            A.setflags(write=False)
            self._templates[key] = (A, g)
        return A

    def build(
        self, m: AxisModel, x_u: float, first: tuple[float, float] | None, relaxed: bool = False,
        box_growth: float = 0.0, shared_A: np.ndarray | None = None,
    ) -> QPProblem:
        """QP of one axis. ``first``: bounds of ``f_1 - f_0`` (None: left for a coupling row).

        ``relaxed``: stability slack (last variable); ``box_growth``: the ZMP box is that much
        wider on each side [m] (the fallbacks). ``shared_A``: the ``A`` of the other axis' QP of
        this sample with the same ``F``, ``relaxed`` and ``first is None``, used as it is: ``A``
        holds only ``g``, ``tD``, ``-Md`` and constants, which both axes' models share
        (:class:`~ismpc_core.axis_model.DecisionColumns`; the caller checks it by identity). That
        saves a copy of the ~100 x 100 template per sample (daqp only reads ``A``)."""
        C, F = self.C, m.F
        n = C + F + (1 if relaxed else 0)
        A = self._template(F, relaxed, first is not None, m.g).copy() if shared_A is None else shared_A
        rows = len(A)
        lb = np.empty(rows)
        ub = np.empty(rows)
        if shared_A is None:  # (the stability row's g is the template's)
            A[0, C : C + F] = m.tD
            np.negative(m.Md, out=A[1 : 1 + C, C : C + F])  # moving ZMP box
        lb[0] = ub[0] = m.stability_rhs(x_u)
        # moving ZMP box
        half = m.half_box + box_growth
        offset = m.m_known - m.z0
        np.subtract(offset, half, out=lb[1 : 1 + C])
        np.add(offset, half, out=ub[1 : 1 + C])
        # kinematic chain
        r = 1 + C
        if F and first is not None:
            lb[r], ub[r] = m.stance + first[0], m.stance + first[1]
            r += 1
        if F > 1:
            lb[r:] = m.kin_lo[1:]
            ub[r:] = m.kin_hi[1:]
        q = np.zeros(n)
        q[C : C + F] = -self.beta * m.fhat
        H = self._hessian(F, relaxed)
        if self.centering > 0.0:
            # gamma ||J v + r||^2 with z - mc = J v + r, J = [delta L, -Md], r = z0 - m_known
            g = self.centering
            H = H.copy()
            H[:C, :C] += self._dLtdL
            cross = -g * self.dL.T @ m.Md
            H[:C, C : C + F] += cross
            H[C : C + F, :C] += cross.T
            H[C : C + F, C : C + F] += g * m.Md.T @ m.Md
            r = m.z0 - m.m_known
            q[:C] += g * self.dL.T @ r
            q[C : C + F] += -g * m.Md.T @ r
        return QPProblem(H, q, A, lb, ub, 1)

    def build_coupled(
        self, mx: AxisModel, my: AxisModel, u: np.ndarray, region: ConvexRegion, relaxed: bool = False,
        box_growth: tuple[float, float] = (0.0, 0.0),
    ) -> tuple[QPProblem, int]:
        """Stacked x-y QP with a polygonal first-footstep region; returns (problem, n_x)."""
        px = self.build(mx, float(u[0]), None, relaxed, box_growth[0])
        py = self.build(my, float(u[1]), None, relaxed, box_growth[1])
        nx, ny = len(px.q), len(py.q)
        Ar = region.A
        K = np.zeros((len(Ar), nx + ny))
        K[:, self.C] = Ar[:, 0]
        K[:, nx + self.C] = Ar[:, 1]
        kub = region.b + Ar @ np.array([mx.stance, my.stance])
        A = np.block(
            [
                [px.A[:1], np.zeros((1, ny))],
                [np.zeros((1, nx)), py.A[:1]],
                [px.A[1:], np.zeros((len(px.A) - 1, ny))],
                [np.zeros((len(py.A) - 1, nx)), py.A[1:]],
                [K],
            ]
        )
        lb = np.concatenate([px.lb[:1], py.lb[:1], px.lb[1:], py.lb[1:], np.full(len(Ar), -np.inf)])
        ub = np.concatenate([px.ub[:1], py.ub[:1], px.ub[1:], py.ub[1:], kub])
        H = np.block([[px.H, np.zeros((nx, ny))], [np.zeros((ny, nx)), py.H]])
        return QPProblem(H, np.concatenate([px.q, py.q]), A, lb, ub, 2), nx
