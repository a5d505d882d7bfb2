"""The step-timing adaptation off, or on but never needed, leaves the paper's method as it was:
the outputs on the three built-in scenarios (ideal LIP, both modes) are bit-identical to those of
main at a28de81, before the adaptation existed (digests in tests/data/main_digests.json, recorded
with ``tools/output_digests.py`` from that commit's tree)."""

from __future__ import annotations

import json
import platform
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tools"))

from output_digests import MODES, SCENARIOS, digest  # noqa: E402

REFERENCE = json.loads((ROOT / "tests" / "data" / "main_digests.json").read_text())
# exact float64 bytes: comparable on the numpy and Python the digests were recorded with
pytestmark = pytest.mark.skipif(
    (np.__version__, platform.python_version()) != (REFERENCE["numpy"], REFERENCE["python"]),
    reason=f"digests recorded with numpy {REFERENCE['numpy']} / Python {REFERENCE['python']}; re-record them "
           f"with tools/output_digests.py from a28de81's tree to compare bits on this one")


@pytest.mark.parametrize("name", SCENARIOS)
@pytest.mark.parametrize("mode", MODES)
def test_outputs_with_timing_adaptation_off_are_bit_identical_to_main(name, mode):
    assert digest(name, mode, {"timing_adaptation": False}) == REFERENCE["digests"][f"{name}/{mode}"]


def test_timing_adaptation_on_changes_nothing_where_the_papers_rule_always_finds_a_region():
    """The obstacle scenario (no push): every sample has a feasible sub-region, so the adaptation
    never acts, and the outputs are main's."""
    assert digest("obstacle", "nonconvex", {"timing_adaptation": True}) == REFERENCE["digests"]["obstacle/nonconvex"]
