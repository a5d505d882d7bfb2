"""An ideal LIP plant with the public interface of :class:`cosim.plant.HRP4Plant`.

It lets the co-simulation master run the same FMU against the MPC's own model instead of
DART (``run_cosim(..., plant_factory=LIPPlant)``), which is what ``ismpc-cosim sweep --plant
lip`` does:

- no physics: the references of a sample (CoM position and velocity, feet) *are* the next
  measurement, as in :func:`ismpc_core.lip_sim.simulate_lip`;
- the ZMP it measures is the LIP's, ``z = c - c_ddot z_c / g`` from the CoM acceleration
  reference (the zero of the LIP's dynamics), ``z_c`` its CoM height;
- a push of force ``F`` [N] lasting ``T`` [s] changes the CoM velocity by ``F delta / m`` at
  the end of each of the ``round(T / delta)`` control periods it covers, starting with the
  one in which it is applied (causal, like a force acting on the DART robot during those
  periods), ``m`` = the HRP-4's mass (40.05 kg); the body it is applied to does not matter for
  a point mass;
- it never touches an obstacle (no events); it *falls* when its CoM moves faster than the
  config's ``fall_com_speed`` (3 m/s, the DART plant's criterion): the LIP then diverges
  (exponentially, with no ZMP under the gait generator's control that could catch it), and
  the master ends the run there instead of feeding the FMU a CoM speed it rejects.

The initial feet and CoM height are the DART HRP-4's (:mod:`cosim.lip_run`), so a LIP run and a
DART run of the same scenario share the footstep plan; the initial CoM is above the midpoint
of the feet, at rest, with the ZMP under it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

import numpy as np

from .lip_run import HRP4_COM_HEIGHT, HRP4_LEFT_FOOT, HRP4_MASS, HRP4_RIGHT_FOOT
from .plant import Measurement, PlantConfig, PlantEvent, TaskReferences

#: gravity [m/s^2], as in ismpc_core's LIP
GRAVITY = 9.81


@dataclass(frozen=True)
class LIPPlantConfig:
    """What the master reads from a plant's ``config``: the controller's name ("lip"), the
    control period [s] (one ``step`` call) and the fall criterion's CoM speed [m/s]."""

    control_period: float = 0.01
    fall_com_speed: float = 3.0
    controller: str = "lip"


