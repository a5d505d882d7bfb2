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


def _first_best(values: np.ndarray) -> int:
    """Lowest index whose value is within TIE_TOL of the maximum."""
    return int(np.flatnonzero(values >= values.max() - TIE_TOL)[0])


@dataclass(frozen=True)
class Selection:
    index: int  # sub-region used by the QP (the selected or, if none is feasible, the least infeasible)
    feasible: bool  # False: no sub-region is feasible, ``index`` is the fallback
    feasible_mask: np.ndarray
    margins: np.ndarray  # signed margin of the DCM in each F^k(K_nu) [m]

    @property
    def feasible_count(self) -> int:
        return int(self.feasible_mask.sum())


def select_region(priorities: Sequence[int], margins: Sequence[float]) -> Selection:
    """Apply the paper's rule to per-sub-region priorities and signed margins."""
    m = np.asarray(margins, dtype=float)
    pr = np.asarray(priorities)
    if m.size == 0:
        raise ValueError("select_region: no sub-region given (the decomposition is empty)")
    mask = m >= 0.0
    if mask.any():
        top = pr[mask].max()
        cand = np.where(mask & (pr == top), m, -np.inf)
        return Selection(_first_best(cand), True, mask, m)
    return Selection(_first_best(m), False, mask, m)
