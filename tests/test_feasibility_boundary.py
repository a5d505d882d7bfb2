"""Proposition 1 at the boundary of F^k: the QP (6) is solvable iff the DCM lies in F^k(K).

The random-state properties of ``test_feasibility`` seldom put the DCM between the true boundary
of F^k and a slightly wrong one. Here the strategy picks one of the four bounds of F^k (x or y,
lower or upper) and a signed distance ``eps`` from it, either side: the DCM is put at
``bound + eps`` outwards (eps > 0: just outside, eps < 0: just inside), the other coordinate at
the middle of its range, and the verdict of the closed form is compared with the solver's; then
the same at every bound of F^k at ``+-|eps|``, so that each example tests all four bounds in both
directions. Any error of the closed form larger than the smallest ``|eps|`` then shows up as a
disagreement (a dropped tail term, the later footsteps' extremes swapped, a mis-scaled ZMP-box
term: each moves a bound by more than 1 mm).

The DCM is given to the controller as a measured state (a CoM velocity ``eta (x_u - x_c)``), so
the whole iteration (``prepare`` and the QP) is exercised.

Numerical band: ``|eps|`` is at least ``2 * BAND`` with daqp (see ``test_feasibility``) and at
least 2 mm with piqp, whose interior-point tolerances are looser.
"""

from __future__ import annotations

import numpy as np
from hypothesis import event, given
from hypothesis import strategies as st

from ismpc_core import ISMPCParams

from helpers import box_centre, mpc_at
from test_feasibility import BAND, params_st, state_st


def _side_st(smallest: float, largest: float) -> st.SearchStrategy[tuple[int, int, float]]:
    """(axis, end, eps): axis 0 = x / 1 = y, end 0 = lower / 1 = upper bound, eps a signed
    distance in [smallest, largest] or its negative (> 0 outside F^k)."""
    return st.tuples(st.sampled_from([0, 1]), st.sampled_from([0, 1]),
                     st.builds(lambda s, m: s * m, st.sampled_from([-1.0, 1.0]), st.floats(smallest, largest)))


def _iteration(params: ISMPCParams, k: int, zoff: tuple[float, float], solver: str):
    """The MPC at sample k, its iteration with the CoM at rest over the box centre, and its CoM."""
    mpc = mpc_at(params, k, mode="standard", solver=solver)
    c = box_centre(mpc)
    com = np.array([c[0], c[1], params.com_height])
    zmp = c + np.asarray(zoff)
    return mpc, mpc.prepare(com, [0.0, 0.0, 0.0], zmp), com, zmp


def _at_the_bound(mpc, it0, com, zmp, axis: int, end: int, eps: float):
    """The iteration with the measured DCM ``eps`` outwards from one bound of F^k (the other
    coordinate in the middle of its range). F^k does not depend on the CoM state, only the DCM
    does; the DCM is given as a CoM velocity, x_u = x_c + xdot_c / eta."""
    idx = 0 if it0.regions else None
    x0, x1, y0, y1 = it0.fk(idx).bounds
    lo, hi = ((x0, x1), (y0, y1))[axis]
    u = np.array([0.5 * (x0 + x1), 0.5 * (y0 + y1)])
    u[axis] = hi + eps if end == 1 else lo - eps
    vel = mpc.params.eta * (u - com[:2])
    it = mpc.prepare(com, [vel[0], vel[1], 0.0], zmp)
    assert np.allclose(it.dcm, u, atol=1e-12, rtol=0.0)
    assert it.fk(idx).bounds == (x0, x1, y0, y1)
    return it, idx


def _check(mpc, it, idx, axis: int, end: int, eps: float) -> None:
    margin = it.fk(idx).margin(it.dcm)
    assert abs(margin + eps) < 1e-9  # the DCM is where the strategy put it: |eps| from the bound
    vx, vy, sol = mpc.solve(it, idx)
    solvable = vx is not None
    assert solvable == (eps < 0), (
        f"DCM {abs(eps):.1e} m {'inside' if eps < 0 else 'outside'} the {'xy'[axis]}-{('min', 'max')[end]} bound "
        f"of F^k at t = {it.t_k:.2f} s ({it.phase}), but the solver says {sol.status}")


def _check_around_the_bounds(params, k, zoff, side, solver: str) -> None:
    """The drawn bound and eps, then every bound of F^k at +-|eps| (both directions)."""
    mpc, it0, com, zmp = _iteration(params, k, zoff, solver)
    axis, end, eps = side
    event(f"phase={it0.phase} drawn: {'xy'[axis]}_{('min', 'max')[end]} {'inside' if eps < 0 else 'outside'}")
    cases = [(axis, end, eps)] + [(a, e, s * abs(eps)) for a in (0, 1) for e in (0, 1) for s in (-1.0, 1.0)]
    for a, e, x in cases:
        _check(mpc, *_at_the_bound(mpc, it0, com, zmp, a, e, x), a, e, x)


@given(params=params_st, k=state_st["k"], zoff=state_st["zoff"], side=_side_st(2 * BAND, 3e-3))
def test_proposition_1_holds_at_and_around_each_bound_of_fk(params, k, zoff, side):
    """Proposition 1 (Sect. III-F), where it can fail: just inside each bound the QP is solvable,
    just outside it is not (daqp)."""
    _check_around_the_bounds(params, k, zoff, side, "daqp")


@given(params=params_st, k=state_st["k"], zoff=state_st["zoff"], side=_side_st(2e-3, 6e-3))
def test_proposition_1_at_the_bounds_against_an_independent_solver(params, k, zoff, side):
    """The same with piqp (an interior-point method, no shared code with daqp) as the oracle."""
    _check_around_the_bounds(params, k, zoff, side, "piqp")
