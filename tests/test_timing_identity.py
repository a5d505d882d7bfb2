"""The step-timing adaptation off, or on but never needed, leaves the paper's method as it was:
the outputs on the three built-in scenarios (ideal LIP, both modes) are those of main at a28de81,
before the adaptation existed (tests/data/main_a28de81_outputs.npz, recorded with
``tools/reference_outputs.py`` from that commit's tree).

Bit for bit until the horizon model became O(horizon) (issue 13: complete ramps folded into the
first anchor, a different summation order); since then within a few ULP (4.4e-16 m measured),
hence the 1e-12 m tolerance. The QP statuses and fallbacks must be the same at every sample.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tools"))

from reference_outputs import MODES, SCENARIOS, outputs  # noqa: E402

REFERENCE = np.load(ROOT / "tests" / "data" / "main_a28de81_outputs.npz")
TOL = 1e-12  # m


def _same_as_main(name: str, mode: str, params: dict) -> None:
    real, codes = outputs(name, mode, params)
    ref_real, ref_codes = REFERENCE[f"{name}/{mode}/real"], REFERENCE[f"{name}/{mode}/codes"]
    assert real.shape == ref_real.shape
    assert np.array_equal(codes, ref_codes)
    assert float(np.max(np.abs(real - ref_real))) <= TOL


@pytest.mark.parametrize("name", SCENARIOS)
@pytest.mark.parametrize("mode", MODES)
def test_outputs_with_timing_adaptation_off_are_mains(name, mode):
    _same_as_main(name, mode, {"timing_adaptation": False})


def test_timing_adaptation_on_changes_nothing_where_the_papers_rule_always_finds_a_region():
    """The obstacle scenario (no push): every sample has a feasible sub-region, so the adaptation
    never acts, and the outputs are main's."""
    _same_as_main("obstacle", "nonconvex", {"timing_adaptation": True})
