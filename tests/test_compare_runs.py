"""tools/compare_runs.py's full-precision comparison (``exact.json``): it proves bit identity where
log.csv's 9 significant digits cannot, so it must see a difference of one unit in the last place,
a signed zero and a NaN payload-free NaN equal to itself, and the events / footsteps' floats."""

from __future__ import annotations

import importlib.util
import json
import sys
from pathlib import Path

import numpy as np

_spec = importlib.util.spec_from_file_location("compare_runs", Path(__file__).resolve().parents[1] / "tools" /
                                               "compare_runs.py")
compare_runs = importlib.util.module_from_spec(_spec)
sys.modules["compare_runs"] = compare_runs
_spec.loader.exec_module(compare_runs)


def _write(path: Path, cols: dict[str, list[float]], events=(), footsteps=()) -> Path:
    path.write_text(json.dumps({"log": {k: np.asarray(v, dtype="<f8").tobytes().hex() for k, v in cols.items()},
                                "events": list(events), "footsteps": list(footsteps)}))
    return path


def test_identical_recordings_have_no_difference(tmp_path):
    cols = {"t": [0.0, 0.01], "com_x": [0.1, float("nan")], "solve_time": [1e-3, 2e-3]}
    a = _write(tmp_path / "a.json", cols)
    b = _write(tmp_path / "b.json", {**cols, "solve_time": [5e-3, 6e-3]})  # wall-clock: ignored
    assert compare_runs._exact_difference(a, b) is None


def test_one_ulp_is_a_difference_with_its_column_and_row(tmp_path):
    x = 0.123456789012345
    a = _write(tmp_path / "a.json", {"t": [0.0, 0.01], "com_x": [x, x]})
    b = _write(tmp_path / "b.json", {"t": [0.0, 0.01], "com_x": [x, float(np.nextafter(x, 1.0))]})
    assert f"{x:.9g}" == f"{float(np.nextafter(x, 1.0)):.9g}"  # what log.csv's 9 digits cannot tell apart
    d = compare_runs._exact_difference(a, b)
    assert d is not None and "com_x row 1" in d


def test_a_signed_zero_is_a_difference(tmp_path):
    a = _write(tmp_path / "a.json", {"t": [0.0]})
    b = _write(tmp_path / "b.json", {"t": [-0.0]})
    assert "column t row 0" in compare_runs._exact_difference(a, b)


def test_events_and_footsteps_compare_by_repr(tmp_path):
    ev = [{"kind": "fall", "time": repr(5.3), "position": [repr(1.0), repr(0.2), repr(0.7)], "detail": "x"}]
    a = _write(tmp_path / "a.json", {"t": [0.0]}, ev)
    b = _write(tmp_path / "b.json", {"t": [0.0]}, [{**ev[0], "time": repr(float(np.nextafter(5.3, 6.0)))}])
    assert "events" in compare_runs._exact_difference(a, b)
    assert compare_runs._exact_difference(a, _write(tmp_path / "c.json", {"t": [0.0]}, ev)) is None
