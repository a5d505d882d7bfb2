"""Proposition 1: the QP (6) is solvable iff the DCM lies in the closed-form F^k(K).

Checked against the solver (daqp, and piqp as an independent oracle) over random
states, instants of the gait cycle and region sizes, and against an LP that
minimises / maximises x_u over the QP's constraint set.

Numerical band: states whose DCM is within ``BAND`` of the boundary of F^k are
not classified (solver tolerances are ~1e-6 on constraints; the stability
constraint's coefficients are ~1e-2, so a 1e-4 m band is comfortably above).
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import event, given
from hypothesis import strategies as st

from ismpc_core import ConvexRegion, ISMPCParams
from ismpc_core.feasibility import box_growth_needed, feasibility_region

from helpers import box_centre, lp_dcm_range, mpc_at

BAND = 1e-4  # m

params_st = st.builds(
    lambda kx, ky, fp, ds: ISMPCParams(kar_x=kx, kar_y=ky, footprint_x=fp, footprint_y=fp,
                                       double_support_duration=ds),
    st.floats(0.2, 0.6), st.floats(0.06, 0.3), st.floats(0.04, 0.12), st.sampled_from([0.2, 0.3, 0.5]),
)


def _random_iteration(params, k, off, vel, zoff, mode="standard"):
    mpc = mpc_at(params, k, mode=mode)
    c = box_centre(mpc)
    com = np.array([c[0] + off[0], c[1] + off[1], params.com_height])
    zmp = c + np.asarray(zoff)
    return mpc, mpc.prepare(com, [vel[0], vel[1], 0.0], zmp)


state_st = dict(
    k=st.integers(0, 899),
    off=st.tuples(st.floats(-0.15, 0.15), st.floats(-0.15, 0.15)),
    vel=st.tuples(st.floats(-0.8, 0.8), st.floats(-0.8, 0.8)),
    zoff=st.tuples(st.floats(-0.06, 0.06), st.floats(-0.06, 0.06)),
)


@given(params=params_st, **state_st)
def test_proposition_1_closed_form_agrees_with_solver(params, k, off, vel, zoff):
    mpc, it = _random_iteration(params, k, off, vel, zoff)
    idx = 0 if it.regions else None
    margin = it.fk(idx).margin(it.dcm)
    if abs(margin) < BAND:
        event("in the numerical band")
        return
    vx, vy, sol = mpc.solve(it, idx)
    solvable = vx is not None
    event(f"phase={it.phase} feasible={margin > 0}")
    assert solvable == (margin > 0), f"margin {margin:.2e} m, solver {sol.status} (flag {sol.exitflag})"


@given(params=params_st, **state_st)
def test_proposition_1_against_an_independent_solver(params, k, off, vel, zoff):
    mpc, it = _random_iteration(params, k, off, vel, zoff)
    mpc.solver = "piqp"
    idx = 0 if it.regions else None
    margin = it.fk(idx).margin(it.dcm)
    if abs(margin) < 1e-3:  # piqp's interior-point tolerances are looser
        return
    vx, _, _ = mpc.solve(it, idx)
    assert (vx is not None) == (margin > 0)


@given(params=params_st, k=state_st["k"], zoff=state_st["zoff"])
def test_feasibility_bounds_equal_lp_extremes(params, k, zoff):
    mpc, it = _random_iteration(params, k, (0.0, 0.0), (0.0, 0.0), zoff)
    idx = 0 if it.regions else None
    fk = it.fk(idx).bounds
    x0, x1, y0, y1 = it.regions[0].bounds if it.regions else (0, 0, 0, 0)
    for axis, b in ((0, (x0, x1)), (1, (y0, y1))):
        lo, hi = lp_dcm_range(mpc, it, axis, b if it.regions else None)
        assert lo == pytest.approx(fk[2 * axis], abs=1e-7)
        assert hi == pytest.approx(fk[2 * axis + 1], abs=1e-7)


@given(
    k=st.integers(0, 899),
    frac=st.floats(-0.3, 1.3),
    direction=st.floats(0, 2 * np.pi),
    cut=st.floats(0.2, 0.8),
)
def test_polygonal_region_feasibility_agrees_with_coupled_qp(k, frac, direction, cut):
    """A convex polygon (K-bar with a corner cut off) couples x and y; F^k is then a polygon."""
    params = ISMPCParams()
    mpc, it = _random_iteration(params, k, (0.0, 0.0), (0.0, 0.0), (0.0, 0.0))
    if not len(it.decision):
        return
    x0, x1, y0, y1 = it.regions[0].bounds
    poly = ConvexRegion(np.array([[x0, y0], [x1, y0], [x1, y0 + cut * (y1 - y0)],
                                  [x0 + cut * (x1 - x0), y1], [x0, y1]]), "piece", 1)
    assert not poly.is_box
    fk = feasibility_region(*it.axis_feasibility, poly)
    # put the DCM along a ray from the polygon's centroid, inside or outside
    c = fk.vertices.mean(axis=0)
    d = np.array([np.cos(direction), np.sin(direction)])
    t_max = min(t for t in np.linspace(0, 1, 2001) if fk.margin(c + t * d) < 0) if fk.margin(c + d) < 0 else 1.0
    u = c + frac * t_max * d
    margin = fk.margin(u)
    if abs(margin) < BAND:
        return
    it.regions = [poly]
    it.dcm = u
    vx, _, _ = mpc.solve(it, 0)
    assert (vx is not None) == (margin > 0)


def _growth_needed(it, fk) -> np.ndarray:
    """Per axis, how much wider the ZMP box must be for the DCM to be in F^k [m]: the box's
    half width enters F^k times the sum of the ZMP samples' stability weights."""
    ux, uy = (float(v) for v in it.dcm)
    x0, x1, y0, y1 = fk.bounds
    outside = np.array([max(x0 - ux, ux - x1, 0.0), max(y0 - uy, uy - y1, 0.0)])
    wsum = np.array([float(np.abs(m.zmp_weights()[1]).sum()) for m in it.models])
    return outside / wsum


