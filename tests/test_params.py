"""Parameters: the paper's defaults, and errors that name the field and the allowed range."""

import math

import pytest

from ismpc_core import ISMPCParams


def test_defaults_are_the_papers():
    p = ISMPCParams()
    assert (p.com_height, p.footprint_x, p.footprint_y) == (0.75, 0.08, 0.08)
    assert (p.control_horizon, p.preview_horizon, p.sampling_time) == (1.0, 2.5, 0.01)
    assert (p.step_duration, p.double_support_duration) == (1.0, 0.3)
    assert (p.kar_x, p.kar_y, p.lateral_displacement) == (0.5, 0.16, 0.2)
    assert (p.crossing_x, p.crossing_y) == (0.1, 0.2)
    assert p.C == 100 and p.P == 250
    assert math.isclose(p.eta, math.sqrt(9.81 / 0.75))


@pytest.mark.parametrize(
    "field, value, words",
    [
        ("com_height", 0.0, "> 0"),
        ("footprint_x", -0.1, "> 0"),
        ("kar_y", float("nan"), "finite"),
        ("gravity", float("inf"), "finite"),
        ("double_support_duration", 1.0, "step_duration"),
        ("control_horizon", 3.0, "preview_horizon"),
        ("control_horizon", 1.005, "multiple of sampling_time"),
        ("step_duration", 0.987, "multiple of sampling_time"),
        ("tail", "forever", "one of"),
        ("lateral_displacement", -0.2, ">= 0"),
        ("com_height", "0.75", "real number"),
    ],
)
def test_invalid_values_name_the_field(field, value, words):
    with pytest.raises(ValueError) as e:
        ISMPCParams(**{field: value})
    assert field in str(e.value) and words in str(e.value)
