"""The selection rule of the paper (Sect. IV-C), pinned by deterministic cases.

Claim: among the feasible sub-regions (DCM in F^k(K_nu), Sect. IV-B) those of maximum priority
are kept, and of those the one whose F^k boundary is *farthest* from the DCM (max-min distance,
the most robust choice) is selected; not the first feasible one. The project's documented
tie-break (``ismpc_core.selection``): equal margins, and margins closer than ``TIE_TOL``, go to
the lowest index of the decomposition's deterministic order. When nothing is feasible, the least
infeasible sub-region (largest signed margin, any priority) is returned for the fallback QP.

The geometric cases use an obstacle that splits K1 into three same-priority pieces (front, back,
lateral), with the crossing regions K2, K3 (lower priority) present, late in a single support
where the pieces' F^k differ by centimetres. The DCM is put at chosen points (as a measured CoM
velocity); the expected choice is computed here from the F^k rectangles, independently of the
library's margin and rule code.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from ismpc_core.selection import TIE_TOL, select_region

from test_selection import P, _setup

# an obstacle 0.04 x 0.04 m at the stance foot's x, 8 cm laterally beyond the next footstep's target:
# once foot-inflated it leaves K1f, K1b and a lateral strip K1l of K1 (all priority 1)
SPLITTING_OBSTACLE = (-0.2, 0.08, 0.04, 0.04)
LATE_SINGLE_SUPPORT = (410, 425, 440)  # samples in the 4th step's single support (4.0-4.7 s); from 4.45 s the
# F^k of K1f and K1b no longer overlap (the pieces matter more as touch-down nears: docs/architecture.md, crossing regions)


def _rect_margin(bounds: tuple[float, float, float, float], u: np.ndarray) -> float:
    """Signed distance of u to the boundary of the rectangle ``(x0, x1, y0, y1)`` (> 0 inside)."""
    x0, x1, y0, y1 = bounds
    return min(u[0] - x0, x1 - u[0], u[1] - y0, y1 - u[1])


def _with_dcm(k: int, u: np.ndarray):
    """The nonconvex MPC at sample k with the splitting obstacle and the measured DCM at u."""
    _, it0, _ = _setup(k, (0.0, 0.0), (0.0, 0.0), [SPLITTING_OBSTACLE])
    vel = P.eta * (np.asarray(u) - it0.com_pos[:2])  # x_u = x_c + xdot_c / eta
    mpc, it, _ = _setup(k, (0.0, 0.0), (vel[0], vel[1]), [SPLITTING_OBSTACLE])
    assert np.allclose(it.dcm, u, atol=1e-12, rtol=0.0)
    return mpc, it


def _expected(priorities: list[int], margins: list[float]) -> int:
    """The paper's rule with the documented tie-break, on exact margins."""
    feasible = [i for i, m in enumerate(margins) if m >= 0.0]
    top = max(priorities[i] for i in feasible)
    cand = [i for i in feasible if priorities[i] == top]
    best = max(margins[i] for i in cand)
    return min(i for i in cand if margins[i] >= best - TIE_TOL)


@pytest.mark.parametrize("k", LATE_SINGLE_SUPPORT)
def test_the_farthest_same_priority_region_is_selected_not_the_first_feasible(k):
    """Sect. IV-C: with several feasible K1 pieces, the one whose F^k boundary is farthest from
    the DCM wins; a feasible crossing region with a larger margin does not (lower priority). The
    DCM is put at the centre of each sub-region's F^k in turn."""
    _, it0, _ = _setup(k, (0.0, 0.0), (0.0, 0.0), [SPLITTING_OBSTACLE])
    kinds = [r.kind for r in it0.regions]
    assert {"K1f", "K1b", "K1l", "K2", "K3"} <= set(kinds)  # K1 split in three, crossing regions present
    first_fit_differs = 0
    for fk in it0.region_feasibility:
        x0, x1, y0, y1 = fk.bounds
        mpc, it = _with_dcm(k, np.array([0.5 * (x0 + x1), 0.5 * (y0 + y1)]))
        pr = [r.priority for r in it.regions]
        m = [_rect_margin(f.bounds, it.dcm) for f in it.region_feasibility]
        top = [i for i in range(len(m)) if m[i] >= 0.0 and pr[i] == max(pr[j] for j in range(len(m)) if m[j] >= 0.0)]
        if len(top) < 2:
            continue
        want = _expected(pr, m)
        sel = it.selection
        assert sel.feasible and sel.index == want, (
            f"DCM at the centre of F^k: selected {kinds[sel.index]}, margins "
            f"{dict(zip(kinds, np.round(m, 4)))}: {kinds[want]} is farthest from its boundary")
        first_fit_differs += want != top[0]
        vx, _, _ = mpc.solve(it, sel.index)
        assert vx is not None  # and its QP is solvable (Proposition 1)
    assert first_fit_differs > 0  # some case where the first feasible piece is not the farthest