@given(params=params_st, **state_st)
def test_a_wider_zmp_box_widens_fk_by_its_growth_times_the_weight_sum(params, k, off, vel, zoff):
    """Outside F^k, the QP with the ZMP box grown by e (stability kept hard) is solvable iff e is at
    least the closed-form need; the sole fallback is offered iff that need fits in the sole."""
    mpc, it = _random_iteration(params, k, off, vel, zoff)
    idx = 0 if it.regions else None
    fk = it.fk(idx)
    if fk.margin(it.dcm) > -1e-3:
        return
    need = _growth_needed(it, fk)
    event(f"sole wide enough={bool(np.all(need < mpc.sole_margin))}")
    assert np.allclose(box_growth_needed(fk, *it.axis_feasibility, it.dcm, mpc.sole_margin), need, atol=1e-9)
    vx, _, sol = mpc.solve(it, idx, growth=tuple(need + 1e-4))
    assert vx is not None, f"growth {need} + 0.1 mm should make the QP solvable ({sol.status})"
    short = np.maximum(need - np.where(need > 1e-3, 1e-4, 0.0), 0.0)
    vx, _, _ = mpc.solve(it, idx, growth=tuple(short))
    assert vx is None, f"growth {short} is less than the needed {need}"
    g = mpc.sole_growth(it, idx)
    room = np.array(mpc.sole_margin)
    if np.all(np.abs(need - room) > 1e-6):
        assert (g is None) == bool(np.any(need > room))
    if g is not None:
        assert np.all(g >= need) and np.all(g <= room + 1e-12)


@given(u=st.tuples(st.floats(-1.0, 1.0), st.floats(-1.0, 1.0)), gx=st.floats(0.5, 2.0), gy=st.floats(0.5, 2.0),
       rx=st.floats(0.02, 0.1), ry=st.floats(0.02, 0.1))
