"""Sub-region selection (paper Sect. IV-B feasibility check, IV-C selection).

Feasibility check (9): sub-region ``nu`` is feasible iff the DCM lies in
``F^k(K_nu)``, i.e. its signed margin is >= 0. Selection: keep the feasible
sub-regions of maximum priority, then take the one whose ``F^k`` boundary is
farthest from the DCM (max-min distance). Ties go to the lowest index (the
decomposition's order is deterministic); margins closer than ``TIE_TOL`` count
as ties, so that the choice does not hinge on rounding (e.g. after a
translation of the whole problem). When no sub-region is feasible, the
*least infeasible* one (largest signed margin, all priorities) is returned for
the relaxed QP and the selection is flagged infeasible.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import numpy as np


TIE_TOL = 1e-9  # m


def _first_best(values: list[float]) -> int:
    """Lowest index whose value is within TIE_TOL of the maximum."""
    best = max(values)
    return next(i for i, v in enumerate(values) if v >= best - TIE_TOL)


@dataclass(frozen=True)
class Selection:
    index: int  # sub-region used by the QP (the selected or, if none is feasible, the least infeasible)
    feasible: bool  # False: no sub-region is feasible, ``index`` is the fallback
    margin_list: tuple[float, ...]  # signed margin of the DCM in each F^k(K_nu) [m]

    @property
    def margins(self) -> np.ndarray:
        return np.array(self.margin_list)

    @property
    def feasible_mask(self) -> np.ndarray:
        return self.margins >= 0.0

    @property
    def feasible_count(self) -> int:
        return sum(1 for v in self.margin_list if v >= 0.0)


def select_region(priorities: Sequence[int], margins: Sequence[float]) -> Selection:
    """Apply the paper's rule to per-sub-region priorities and signed margins."""
    m = tuple(float(v) for v in margins)
    pr = tuple(priorities)
    if not m:
        raise ValueError("select_region: no sub-region given (the decomposition is empty)")
    if len(pr) != len(m):
        raise ValueError(f"select_region: {len(pr)} priorities for {len(m)} margins")
    top = None  # the highest priority among the feasible sub-regions
    for p, v in zip(pr, m):
        if v >= 0.0 and (top is None or p > top):
            top = p
    if top is not None:
        cand = [v if (v >= 0.0 and p == top) else -np.inf for p, v in zip(pr, m)]
        return Selection(_first_best(cand), True, m)
    return Selection(_first_best(list(m)), False, m)