@pytest.mark.parametrize("k", LATE_SINGLE_SUPPORT)
def test_an_equal_margin_tie_goes_to_the_lowest_index(k):
    """The documented tie-break: K1f and K1b have the same y-range of F^k; with the DCM in the
    overlap of their F^k, nearer that shared y bound than to any x bound, both margins are the
    same distance (an exact tie), larger than K1l's: the lower index (the decomposition order:
    K1f before K1b) is selected, whichever of the two x bounds the DCM is nearer."""
    _, it0, _ = _setup(k, (0.0, 0.0), (0.0, 0.0), [SPLITTING_OBSTACLE])
    kinds = [r.kind for r in it0.regions]
    f, b = kinds.index("K1f"), kinds.index("K1b")
    bf, bb = it0.region_feasibility[f].bounds, it0.region_feasibility[b].bounds
    assert bf[2:] == bb[2:]  # same y range
    ox0, ox1 = max(bf[0], bb[0]), min(bf[1], bb[1])  # x overlap of the two F^k
    y_top = bf[3]
    for frac in (0.3, 0.5, 0.7):  # nearer one x bound, the middle, nearer the other
        x = ox0 + frac * (ox1 - ox0)
        d = 0.5 * min(x - ox0, ox1 - x)  # nearer the y bound than to either x bound
        _, it = _with_dcm(k, np.array([x, y_top - d]))
        m = [_rect_margin(g.bounds, it.dcm) for g in it.region_feasibility]
        assert m[f] == m[b] > 0.0 and m[f] > max(m[i] for i in range(len(m)) if i not in (f, b) and
                                                  it.regions[i].priority == it.regions[f].priority)
        assert it.selection.index == min(f, b) == _expected([r.priority for r in it.regions], m)


# -- the rule on given priorities and margins ------------------------------------------------

@given(a=st.floats(0.0, 0.2), eps=st.tuples(st.sampled_from([-1.0, 1.0]), st.sampled_from([1e-3, 0.1, 0.5])),
       p=st.integers(0, 3))
def test_margins_closer_than_tie_tol_are_ties(a, eps, p):
    """At and around TIE_TOL: a later region better by less than TIE_TOL does not win (so that a
    rounding difference, e.g. after translating the whole problem, cannot flip the choice); better
    by more than TIE_TOL, it does."""
    sign, rel = eps
    d = TIE_TOL * (1.0 + sign * rel)
    sel = select_region([p, p], [a, a + d])
    assert sel.feasible
    assert sel.index == (0 if d < TIE_TOL else 1)


margin_values = st.sampled_from([-0.05, -0.01, -1e-6, 0.0, 1e-6, 0.01, 0.03, 0.05])  # few values: ties are common


@given(st.lists(st.tuples(st.integers(0, 2), margin_values), min_size=1, max_size=6))
def test_selection_rule_on_lists_with_ties(regions):
    """Priority first, then max-min distance, ties to the lowest index; nothing feasible: the least
    infeasible (largest margin, any priority, ties to the lowest index), flagged infeasible."""
    pr, m = [p for p, _ in regions], [v for _, v in regions]
    sel = select_region(pr, m)
    assert sel.feasible == any(v >= 0.0 for v in m)
    if sel.feasible:
        assert sel.index == _expected(pr, m)
    else:
        assert sel.index == m.index(max(m))
    assert sel.feasible_count == sum(v >= 0.0 for v in m)


def test_select_region_rejects_inconsistent_input():
    """No sub-region, or a priority list that does not match the margins, is a caller's error
    that must say which (an empty decomposition is otherwise silently "infeasible")."""
    with pytest.raises(ValueError, match=r"^select_region: no sub-region given \(the decomposition is empty\)$"):
        select_region([], [])
    with pytest.raises(ValueError, match=r"^select_region: 2 priorities for 1 margins$"):
        select_region([1, 0], [0.1])
    assert select_region([1, 0], [0.1, 0.2]).index == 0  # consistent input is accepted