def test_box_growth_needed_for_a_polygonal_fk_matches_bisection(u, gx, gy, rx, ry):
    """Polygonal F^k: the growth t * room found from the facets equals the smallest t for which the
    Minkowski sum F^k (+) [-t g_x r_x, t g_x r_x] x [-t g_y r_y, t g_y r_y] contains the DCM."""
    from ismpc_core.feasibility import AxisFeasibility, FeasibilityRegion
    from ismpc_core.regions import convex_hull

    poly = np.array([[0.0, -0.3], [0.4, 0.0], [0.1, 0.35], [-0.25, 0.1]])  # CCW
    b = (float(poly[:, 0].min()), float(poly[:, 0].max()), float(poly[:, 1].min()), float(poly[:, 1].max()))
    fk = FeasibilityRegion(b, False, poly)
    fx, fy = AxisFeasibility(0.0, 0.0, 0.0, gx), AxisFeasibility(0.0, 0.0, 0.0, gy)
    e = box_growth_needed(fk, fx, fy, np.array(u), (rx, ry))
    t = e[0] / rx
    assert np.isclose(e[1] / ry, t)

    def grown(s):
        h = np.array([s * gx * rx, s * gy * ry])
        corners = np.array([[-1, -1], [1, -1], [1, 1], [-1, 1]]) * h
        return FeasibilityRegion(b, False, convex_hull((poly[:, None, :] + corners[None]).reshape(-1, 2)))

    lo, hi = 0.0, 100.0
    if fk.contains(np.array(u)):
        assert t == 0.0
        return
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        lo, hi = (lo, mid) if grown(mid).contains(np.array(u)) else (mid, hi)
    assert abs(t - hi) < 1e-6 * max(1.0, hi)


_mag = st.sampled_from([0.0, -0.0, 1e-300, 1e-9, 0.01, 0.3, 1.0, 7.5, 1e6])
_val = st.builds(lambda m, s, f: s * m * f, _mag, st.sampled_from([1.0, -1.0]), st.floats(0.5, 2.0))


@given(F=st.integers(1, 9), data=st.data())
def test_axis_feasibility_float_path_is_bit_identical_to_numpy(F, data):
    """F^k's per-axis bounds from the Python-float path (fewer than 8 decision footsteps; numpy's from 8
    on) have the bits of the numpy formula, with zeros of both signs, ties and wide magnitudes (the
    order of the sums is what would change them)."""
    from ismpc_core.feasibility import AxisFeasibility

    arr = lambda: np.array(data.draw(st.lists(_val, min_size=F, max_size=F)))  # noqa: E731
    cf, lo = arr(), arr()
    hi = lo + np.abs(arr()) if data.draw(st.booleans()) else arr()  # ordered boxes, or any (ties included)
    const, stance, half, gain = (data.draw(_val) for _ in range(4))
    got = AxisFeasibility._of(const, cf, stance, lo, hi, half, gain)
    want = AxisFeasibility._of_arrays(const, cf, stance, lo, hi, half * gain, gain)  # numpy's reductions
    for a, b in zip((got.base_min, got.base_max, got.c1), (want.base_min, want.base_max, want.c1)):
        assert np.float64(a).tobytes() == np.float64(b).tobytes(), (got, want)


@pytest.mark.parametrize("cf", [[1.0, 1e-16, 1e-16], [1e-16, 1e-16, 1.0], [1.0, -1.0, 1e-16, 3e-17], [0.3, 0.1, 0.2, 1e-17]])
def test_axis_feasibility_float_path_sums_in_numpys_order(cf):
    """Where the order of the sums changes the rounding (1 + 1e-16 + 1e-16 is 1 left to right, not
    right to left), the float path still has the numpy formula's bits: it adds in numpy's order."""
    from ismpc_core.feasibility import AxisFeasibility

    cf = np.array(cf)
    lo, hi = -np.linspace(0.1, 0.4, len(cf)), np.linspace(0.2, 0.5, len(cf))
    got = AxisFeasibility._of(0.0, cf, 1.0, lo, hi, 0.05, 1.0)
    want = AxisFeasibility._of_arrays(0.0, cf, 1.0, lo, hi, 0.05, 1.0)
    for a, b in zip((got.base_min, got.base_max, got.c1), (want.base_min, want.base_max, want.c1)):
        assert np.float64(a).tobytes() == np.float64(b).tobytes(), (got, want)
