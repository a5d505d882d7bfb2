"""The plant's whole-body controller seen from the plant: references in, per-DART-step commands out.

A ``Controller`` turns one control period's checked references and the feedback of the last period
into ``StepCommands``: a function giving the DART commands (n,) of DART step i = 0..n-1 of the
period, from i and the soles that touched in the previous DART step (the torque controller's stance
feet change within a period; the velocity controller holds one row per step).  Everything a
controller remembers between periods is its ``ControllerState``.  The implementations:

* ``cosim.torque_control.TorqueController``: the inverse-dynamics QP (``cosim.id_wbc``), DART FORCE
  actuators (the default);
* ``cosim.velocity_control.VelocityController``: the velocity-level WBC (``cosim.wbc``), DART
  VELOCITY actuators with the stance-ankle torque limits.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from cosim.plant_signals import CheckedReferences, Measurement

__all__ = ["Controller", "ControllerState", "StepCommands"]

#: (DART step index i, (left, right) sole touched in the last DART step) -> DART commands (n,)
StepCommands = Callable[[int, tuple[bool, bool]], np.ndarray]


@dataclass(frozen=True)
class ControllerState:
    """What a controller remembers: whether it controls, and its memory of the last period's references."""

    enabled: bool
    memory: tuple[float, ...] = ()


class Controller(Protocol):
    #: False = the joints hold their posture (zero velocity command): a stiff, uncontrolled robot
    enabled: bool

    def commands(self, refs: CheckedReferences, measurement: Measurement, foot_forces: np.ndarray) -> StepCommands:
        """The commands of the coming period.

        Args:
            refs: the period's references (desired at its end), checked.
            measurement: the measurement at its start.
            foot_forces: the ground force on each sole (2, 3) [N], world frame, averaged over the last period.
        """
        ...

    def save(self) -> ControllerState: ...

    def restore(self, state: ControllerState) -> None: ...
