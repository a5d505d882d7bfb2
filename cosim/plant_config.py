"""Settings of the HRP-4 plant (``PlantConfig``) and the constants of the paper's setup (SI units)."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

from cosim import CONTROLLERS
from cosim.id_wbc import IDGains
from cosim.plant_signals import scalar
from cosim.wbc import WBCGains

__all__ = ["DEFAULT_INTERNAL_DT", "HRP4_INITIAL_POSE_DEG", "PAPER_OBSTACLE_SIZE", "ObstacleSpec", "PlantConfig"]

#: Knees-bent initial pose of the IS-MPC HRP-4 codes [deg] (joints not listed: 0).
HRP4_INITIAL_POSE_DEG: Mapping[str, float] = {
    "R_HIP_P": -25.0, "R_KNEE_P": 50.0, "R_ANKLE_P": -25.0,
    "L_HIP_P": -25.0, "L_KNEE_P": 50.0, "L_ANKLE_P": -25.0,
    "R_HIP_R": -3.0, "L_HIP_R": 3.0, "R_ANKLE_R": 3.0, "L_ANKLE_R": -3.0,
    "R_SHOULDER_P": 4.0, "L_SHOULDER_P": 4.0, "R_SHOULDER_R": -8.0, "L_SHOULDER_R": 8.0,
    "R_ELBOW_P": -25.0, "L_ELBOW_P": -25.0,
}  # fmt: skip

#: Obstacle of the paper's simulation (x, y, z sizes) [m].
PAPER_OBSTACLE_SIZE: tuple[float, float, float] = (0.04, 0.07, 0.01)

#: obstacle spec: ((x, y) centre on the ground [m], (sx, sy, sz) size [m])
ObstacleSpec = tuple[Sequence[float], Sequence[float]]

#: DART time step [s] of each controller when ``PlantConfig.internal_dt`` is None
DEFAULT_INTERNAL_DT: Mapping[str, float] = {"velocity": 0.005, "torque": 0.005}


@dataclass(frozen=True)
class PlantConfig:
    """Settings of the HRP-4 plant (SI units unless the name says otherwise).

    Attributes:
        urdf_path: robot URDF; None = the HRP-4 shipped in ``cosim/models``.  Any
            URDF with sole frames named ``sole_bodies`` and a ``torso_body`` works.
        control_period: duration of one ``step`` call [s].
        internal_dt: DART time step [s]; ``control_period`` must be a multiple.
            None (the default) = the controller's default, ``DEFAULT_INTERNAL_DT``
            (0.005 s for both controllers); after construction it always holds
            the resolved number.
        controller: "torque" (default): the inverse-dynamics QP (``cosim.id_wbc``)
            with DART FORCE actuators (``cosim.torque_control``);
            "velocity": the velocity-level WBC (``cosim.wbc``) with DART
            VELOCITY actuators (faster, less robust: ``cosim.velocity_control``).
        gains: velocity whole-body controller gains and weights.
        id_gains: gains, weights and QP rate of the torque controller.
        control_enabled: False = joints hold their posture (zero velocity
            command) whatever the references: a stiff, uncontrolled robot.
        initial_pose_deg: joint angles of the initial pose [deg] (others 0).
        fall_base_height: fall when the base (root body) origin is lower [m]
            (nominal: about 0.73 m in the knees-bent pose).
        fall_tilt_deg: fall when the torso z axis is tilted more than this
            from the vertical [deg].
        fall_com_speed: fall when the CoM moves faster than this [m/s] (a robot
            thrown or tumbling, before it is low or tilted enough for the others).
        contact_threshold: normal force above which a foot is in contact and
            the ZMP is defined [N].
        friction: Coulomb friction coefficient of all shapes [-].
        max_reference_offset: references farther than this from the current
            measured CoM / foot positions are rejected [m].
        max_reference_velocity: larger reference velocities are rejected [m/s].
        max_reference_acceleration: larger CoM accelerations are rejected [m/s^2].
        sole_bodies: names of the (left, right) sole frames.
        torso_body: name of the torso body.
        ground_size: side of the square ground box [m].
        contact_event_gap: an obstacle / sole-sole contact is a new event only
            after this long without that contact [s] (contacts flicker).
        ankle_torque_limit: limit the ankle pitch / roll torques of a foot in
            contact to what keeps its CoP inside the sole
            (``cosim.velocity_control``); False = unlimited ankle torque.
        ankle_cop_margin: fraction (0, 1] of the sole's extent, measured from
            the ankle's ground projection, the CoP may use under those limits
            (1 = the sole edges; below 1 normal walking can fail: ``cosim.velocity_control``).
            Velocity controller only: the torque controller bounds the CoP with
            its contact forces.
        com_jerk_feedforward: torque controller: within a period, follow the CoM
            reference as a cubic with the references' ``com_jerk`` (the LIP's
            acceleration changes over a period: held at its end value it leaves the
            CoM velocity ~0.2 mm/s off per period, which the DCM shows, issue #17);
            False = the acceleration held constant (before issue #17).
        feet_at_sole_centre: the feet positions the plant measures and takes as
            references are the centres of the soles' bottom faces, the point the
            gait generator's ZMP box and sole fallback are centred on; False = the
            sole frames' origins (before issue #17). The HRP-4's sole boxes are
            1 cm outward of their frames (left y in [-0.055, 0.075] m): centred on
            the frame, the generator's sole fallback reached 1 cm beyond the inner
            edge and its nominal box came within 1.5 cm of it.
        touchdown_press: torque controller: a foot that has swung, whose reference
            has come to rest (touch-down planned) but which DART does not report on
            the ground yet, is aimed this far below its reference [m], so that it
            lands and takes load at the planned instant (issue #17); a stance sole
            that rocks off the ground for a DART step is not pressed. 0 = track the
            reference: the swing PD then leaves the foot hovering 0.4 mm above the
            ground, unloaded, for 0.12-0.13 s of the 0.3 s double support
            (measured, plain walk), while the MPC moves the ZMP onto it. Measured
            on push_recovery, nonconvex, with the swing limit
            (tools/fidelity_probe.py): 0.003 m completes 0.87x with every QP
            optimal and 0.89x on 9 fallback samples; 0 completes 0.87x and falls
            at 0.89x (222 fallback samples); 0.001 m falls at 0.89x (6.39 s)
            (measured before ``sole_drift_correction`` and ``IDGains.w_com`` 5000; with
            both, 0 / 0.001 / 0.003 / 0.005 m: 0.89x on 144 / 0 / 0 / 0 fallback
            samples; 0 leaves one plain-walk single support at 1.6 mm).
        sole_drift_correction: after each DART step of a single support, move the
            robot vertically by the loaded stance sole's integration drift,
            dt^2 / 2 (Jdot qd)_z, so that it stays where the contact holds it
            (``cosim.sole_drift``: DART's joint-space Euler step lifts a loaded sole
            by up to 0.45 mm/s late in the plain walk's single supports, the
            contact's error reduction only pushes soles out, and the contact is
            then lost for a DART step: the QP's stance torques slam the foot
            0.2-1.9 mm into the ground, issue #17). Measured (with ``IDGains.w_com``
            5000): the plain walk's per-single-support DCM-error sums 0.75-2.51 ->
            0.71-1.08 mm; push_recovery 0.87x / 0.89x's largest 21 / 33 -> 7.3 / 7.4 mm
            (every QP optimal either way), 0.9x 27 -> 17 mm but on 2 fallback
            samples instead of none. False = DART as it is (before issue #17's last round).
        merge_fixed_links: load the robot with every link on a ``fixed`` joint merged
            into its parent (``cosim.urdf_merge``): the same rigid bodies (combined
            mass, centre of mass and inertia; shapes in place) as fewer DART body
            nodes, which DART's recursions visit at every step.  The HRP-4: 55 -> 27
            bodies, mass matrix 1e-15 from the unmerged one.  The sole frames, the
            torso and ``keep_links`` stay bodies of their own.  False = the URDF's links
            as they are.
        keep_links: link names that are never merged (e.g. a body measured by name; the
            bodies a scenario pushes are kept by ``cosim.master.run_cosim``); unused when
            ``merge_fixed_links`` is False.
    """

    urdf_path: str | Path | None = None
    control_period: float = 0.01
    internal_dt: float | None = None
    controller: str = "torque"
    gains: WBCGains = field(default_factory=WBCGains)
    id_gains: IDGains = field(default_factory=IDGains)
    control_enabled: bool = True
    initial_pose_deg: Mapping[str, float] = field(default_factory=lambda: dict(HRP4_INITIAL_POSE_DEG))
    fall_base_height: float = 0.45
    fall_tilt_deg: float = 35.0
    fall_com_speed: float = 3.0
    contact_threshold: float = 5.0
    friction: float = 1.0
    max_reference_offset: float = 1.0
    max_reference_velocity: float = 5.0
    max_reference_acceleration: float = 50.0
    sole_bodies: tuple[str, str] = ("l_sole", "r_sole")
    torso_body: str = "torso"
    ground_size: float = 20.0
    contact_event_gap: float = 0.1
    ankle_torque_limit: bool = True
    ankle_cop_margin: float = 1.0
    com_jerk_feedforward: bool = True
    feet_at_sole_centre: bool = True
    touchdown_press: float = 0.003
    sole_drift_correction: bool = True
    merge_fixed_links: bool = True
    keep_links: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        if self.controller not in CONTROLLERS:
            raise ValueError(f"PlantConfig.controller: must be one of {CONTROLLERS}, got {self.controller!r}")
        if self.internal_dt is None:
            object.__setattr__(self, "internal_dt", DEFAULT_INTERNAL_DT[self.controller])
        if not isinstance(self.id_gains, IDGains):
            raise ValueError(f"PlantConfig.id_gains: expected an IDGains, got {type(self.id_gains).__name__}")
        positive = (
            "control_period internal_dt fall_base_height fall_tilt_deg fall_com_speed contact_threshold "
            "max_reference_offset max_reference_velocity max_reference_acceleration ground_size"
        ).split()
        if isinstance(self.touchdown_press, bool) or not isinstance(self.touchdown_press, (int, float)) or not (
                0.0 <= self.touchdown_press <= 0.02):
            raise ValueError(f"PlantConfig.touchdown_press: must be in [0, 0.02] m, got {self.touchdown_press!r}")
        if not isinstance(self.contact_event_gap, (int, float)) or not self.contact_event_gap >= 0.0:
            raise ValueError(f"PlantConfig.contact_event_gap: must be >= 0, got {self.contact_event_gap!r}")
        for name in positive + ["friction"]:
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                raise ValueError(f"PlantConfig.{name}: must be a finite number, got {v!r}")
            if name in positive and v <= 0.0:
                raise ValueError(f"PlantConfig.{name}: must be > 0, got {v!r}")
        if not isinstance(self.merge_fixed_links, bool):
            raise ValueError(f"PlantConfig.merge_fixed_links: expected a bool, got {self.merge_fixed_links!r}")
        if isinstance(self.keep_links, str) or not isinstance(self.keep_links, (list, tuple)) or not all(
                isinstance(n, str) for n in self.keep_links):
            raise ValueError(f"PlantConfig.keep_links: expected a list of link names, got {self.keep_links!r}")
        object.__setattr__(self, "keep_links", tuple(self.keep_links))
        if not isinstance(self.sole_drift_correction, bool):
            raise ValueError(f"PlantConfig.sole_drift_correction: expected a bool, got {self.sole_drift_correction!r}")
        if not isinstance(self.ankle_torque_limit, bool):
            raise ValueError(f"PlantConfig.ankle_torque_limit: expected a bool, got {self.ankle_torque_limit!r}")
        m = self.ankle_cop_margin
        if isinstance(m, bool) or not isinstance(m, (int, float)) or not (0.0 < m <= 1.0):
            raise ValueError(f"PlantConfig.ankle_cop_margin: must be in (0, 1], got {m!r}")
        if self.friction < 0.0:
            raise ValueError(f"PlantConfig.friction: must be >= 0, got {self.friction!r}")
        n = self.control_period / self.internal_dt
        if round(n) < 1 or abs(n - round(n)) > 1e-9 * n:
            raise ValueError(
                f"PlantConfig.control_period ({self.control_period} s) must be a positive integer "
                f"multiple of internal_dt ({self.internal_dt} s)"
            )
        if not isinstance(self.gains, WBCGains):
            raise ValueError(f"PlantConfig.gains: expected a WBCGains, got {type(self.gains).__name__}")
        for k, v in self.initial_pose_deg.items():
            scalar(f"PlantConfig.initial_pose_deg[{k!r}]", v)

    @property
    def steps_per_period(self) -> int:
        """Number of DART steps per control period."""
        return int(round(self.control_period / self.internal_dt))

