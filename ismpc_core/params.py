"""IS-MPC parameters (paper Sect. V defaults), validated on construction.

Notation (paper, Sect. III):
    z_c     constant CoM height [m]                      -> ``com_height``
    g       gravity [m/s^2]                              -> ``gravity``
    d_z     ZMP box (moving constraint) size [m]         -> ``footprint_x``, ``footprint_y``
    delta   sampling time [s]                            -> ``sampling_time``
    T_c     control horizon [s] (C = T_c / delta)        -> ``control_horizon``
    T_p     preview horizon [s] (P = T_p / delta)        -> ``preview_horizon``
    T_s     step duration [s]                            -> ``step_duration``
    T_ds    double-support duration [s]                  -> ``double_support_duration``
    d_a     kinematic box K-bar size [m]                 -> ``kar_x``, ``kar_y``
    ell     lateral displacement of K-bar [m]            -> ``lateral_displacement``
    beta    footstep tracking weight [-]                 -> ``footstep_weight``

Step-timing adaptation (the paper's future work, Sect. VI; Smaldone et al., RA-L 2021):
    lambda  exp(-eta (t_s - t_k)), t_s the running step's touch-down [-]
    T_ss,min shortest single support of an adapted step [s] -> ``min_single_support``

Swing foot (issue #17):
    a_sw,max limit of its horizontal acceleration per axis [m/s^2] -> ``swing_max_accel``
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Literal

TailKind = Literal["anticipative", "truncated", "periodic"]
_TAILS = ("anticipative", "truncated", "periodic")
_FLAGS = ("fallback_use_sole", "timing_adaptation")
_CROSSING_SWINGS = ("around", "tangent", "direct")


@dataclass(frozen=True)
class ISMPCParams:
    """All IS-MPC settings, in SI units. Every field is checked in ``__post_init__``."""

    com_height: float = 0.75
    gravity: float = 9.81
    footprint_x: float = 0.08
    footprint_y: float = 0.08
    sampling_time: float = 0.01
    control_horizon: float = 1.0
    preview_horizon: float = 2.5
    step_duration: float = 1.0
    double_support_duration: float = 0.3
    #: duration of the first double support (ZMP from the feet midpoint to the first stance foot) [s]
    initial_double_support_duration: float = 1.0
    kar_x: float = 0.5
    kar_y: float = 0.16
    lateral_displacement: float = 0.2
    #: crossing regions K2 (front) / K3 (back) of the support foot, Sect. IV-D [m]
    crossing_x: float = 0.1
    crossing_y: float = 0.2
    #: lateral offset of the centre of K2/K3 from the support foot, towards the swing foot's
    #: crossing side (away from K-bar) [m]; 0 = centred on the support foot
    crossing_offset_y: float = 0.0
    foot_length: float = 0.25
    foot_width: float = 0.13
    #: extra clearance added around an obstacle after inflating it by half the foot [m]
    obstacle_margin: float = 0.02
    #: sub-regions smaller than this along x or y are dropped [m]
    min_region_size: float = 0.01
    footstep_weight: float = 1.0e4
    #: weight gamma of an optional ZMP-centring term gamma * sum_i (z_i - mc_i)^2 in the QP cost
    #: (0 = the paper's cost). It does not change the constraints, hence neither F^k nor the
    #: selection; it keeps the plan away from the ZMP-box edges, i.e. the DCM inside F^k.
    zmp_centering_weight: float = 0.0
    step_height: float = 0.05
    #: reachability of the swing foot: the first footstep must lie within
    #: swing_max_speed * (time left before touch-down) of the swing foot, per axis [m/s]
    swing_max_speed: float = 1.5
    #: limit of the swing foot's horizontal acceleration, per axis [m/s^2]: the swing is
    #: time-scaled under it (bang-coast-bang, ismpc_core.swing_profile; crossing steps pass the
    #: corner without stopping) and the reach box and the timing's shortest step follow it;
    #: 0 = no limit (the quintic to rest of the paper's generator, bit for bit)
    swing_max_accel: float = 0.0
    tail: TailKind = "anticipative"
    #: swing path of a crossing step: "around" the stance sole (x first, then y: the soles
    #: never overlap), "tangent" (the shortest route around it, both axes at once; what a step
    #: shortened by the timing adaptation uses in place of "around") or "direct" (straight; the
    #: swing sole passes over the stance sole's footprint, as a simulator without
    #: self-collision allows), see ismpc_core.swing
    crossing_swing: Literal["around", "tangent", "direct"] = "around"
    #: weight of the slack on the stability constraint in the infeasible fallback QP
    fallback_slack_weight: float = 1.0e8
    #: outside every F^k, first let the ZMP use the sole beyond the d_z box (up to its
    #: edges) with the stability constraint kept hard; only if that is not enough soften it
    fallback_use_sole: bool = True
    #: when no sub-region is feasible at the planned timing, shorten the running step's single
    #: support, jointly with the choice of sub-region (:mod:`ismpc_core.timing`); off = the paper
    timing_adaptation: bool = False
    #: an adapted single support lasts at least this long [s]
    min_single_support: float = 0.2
    #: how far inside F^k the adapted timing puts the DCM, where the sub-region allows it [m]
    #: (the plant's drift from the LIP eats into it before the next adaptation)
    timing_margin: float = 1.0e-3

    def __post_init__(self) -> None:
        positive = (
            "com_height gravity footprint_x footprint_y sampling_time control_horizon "
            "preview_horizon step_duration double_support_duration "
            "initial_double_support_duration kar_x kar_y crossing_x crossing_y "
            "foot_length foot_width min_region_size footstep_weight fallback_slack_weight swing_max_speed "
            "min_single_support"
        ).split()
        for f in dataclasses.fields(self):
            v = getattr(self, f.name)
            if f.name == "tail":
                if v not in _TAILS:
                    raise ValueError(f"tail: must be one of {_TAILS}, got {v!r}")
                continue
            if f.name == "crossing_swing":
                if v not in _CROSSING_SWINGS:
                    raise ValueError(f"crossing_swing: must be one of {_CROSSING_SWINGS}, got {v!r}")
                continue
            if f.name in _FLAGS:
                if not isinstance(v, bool):
                    raise ValueError(f"{f.name}: must be true or false, got {v!r}")
                continue
            if isinstance(v, bool) or not isinstance(v, (int, float)):
                raise ValueError(f"{f.name}: must be a real number, got {v!r}")
            if not math.isfinite(v):
                raise ValueError(f"{f.name}: must be finite, got {v!r}")
            if f.name in positive and v <= 0.0:
                raise ValueError(f"{f.name}: must be > 0, got {v!r}")
        for name in ("lateral_displacement", "obstacle_margin", "step_height", "zmp_centering_weight", "timing_margin",
                     "swing_max_accel"):
            if getattr(self, name) < 0.0:
                raise ValueError(f"{name}: must be >= 0, got {getattr(self, name)!r}")
        if self.double_support_duration >= self.step_duration:
            raise ValueError(
                "double_support_duration: must be in (0, step_duration="
                f"{self.step_duration}) s, got {self.double_support_duration}"
            )
        if self.control_horizon > self.preview_horizon:
            raise ValueError(
                f"control_horizon: must be <= preview_horizon={self.preview_horizon} s, "
                f"got {self.control_horizon}"
            )
        for name in (
            "control_horizon",
            "preview_horizon",
            "step_duration",
            "double_support_duration",
            "initial_double_support_duration",
        ):
            v = getattr(self, name)
            n = v / self.sampling_time
            if abs(n - round(n)) > 1e-9 * max(1.0, n) or round(n) < 1:
                raise ValueError(
                    f"{name}: must be a positive integer multiple of sampling_time="
                    f"{self.sampling_time} s, got {v}"
                )

    # -- derived quantities -------------------------------------------------
    @property
    def eta(self) -> float:
        """LIP natural frequency eta = sqrt(g / z_c) [1/s]."""
        return math.sqrt(self.gravity / self.com_height)

    @property
    def C(self) -> int:
        """Samples in the control horizon."""
        return int(round(self.control_horizon / self.sampling_time))

    @property
    def P(self) -> int:
        """Samples in the preview horizon."""
        return int(round(self.preview_horizon / self.sampling_time))

    @property
    def single_support_duration(self) -> float:
        return self.step_duration - self.double_support_duration

    def replace(self, **changes: object) -> "ISMPCParams":
        """A copy with some fields changed (validated again)."""
        return dataclasses.replace(self, **changes)