class LIPPlant:
    """Point-mass LIP plant: a drop-in for :class:`cosim.plant.HRP4Plant` in ``run_cosim``.

    ``config`` is the scenario's :class:`PlantConfig` (only its ``control_period`` [s] and
    ``fall_com_speed`` [m/s] are used: DART's settings do not apply); ``obstacles`` (centre,
    size) [m] are accepted and ignored (a LIP has no feet to hit them with: the gait generator
    still sees them through the FMU).
    """

    def __init__(
        self,
        config: PlantConfig | None = None,
        obstacles: Sequence = (),
        mass: float = HRP4_MASS,
        com_height: float = HRP4_COM_HEIGHT,
        left_foot: tuple[float, float] = HRP4_LEFT_FOOT,
        right_foot: tuple[float, float] = HRP4_RIGHT_FOOT,
    ) -> None:
        cfg = PlantConfig() if config is None else config
        period, fall_speed = float(cfg.control_period), float(cfg.fall_com_speed)
        for name, v in (("mass", mass), ("com_height", com_height), ("control_period", period),
                        ("fall_com_speed", fall_speed)):
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0.0):
                raise ValueError(f"LIPPlant {name}: must be a finite number > 0, got {v!r}")
        self.config = LIPPlantConfig(control_period=period, fall_com_speed=fall_speed)
        self._events: list[PlantEvent] = []
        self._mass = float(mass)
        self._zc = float(com_height)
        self._time = 0.0
        self._kicks: list[list] = []  # [dv (2,) per period [m/s], periods left]
        lf = np.array([left_foot[0], left_foot[1], 0.0])
        rf = np.array([right_foot[0], right_foot[1], 0.0])
        mid = 0.5 * (lf[:2] + rf[:2])
        self._initial = Measurement(
            time=0.0, com_pos=np.array([mid[0], mid[1], self._zc]), com_vel=np.zeros(3), zmp=mid.copy(),
            lfoot_pos=lf, rfoot_pos=rf, lfoot_yaw=0.0, rfoot_yaw=0.0, contact_left=True, contact_right=True,
            base_pos=np.array([mid[0], mid[1], self._zc]), base_rpy=np.zeros(3),
        )  # fmt: skip
        self._m = _copy(self._initial)

    # -- what HRP4Plant exposes and the master reads
    @property
    def mass(self) -> float:
        """Mass of the point [kg] (the HRP-4's by default)."""
        return self._mass

    @property
    def time(self) -> float:
        """Plant time [s]."""
        return self._time

    @property
    def events(self) -> list[PlantEvent]:
        """At most a "fall" (the CoM faster than ``fall_com_speed``): the LIP has no body to touch
        an obstacle or the other sole with."""
        return list(self._events)

    @property
    def fallen(self) -> bool:
        """True once the CoM moved faster than ``fall_com_speed`` (the LIP diverged)."""
        return bool(self._events)

    @property
    def initial_measurement(self) -> Measurement:
        return _copy(self._initial)

    def measure(self) -> Measurement:
        """The measurement at the current time (the one the last ``step`` returned)."""
        return _copy(self._m)

    def joint_limit_violation(self) -> tuple[float, str]:
        """No joints: (0.0, "")."""
        return 0.0, ""

    def apply_push(self, force: Sequence[float], duration: float, body: str = "torso") -> None:
        """A push of ``force`` [N] (world frame; its z component is ignored) for ``duration`` [s]:
        a CoM velocity change ``force delta / m`` at the end of each of the next
        ``round(duration / delta)`` periods (at least one). ``body`` is accepted for the
        HRP4Plant interface (a point mass has one body)."""
        f = np.asarray(force, dtype=float).reshape(-1)
        if f.shape != (3,) or not np.all(np.isfinite(f)):
            raise ValueError(f"apply_push force: expected 3 finite numbers [N], got {force!r}")
        delta = self.config.control_period
        n = int(round(float(duration) / delta))
        if not (math.isfinite(duration) and duration > 0.0) or n < 1:
            raise ValueError(f"apply_push duration: must be >= control_period/2 = {delta / 2} s, got {duration!r}")
        self._kicks.append([f[:2] * delta / self._mass, n])

    def step(self, refs: TaskReferences) -> Measurement:
        """One control period: the references become the measurement, plus the pushes' velocity
        changes. The ZMP is the LIP's for the reference CoM acceleration."""
        com = np.array(refs.com_pos, dtype=float)
        vel = np.array(refs.com_vel, dtype=float)
        com[2], vel[2] = self._zc, 0.0  # the LIP's CoM moves in its horizontal plane
        for kick in self._kicks:
            vel[:2] += kick[0]
            kick[1] -= 1
        self._kicks = [k for k in self._kicks if k[1] > 0]
        zmp = com[:2] - np.asarray(refs.com_acc[:2], dtype=float) * self._zc / GRAVITY
        self._time += self.config.control_period
        self._m = Measurement(
            time=self._time, com_pos=com, com_vel=vel, zmp=zmp,
            lfoot_pos=np.array(refs.lfoot_pos, dtype=float), rfoot_pos=np.array(refs.rfoot_pos, dtype=float),
            lfoot_yaw=float(refs.lfoot_yaw), rfoot_yaw=float(refs.rfoot_yaw),
            contact_left=bool(refs.lfoot_pos[2] <= 1e-6), contact_right=bool(refs.rfoot_pos[2] <= 1e-6),
            base_pos=com.copy(), base_rpy=np.array([0.0, 0.0, float(refs.torso_yaw)]),
        )  # fmt: skip
        speed = float(np.hypot(vel[0], vel[1]))
        if not self._events and speed > self.config.fall_com_speed:
            self._events.append(PlantEvent("fall", self._time, tuple(float(x) for x in com),
                                           f"CoM speed {speed:.2f} m/s > fall_com_speed"))
        return self.measure()


def _copy(m: Measurement) -> Measurement:
    return Measurement(**{k: (v.copy() if isinstance(v, np.ndarray) else v) for k, v in m.__dict__.items()})
