"""Headless DART HRP-4 plant with velocity-level or torque-level whole-body control.

@system HRP4Plant
    inputs (one call of ``step`` per control period T = 0.01 s):
        TaskReferences (world frame, SI, desired values at the END of the period,
        t_k + T, like the IS-MPC output):
            com_pos, com_vel, com_acc    (3,) [m], [m/s], [m/s^2]
            lfoot_pos, lfoot_vel         (3,) [m], [m/s]  left sole centre (bottom face)
            lfoot_yaw                    [rad]
            rfoot_pos, rfoot_vel, rfoot_yaw               likewise
            torso_yaw                    [rad]
        apply_push(force (3,) [N], duration [s], body)   external disturbance
    outputs:
        Measurement at t_k + T: time [s], com_pos, com_vel (3,), zmp (2,) [m],
        lfoot_pos, rfoot_pos (3,), lfoot_yaw, rfoot_yaw [rad], contact_left,
        contact_right (bool), base_pos (3,) [m], base_rpy (3,) [rad]
        events: obstacle_contact, sole_sole_contact, fall (time, position)
        fallen (bool)
    parameters: PlantConfig (``controller`` = "torque" (default) or "velocity")
    state: PlantState (positions, velocities, world time, controller and
        measurement memory, pending pushes, events), see save_state/restore_state

Simulation
----------
A headless ``dart.simulation.World`` holds a static ground box (top face at
z = 0), the robot and optional static obstacle boxes standing on the ground.  A
control period is ``control_period / internal_dt`` DART steps (default
0.01 / 0.005 = 2).  The default is the torque controller, described under
"Torque control" below.  With the velocity controller the joint
velocity command of the whole-body controller (``cosim.wbc``) is computed once
per period and held (zero-order hold); the revolute joints use DART
``VELOCITY`` actuators, so the robot motion comes from DART's contact dynamics
(positions are never written while it runs).  It is the faster of the two
(about 0.8 ms per period against 1.3-1.55, ``benchmarks/bench_plant.py``), but its double-support load split is not
determined by its tasks: with torque-limited stance ankles, DART's contact
impacts pick one, and a straight walk starting with the right foot falls
(strides 0.2 and 0.3 m; the left-foot start does not), which the torque
controller, whose contact forces are decision variables, does not do.

``world.step(False)`` is used for every internal step: ``world.step()`` (reset
= True) clears the commands and the external forces after each step, which
would leave the second internal step of a period without command.  The plant
therefore clears external forces itself and re-applies the active pushes before
every internal step (with ``setExtForce``, which replaces instead of adding);
the plant is the only one that sets them, so the clearing is skipped while none
are set.

Contact forces and the ZMP
--------------------------
DART's ``contact.force`` is the force acting on ``contact.collisionObject1``;
which object comes first depends on the collision detector, so the plant looks
at both objects and flips the sign when the robot is ``collisionObject2``.  The
ZMP is the point of the ground plane z = 0 where the moment of the ground
reaction forces has no horizontal component:

    p_x = sum_i (x_i f_z,i - z_i f_x,i) / sum_i f_z,i,
    p_y = sum_i (y_i f_z,i - z_i f_y,i) / sum_i f_z,i,

summed over all robot-environment contacts (ground and obstacles) of all the
internal steps of the period (so it is the period-averaged ZMP).  With less than
``PlantConfig.contact_threshold`` newtons of normal force (no contact, e.g. a
jump or a fall) the ZMP is undefined: the last valid value is held (the CoM
ground projection before the first contact), so it never jumps to the origin.
A foot is "in contact" when its period-averaged normal force exceeds the same
threshold.

Stance-ankle torque limits (the ZMP criterion)
----------------------------------------------
With VELOCITY actuators DART tracks every joint velocity command exactly, with
whatever torque that takes (VELOCITY ignores the joint force limits).  For the
ankles this is unphysical: a push that needs more ankle torque than the weight
on the sole can balance (e.g. ~190 N m about the sole edge for the paper's
push, against m g * 0.125 m ~ 49 N m) then tips the whole stance foot about a
sole edge: the ZMP locks at a corner and the robot pivots on it like one rigid
body.  A real foot cannot do that while flat: the ankle torque is bounded by
where the centre of pressure (CoP) can be, i.e. inside the sole.  With
``PlantConfig.ankle_torque_limit`` (default on) the ankle pitch and roll
joints use DART ``SERVO`` actuators instead (the constraint solver tracks the
same velocity command, but only within the joint force limits), and before
every control period the limits of a foot that was in contact are set from the
ground force f (sole frame, averaged over the previous period) so that the CoP
stays inside the sole shrunk by ``ankle_cop_margin``.  For an ankle at height
h above the sole and a CoP at (r_x, r_y) from the ankle's ground projection,
the quasi-static moment balance of the foot gives the ankle torque on it

    tau_pitch = r_x f_z + h f_x,     tau_roll = -r_y f_z - h f_y,

so r_x in [x_min, x_max] (the sole box edges, times the margin) bounds
tau_pitch to [x_min f_z + h f_x, x_max f_z + h f_x], and likewise for roll
(HRP-4: h = 0.093 m, sole 0.25 x 0.13 m, x in +-0.125 m, y in [-0.055, 0.075] m
on the left sole, mirrored on the right; with f_z = m g = 393 N: +-49 N m
pitch, -29..+22 N m roll at the default margin 1).  Beyond that the ankle
yields: the body rotates over a flat foot and the CoP saturates at the sole
edge, the LIP picture of a ZMP at the edge of the support polygon, instead of
the foot tipping.  A foot without contact (swing) keeps unlimited torque, as
before.  This stands for an ideal foot-flat stabilizer (ankle admittance / ZMP
damping), not for the HRP-4 motor ratings (163 N m pitch, 42 N m roll, above
the tipping torques).

Limits of the model: the force is the previous period's (one period of lag)
and the balance is quasi-static, so at margin 1 a sole can still lift by a
fraction of a degree (half the paper's push in single support: 0.4 deg
instead of 4 deg without the limits); in double support the feet can still
tip together (the closed chain through the kinematically driven legs).  A
margin below 1 keeps the soles flatter but the kinematic whole-body
controller does not know the limits, and the measured ZMP of normal walking
already reaches the sole edges at contact changes: with 0.9 or 0.95 some
10 s IS-MPC walks fall, so the default is 1 (the physical bound itself).

Torque control
--------------
With ``PlantConfig.controller = "torque"`` the joints use DART ``FORCE``
actuators and the inverse-dynamics QP of ``cosim.id_wbc`` computes their
torques from the generator's CoM acceleration, feet and torso references,
the contact forces at the corners of the stance soles being decision variables
(friction pyramid, unilateral): the CoP is bounded by the forces themselves, so
the CoP-based ankle limits above (and ``ankle_torque_limit``) do not apply.  The
QP is solved every ``IDGains.qp_every`` DART steps (default 1: every step) and
its torques are held in between.  It keeps the joints within the URDF's
position limits (acceleration bounds, ``IDGains.joint_limit_horizon``; the
velocity controller clips its joint velocity commands instead):
``joint_limit_violation()`` reports how far they are beyond, and the
co-simulation summary its largest value.  At DART step i = 0..n-1 of a period, with
s = T - i dt the time left to the end of the period (where the references are):

    CoM    c* = c_ref - s v_ref + s^2/2 a_ref - s^3/6 j,  cd* = v_ref - s a_ref + s^2/2 j,
           cdd* = a_ref - (s - dt_h/2) j,                   j = com_jerk
    feet   p* = p_ref - s v_ref + s^2/2 a_f,    v* = v_ref - s a_f,     a_f = (v_ref - v_ref,prev) / T
    yaws   psi* = psi_ref - s r,  r = (psi_ref - psi_ref,prev) / T  (feet, torso)

(the CoM on the references' constant jerk j, the LIP's acceleration changing over
the period, ``PlantConfig.com_jerk_feedforward``, j = 0 without it; cdd* is the
mean over the dt_h = qp_every dt the QP's torques are held; the feet on a
constant acceleration; ``v_ref,prev`` and ``psi_ref,prev``, the
previous period's references, i.e. the references at the current time, are the
controller memory kept in ``PlantState.controller_memory``).  The feet
references and measurements are the centres of the soles' bottom faces
(``PlantConfig.feet_at_sole_centre``), converted to the sole frames here.  A foot is a
contact of the QP while its reference velocity is zero and DART reports a
contact on its sole in the last DART step (any force: a stance sole the QP
happens to unload stays a support).  ``control_enabled = False`` switches the
joints back to ``VELOCITY`` actuators with zero command (the stiff robot of the
velocity plant).  The default DART step is 5 ms for both controllers
(``DEFAULT_INTERNAL_DT``): contact is stable with it, and 2 ms neither improved
the walk nor the push recovery (measured on push_recovery).

Events
------
``obstacle_contact`` (a sole touches an obstacle box) and ``sole_sole_contact``
(the two sole boxes touch) are recorded at the onset of the contact (after
``PlantConfig.contact_event_gap`` without it), with the world time and the
contact point.  Sole-sole contact is detected only: the soles do not collide
with each other in the physics (both are driven by velocity-controlled legs of
the same skeleton; a self-contact cannot be resolved by the contact solver and
makes DART diverge). ``fall`` is recorded once, when the base
height drops below ``PlantConfig.fall_base_height``, the torso tilt exceeds
``PlantConfig.fall_tilt_deg`` or the CoM speed exceeds
``PlantConfig.fall_com_speed``; ``plant.fallen`` then stays True.  Stepping after
a fall is allowed (the caller decides when to stop).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

import dartpy as dart
import numpy as np

from cosim import CONTROLLERS
from cosim.id_wbc import IDGains, IDTargets, InverseDynamicsController
from cosim.wbc import TaskTargets, WBCGains, WholeBodyController, rotz, rotz_stack, rpy_of, yaw_of

__all__ = [
    "CONTROLLERS",
    "DEFAULT_INTERNAL_DT",
    "HRP4_INITIAL_POSE_DEG",
    "PAPER_OBSTACLE_SIZE",
    "HRP4Plant",
    "Measurement",
    "PlantConfig",
    "PlantEvent",
    "PlantState",
    "TaskReferences",
    "default_urdf_path",
]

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


def default_urdf_path() -> Path:
    """The HRP-4 model shipped with the package (``cosim/models/hrp4.urdf``)."""
    return Path(str(resources.files("cosim") / "models" / "hrp4.urdf"))


# --------------------------------------------------------------------------- data classes
def _vec(name: str, value: Any, n: int) -> np.ndarray:
    try:
        a = np.array(value, dtype=float).reshape(-1)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name}: expected {n} real numbers, got {value!r}") from exc
    if a.shape != (n,):
        raise ValueError(f"{name}: expected shape ({n},), got {np.shape(value)}")
    if not np.isfinite(a).all():
        raise ValueError(f"{name}: must be finite, got {a.tolist()}")
    return a


def _vectors_3(obj: Any, names: Sequence[str], owner: str) -> np.ndarray:
    """The attributes ``names`` of ``obj`` as finite floats, one row each: (len(names), 3) (a copy).

    All of them are converted in one numpy call; if that fails (a wrong shape,
    a non-number, a non-finite value) ``_vec`` converts them one by one and
    raises with the offending name.
    """
    try:
        stacked = np.array([getattr(obj, name) for name in names], dtype=float)
    except (TypeError, ValueError):
        stacked = None
    if stacked is not None and stacked.shape == (len(names), 3) and np.isfinite(stacked).all():
        return stacked
    return np.array([_vec(f"{owner}.{name}", getattr(obj, name), 3) for name in names])


def _scalar(name: str, value: Any) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name}: expected a real number, got {value!r}") from exc
    if not math.isfinite(v):
        raise ValueError(f"{name}: must be finite, got {v}")
    return v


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
            with DART FORCE actuators (module docstring, "Torque control");
            "velocity": the velocity-level WBC (``cosim.wbc``) with DART
            VELOCITY actuators (faster, less robust: module docstring).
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
            contact to what keeps its CoP inside the sole (module docstring,
            "Stance-ankle torque limits"); False = unlimited ankle torque.
        ankle_cop_margin: fraction (0, 1] of the sole's extent, measured from
            the ankle's ground projection, the CoP may use under those limits
            (1 = the sole edges; below 1 normal walking can fail, see above).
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
        if not isinstance(self.contact_event_gap, (int, float)) or not self.contact_event_gap >= 0.0:
            raise ValueError(f"PlantConfig.contact_event_gap: must be >= 0, got {self.contact_event_gap!r}")
        for name in positive + ["friction"]:
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                raise ValueError(f"PlantConfig.{name}: must be a finite number, got {v!r}")
            if name in positive and v <= 0.0:
                raise ValueError(f"PlantConfig.{name}: must be > 0, got {v!r}")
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
            _scalar(f"PlantConfig.initial_pose_deg[{k!r}]", v)

    @property
    def steps_per_period(self) -> int:
        """Number of DART steps per control period."""
        return int(round(self.control_period / self.internal_dt))


@dataclass
class Measurement:
    """What the plant measures at ``time`` (world frame, SI units).

    Foot positions are the sole frame origins (bottom of the sole boxes); yaws
    are ZYX yaws [rad]; ``base_rpy`` is (roll, pitch, yaw) of the root body.
    """

    time: float
    com_pos: np.ndarray
    com_vel: np.ndarray
    zmp: np.ndarray
    lfoot_pos: np.ndarray
    rfoot_pos: np.ndarray
    lfoot_yaw: float
    rfoot_yaw: float
    contact_left: bool
    contact_right: bool
    base_pos: np.ndarray
    base_rpy: np.ndarray


@dataclass
class TaskReferences:
    """Task-space references for one control period (world frame, SI units).

    They are the desired values at the end of the period (t_k + T), as the
    IS-MPC produces them; see ``HRP4Plant.step``.  Arrays are converted to
    float (3,) arrays and checked (finite, right shape) on construction.
    """

    com_pos: np.ndarray
    com_vel: np.ndarray
    com_acc: np.ndarray
    lfoot_pos: np.ndarray
    lfoot_vel: np.ndarray
    lfoot_yaw: float
    rfoot_pos: np.ndarray
    rfoot_vel: np.ndarray
    rfoot_yaw: float
    torso_yaw: float
    #: the CoM jerk over the period [m/s^3] (the LIP's: eta^2 (com_vel - zmp_vel), constant while
    #: the ZMP velocity is); 0 = the acceleration held (``PlantConfig.com_jerk_feedforward``)
    com_jerk: np.ndarray = field(default_factory=lambda: np.zeros(3))

    _VECTORS = ("com_pos", "com_vel", "com_acc", "lfoot_pos", "lfoot_vel", "rfoot_pos", "rfoot_vel", "com_jerk")
    _SCALARS = ("lfoot_yaw", "rfoot_yaw", "torso_yaw")

    def __post_init__(self) -> None:
        for name, v in zip(self._VECTORS, _vectors_3(self, self._VECTORS, "TaskReferences")):
            setattr(self, name, v)
        for name in self._SCALARS:
            setattr(self, name, _scalar(f"TaskReferences.{name}", getattr(self, name)))

    @classmethod
    def standing(cls, m: Measurement) -> "TaskReferences":
        """References that hold the measured pose: CoM and feet where they are, zero velocity.

        The CoM reference is the measured CoM; use it with the initial measurement
        to stand still.
        """
        z = np.zeros(3)
        return cls(
            com_pos=m.com_pos.copy(), com_vel=z, com_acc=z,
            lfoot_pos=m.lfoot_pos.copy(), lfoot_vel=z, lfoot_yaw=m.lfoot_yaw,
            rfoot_pos=m.rfoot_pos.copy(), rfoot_vel=z, rfoot_yaw=m.rfoot_yaw,
            torso_yaw=_mean_angle(m.lfoot_yaw, m.rfoot_yaw),
        )  # fmt: skip

    @classmethod
    def from_mpc_output(cls, out: Any, torso_yaw: float | None = None) -> "TaskReferences":
        """Build from an ``ismpc_core`` ``MPCOutput`` (``com_pos_ref``, ``lfoot_pos_ref``...).

        ``torso_yaw`` defaults to the mean of the two foot yaw references.
        """
        ly, ry = float(out.lfoot_yaw_ref), float(out.rfoot_yaw_ref)
        return cls(
            com_pos=out.com_pos_ref, com_vel=out.com_vel_ref, com_acc=out.com_acc_ref,
            lfoot_pos=out.lfoot_pos_ref, lfoot_vel=out.lfoot_vel_ref, lfoot_yaw=ly,
            rfoot_pos=out.rfoot_pos_ref, rfoot_vel=out.rfoot_vel_ref, rfoot_yaw=ry,
            torso_yaw=_mean_angle(ly, ry) if torso_yaw is None else torso_yaw,
        )  # fmt: skip


@dataclass(frozen=True)
class PlantEvent:
    """Something that happened in the simulation.

    Attributes:
        kind: "obstacle_contact", "sole_sole_contact" or "fall".
        time: world time [s].
        position: where (contact point, or base position for a fall) [m].
        detail: which sole / obstacle, or the fall criterion.
    """

    kind: str
    time: float
    position: tuple[float, float, float]
    detail: str = ""


@dataclass
class _Push:
    body: str
    force: np.ndarray
    remaining_steps: int


@dataclass(frozen=True)
class PlantState:
    """Everything ``HRP4Plant.restore_state`` needs for a bit-identical replay."""

    positions: np.ndarray
    velocities: np.ndarray
    time: float
    step_count: int
    measurement: Measurement
    last_zmp: np.ndarray
    pushes: tuple[tuple[str, tuple[float, float, float], int], ...]
    events: tuple[PlantEvent, ...]
    active_contacts: tuple[tuple[tuple[str, str], float], ...]
    fallen: bool
    control_enabled: bool
    #: period-averaged ground force on each sole (2, 3) [N], sets the ankle torque limits
    foot_forces: tuple[tuple[float, float, float], ...] = ()
    #: torque controller: the previous period's feet velocity references (6,) [m/s] and the
    #: left / right foot and torso yaw references (3,) [rad] (feed-forward accelerations)
    controller_memory: tuple[float, ...] = ()


def _copy_measurement(m: Measurement) -> Measurement:
    """Copy of a measurement with its own arrays (cheaper than copy.deepcopy)."""
    return Measurement(
        m.time, m.com_pos.copy(), m.com_vel.copy(), m.zmp.copy(), m.lfoot_pos.copy(),
        m.rfoot_pos.copy(), m.lfoot_yaw, m.rfoot_yaw, m.contact_left, m.contact_right,
        m.base_pos.copy(), m.base_rpy.copy(),
    )  # fmt: skip


def _shifted(p: list[float], v: list[float], a: list[float], s: float, h: float) -> list[float]:
    """Position and velocity s earlier under the constant acceleration a: p - s v + h a, v - s a (h = s^2 / 2)."""
    return [
        p[0] - s * v[0] + h * a[0], p[1] - s * v[1] + h * a[1], p[2] - s * v[2] + h * a[2],
        v[0] - s * a[0], v[1] - s * a[1], v[2] - s * a[2],
    ]  # fmt: skip


def _shifted_cubic(p: list[float], v: list[float], a: list[float], j: list[float], s: float, h: float) -> list[float]:
    """Position, velocity and acceleration s earlier under the constant jerk j (h = s^2 / 2):
    p - s v + h a - s h j / 3, v - s a + h j, a - s j."""
    g = s * h / 3.0
    return [
        p[0] - s * v[0] + h * a[0] - g * j[0], p[1] - s * v[1] + h * a[1] - g * j[1],
        p[2] - s * v[2] + h * a[2] - g * j[2],
        v[0] - s * a[0] + h * j[0], v[1] - s * a[1] + h * j[1], v[2] - s * a[2] + h * j[2],
        a[0] - s * j[0], a[1] - s * j[1], a[2] - s * j[2],
    ]  # fmt: skip


def _frame_origin(p: list[float], yaw: float, offset: tuple[float, float, float]) -> list[float]:
    """The sole frame's origin for the referenced point ``p`` of the sole (``offset`` in the sole
    frame, ``PlantConfig.feet_at_sole_centre``) at yaw ``yaw`` (a flat sole) [m]."""
    c, s = math.cos(yaw), math.sin(yaw)
    return [p[0] - (c * offset[0] - s * offset[1]), p[1] - (s * offset[0] + c * offset[1]), p[2] - offset[2]]


def _mean_angle(a: float, b: float) -> float:
    return a + 0.5 * math.atan2(math.sin(b - a), math.cos(b - a))


@dataclass
class _ContactSums:
    """Sums over the robot-environment contacts of the DART steps of one period (world frame).

    ``fz`` = sum f_z [N], ``mx`` = sum (x f_z - z f_x), ``my`` = sum (y f_z - z f_y)
    [N m] (the ZMP numerators, module docstring), ``grf`` the total force and
    ``feet`` the force on the left / right sole [N]; Python floats.
    """

    fz: float = 0.0
    mx: float = 0.0
    my: float = 0.0
    grf: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])
    feet: list[list[float]] = field(default_factory=lambda: [[0.0, 0.0, 0.0], [0.0, 0.0, 0.0]])


# --------------------------------------------------------------------------- the plant
_GROUND = "ground"
_OBSTACLE = "obstacle"
_SOLE = "sole"


class HRP4Plant:
    """Headless DART HRP-4 (or any biped URDF with sole frames) under whole-body control.

    Args:
        config: plant settings (default ``PlantConfig()``).
        obstacles: static boxes on the ground, each ``((x, y), (sx, sy, sz))``
            [m] (centre on the ground, size); e.g. ``((0.5, 0.1), PAPER_OBSTACLE_SIZE)``.

    The robot starts in ``config.initial_pose_deg`` with both soles on the ground
    (z = 0), base at the world origin in x, y.
    """

    def __init__(self, config: PlantConfig | None = None, obstacles: Sequence[ObstacleSpec] = ()) -> None:
        self.config = config if config is not None else PlantConfig()
        self._obstacles = [self._check_obstacle(i, o) for i, o in enumerate(obstacles)]
        self._world = dart.simulation.World()
        self._world.setTimeStep(self.config.internal_dt)
        self._world.setGravity(np.array([0.0, 0.0, -9.81]))
        self._shape_roles: dict[str, tuple[str, Any]] = {}
        self._role_cache: dict[Any, tuple[str, Any] | None] = {}
        self._build_ground()
        self._build_obstacles()
        self._skel = self._load_robot()
        self._world.addSkeleton(self._skel)
        self._build_sole_groups()
        self._mass = float(self._skel.getMass())
        self._pose_robot()
        # sole-frame offsets of the points the feet are measured and referenced at (x, y, 0) [m]
        self._foot_offsets = tuple(
            (float(c[0]), float(c[1]), 0.0) if self.config.feet_at_sole_centre else (0.0, 0.0, 0.0)
            for c in (self._sole_corners(sole).mean(axis=0) for sole in (self._lsole, self._rsole)))
        q = self._skel.getPositions()
        vlim = np.minimum(np.abs(self._skel.getVelocityLowerLimits()[6:]), self._skel.getVelocityUpperLimits()[6:])
        vlim = np.where(np.isfinite(vlim) & (vlim > 0.0), vlim, 5.0)
        self._wbc = WholeBodyController(
            self._skel, self.config.gains, self._lsole, self._rsole, self._torso, q[6:], vlim
        )
        self._torque = self.config.controller == "torque"
        self._idc: InverseDynamicsController | None = None
        # torque controller memory: the previous period's references (feet velocities, yaws)
        self._prev_refs = self._initial_prev_refs()
        self._last_id: Any = None  # the last IDSolution (for inspection and tests)
        self._joint_actuator = "velocity"
        if self._torque:
            self._idc = self._make_id_controller(q[6:])
            self._set_joint_actuators("force")
        # one row of DART commands per internal step (floating base: 0)
        self._commands = np.zeros((self.config.steps_per_period, self._skel.getNumDofs()))
        self._pushes: list[_Push] = []
        self._ext_forces = False  # the plant has set external forces since it last cleared them
        self._events: list[PlantEvent] = []
        # last time [s] each (sole, obstacle) / sole-sole contact was seen
        self._active_contacts: dict[tuple[str, str], float] = {}
        self._fallen = False
        self._step_count = 0
        self.control_enabled = bool(self.config.control_enabled)
        self._last_zmp = self._skel.getCOM()[:2].copy()
        self._last_grf = np.zeros(3)
        self._contact = (True, True)
        # a sole had a DART contact (any force) in the last DART step (torque controller's stance)
        self._touching = (True, True)
        # ground force on the (left, right) sole, world frame, averaged over the last period [N]
        self._foot_forces = np.zeros((2, 3))
        self._ankles = self._setup_ankles() if self.config.ankle_torque_limit and not self._torque else []
        self._measurement = self._measure()
        self._initial_measurement = self._measurement
        # joint position limits [rad or m] of the actuated DoFs (for joint_limit_violation)
        self._q_lo = np.asarray(self._skel.getPositionLowerLimits(), dtype=float)[6:]
        self._q_hi = np.asarray(self._skel.getPositionUpperLimits(), dtype=float)[6:]

    # ------------------------------------------------------------------ construction
    @staticmethod
    def _check_obstacle(i: int, spec: ObstacleSpec) -> tuple[np.ndarray, np.ndarray]:
        try:
            center, size = spec
        except (TypeError, ValueError) as exc:
            raise ValueError(f"obstacles[{i}]: expected ((x, y), (sx, sy, sz)), got {spec!r}") from exc
        c = _vec(f"obstacles[{i}] centre", center, 2)
        s = _vec(f"obstacles[{i}] size", size, 3)
        if np.any(s <= 0.0):
            raise ValueError(f"obstacles[{i}] size: must be > 0, got {s.tolist()}")
        return c, s

    def _static_box(self, name: str, size: np.ndarray, center: np.ndarray, role: tuple[str, Any]) -> None:
        skel = dart.dynamics.Skeleton(name)
        joint, body = skel.createWeldJointAndBodyNodePair()
        body.setName(name)
        T = dart.math.Isometry3()
        T.set_translation(np.asarray(center, dtype=float))
        joint.setTransformFromParentBodyNode(T)
        node = body.createShapeNode(dart.dynamics.BoxShape(np.asarray(size, dtype=float)))
        node.setName(f"{name}_box")
        node.createVisualAspect()
        node.createCollisionAspect()
        node.createDynamicsAspect().setFrictionCoeff(self.config.friction)
        self._shape_roles[node.getName()] = role
        self._world.addSkeleton(skel)

    def _build_ground(self) -> None:
        s = self.config.ground_size
        self._static_box(_GROUND, np.array([s, s, 1.0]), np.array([0.0, 0.0, -0.5]), (_GROUND, None))

    def _build_obstacles(self) -> None:
        for i, (c, s) in enumerate(self._obstacles):
            self._static_box(f"obstacle_{i}", s, np.array([c[0], c[1], 0.5 * s[2]]), (_OBSTACLE, i))

    def _load_robot(self):
        cfg = self.config
        path = Path(cfg.urdf_path) if cfg.urdf_path is not None else default_urdf_path()
        path = path.expanduser().resolve()
        if not path.is_file():
            raise ValueError(f"PlantConfig.urdf_path: no such file {path}")
        skel = dart.utils.DartLoader().parseSkeleton(str(path))
        if skel is None:
            raise ValueError(f"PlantConfig.urdf_path: DART could not parse {path} (see the messages above)")
        if not isinstance(skel.getRootJoint(), dart.dynamics.FreeJoint):
            raise ValueError(f"{path}: the root joint must be floating (got {type(skel.getRootJoint()).__name__})")
        names = {skel.getBodyNode(i).getName() for i in range(skel.getNumBodyNodes())}
        missing = [n for n in (*cfg.sole_bodies, cfg.torso_body) if n not in names]
        if missing:
            raise ValueError(
                f"{path}: bodies {missing} not found; set PlantConfig.sole_bodies / torso_body "
                f"to the names of the sole frames and the torso of this robot"
            )
        self._lsole = skel.getBodyNode(cfg.sole_bodies[0])
        self._rsole = skel.getBodyNode(cfg.sole_bodies[1])
        self._torso = skel.getBodyNode(cfg.torso_body)
        self._base = skel.getRootBodyNode()
        side = {cfg.sole_bodies[0]: "left", cfg.sole_bodies[1]: "right"}
        self._sole_boxes: list[tuple[Any, Any]] = []
        for i in range(skel.getNumBodyNodes()):
            bn = skel.getBodyNode(i)
            for sn in bn.getShapeNodes():
                if not sn.hasCollisionAspect():
                    continue
                if bn.getName() not in side:
                    raise ValueError(
                        f"{path}: body {bn.getName()!r} has a collision shape; only the sole frames "
                        f"{cfg.sole_bodies} may collide (mesh collisions are slow and jittery)"
                    )
                (sn.getDynamicsAspect() or sn.createDynamicsAspect()).setFrictionCoeff(cfg.friction)
                self._shape_roles[sn.getName()] = (_SOLE, side[bn.getName()])
                self._sole_boxes.append((bn, sn))
        if {r[1] for r in self._shape_roles.values() if r[0] == _SOLE} != {"left", "right"}:
            raise ValueError(f"{path}: both sole frames {cfg.sole_bodies} need a collision shape")
        for j in range(1, skel.getNumJoints()):
            joint = skel.getJoint(j)
            if joint.getNumDofs() > 0:
                joint.setActuatorType(dart.dynamics.ActuatorType.VELOCITY)
        return skel

    def _set_joint_actuators(self, kind: str) -> None:
        """All actuated joints FORCE ("force", torque control) or VELOCITY ("velocity")."""
        if kind == self._joint_actuator:
            return
        t = dart.dynamics.ActuatorType.FORCE if kind == "force" else dart.dynamics.ActuatorType.VELOCITY
        for j in range(1, self._skel.getNumJoints()):
            joint = self._skel.getJoint(j)
            if joint.getNumDofs() > 0:
                joint.setActuatorType(t)
        self._joint_actuator = kind

    def _sole_corners(self, sole) -> np.ndarray:
        """The 4 bottom corners of a sole's collision box, in the sole body frame (4, 3) [m]."""
        box = next(sn for bn, sn in self._sole_boxes if bn.getName() == sole.getName())
        half = 0.5 * np.asarray(box.getShape().getSize())
        corners = np.array([[sx, sy, -1.0] for sx in (-1, 1) for sy in (-1, 1)]) * half
        Tb = box.getRelativeTransform()  # box in the sole body frame
        return corners @ Tb.rotation().T + Tb.translation()

    def _make_id_controller(self, posture: np.ndarray) -> InverseDynamicsController:
        lim = np.asarray(self._skel.getForceUpperLimits()[6:], dtype=float)
        lim = np.where(np.isfinite(lim) & (lim > 0.0), lim, np.inf)
        return InverseDynamicsController(
            self._skel, self.config.id_gains, self._lsole, self._rsole, self._torso,
            (self._sole_corners(self._lsole), self._sole_corners(self._rsole)),
            posture, self.config.friction, lim,
        )  # fmt: skip

    def _initial_prev_refs(self) -> np.ndarray:
        """Torque-controller memory before the first period: feet at rest, current yaws."""
        ly = yaw_of(self._lsole.getWorldTransform().rotation())
        ry = yaw_of(self._rsole.getWorldTransform().rotation())
        return np.array([0.0] * 6 + [ly, ry, _mean_angle(ly, ry)])

    def _build_sole_groups(self) -> None:
        """Collision groups of the left / right sole boxes, for sole-sole contact *detection*.

        The robot's self-collision is off in the physics: both soles are moved by
        velocity-controlled legs of the same skeleton, so the contact solver could
        only push the base (which moves both feet alike) and a deep sole-sole
        penetration makes DART diverge.  Sole-sole contact is an event only.
        """
        detector = self._world.getConstraintSolver().getCollisionDetector()
        groups = {}
        for side in ("left", "right"):
            g = detector.createCollisionGroup()
            for _bn, sn in self._sole_boxes:
                if self._shape_roles[sn.getName()][1] == side:
                    g.addShapeFrame(sn)
            groups[side] = g
        self._sole_groups = (groups["left"], groups["right"])
        self._sole_option = dart.collision.CollisionOption()
        self._sole_option.maxNumContacts = 1
        self._sole_result = dart.collision.CollisionResult()

    def _setup_ankles(self) -> list[tuple[Any, float, tuple[float, float], Any, float, tuple[float, float], float, Any]]:
        """Ankle pitch / roll DoFs of each sole and their CoP-based torque bounds (module docstring).

        For each sole: the first two one-DoF joints above the sole frame, told apart
        by their axis in the sole frame (~y: pitch, ~x: roll), switched to SERVO
        actuators.  Returns per sole (pitch dof, axis sign, (x_min, x_max), roll
        dof, axis sign, (y_min, y_max), ankle height h, sole body): CoP bounds
        relative to the ankle's ground projection, already shrunk by the margin.
        """
        cfg = self.config
        out = []
        for sole in (self._lsole, self._rsole):
            box = next(sn for bn, sn in self._sole_boxes if bn.getName() == sole.getName())
            Ts = sole.getWorldTransform()
            Rs = Ts.rotation()
            Tb = box.getWorldTransform()
            half = 0.5 * np.asarray(box.getShape().getSize())
            corners = np.array([[sx, sy, -1.0] for sx in (-1, 1) for sy in (-1, 1)]) * half
            bottom = (corners @ Tb.rotation().T + Tb.translation() - Ts.translation()) @ Rs  # sole frame
            found: dict[str, tuple[Any, float, np.ndarray]] = {}
            bn = sole
            while bn is not None and len(found) < 2:
                joint = bn.getParentJoint()
                if joint.getNumDofs() == 1 and isinstance(joint, dart.dynamics.RevoluteJoint):
                    Tj = bn.getWorldTransform().matrix() @ joint.getTransformFromChildBodyNode().matrix()
                    axis = Rs.T @ (Tj[:3, :3] @ np.asarray(joint.getAxis()))
                    origin = Rs.T @ (Tj[:3, 3] - Ts.translation())
                    for name, k in (("pitch", 1), ("roll", 0)):
                        if name not in found and abs(axis[k]) > 0.9:
                            found[name] = (joint, math.copysign(1.0, axis[k]), origin)
                elif joint.getNumDofs() > 0:
                    break
                bn = bn.getParentBodyNode()
            if set(found) != {"pitch", "roll"}:
                raise ValueError(
                    f"ankle_torque_limit: no ankle pitch (y) and roll (x) joints just above {sole.getName()!r}; "
                    "set PlantConfig.ankle_torque_limit = False for this robot"
                )
            a = found["pitch"][2]  # ankle point in the sole frame
            h = float(a[2] - np.mean(bottom[:, 2]))
            m = cfg.ankle_cop_margin
            xb = (m * float(np.min(bottom[:, 0]) - a[0]), m * float(np.max(bottom[:, 0]) - a[0]))
            yb = (m * float(np.min(bottom[:, 1]) - a[1]), m * float(np.max(bottom[:, 1]) - a[1]))
            dofs = []
            for name in ("pitch", "roll"):
                joint, sign, _ = found[name]
                joint.setActuatorType(dart.dynamics.ActuatorType.SERVO)
                dofs.append((self._skel.getDof(joint.getDofName(0)), sign))
            out.append((dofs[0][0], dofs[0][1], xb, dofs[1][0], dofs[1][1], yb, h, sole))
        return out

    def _set_ankle_limits(self) -> None:
        """Ankle torque limits of this period from the feet's ground forces of the last one."""
        thr = self.config.contact_threshold
        for i, (pdof, psign, (x0, x1), rdof, rsign, (y0, y1), h, sole) in enumerate(self._ankles):
            f = sole.getTransform().rotation().T @ self._foot_forces[i]  # world rotation
            if f[2] > thr:
                lo_p, hi_p = x0 * f[2] + h * f[0], x1 * f[2] + h * f[0]
                lo_r, hi_r = -y1 * f[2] - h * f[1], -y0 * f[2] - h * f[1]
            else:  # swing foot: unlimited, as a VELOCITY actuator
                lo_p = lo_r = -math.inf
                hi_p = hi_r = math.inf
            for dof, sign, lo, hi in ((pdof, psign, lo_p, hi_p), (rdof, rsign, lo_r, hi_r)):
                if sign < 0.0:
                    lo, hi = -hi, -lo
                dof.setForceLowerLimit(lo)
                dof.setForceUpperLimit(hi)

    def _pose_robot(self) -> None:
        """Initial joint angles, then lift the base so that the lowest sole point is at z = 0."""
        skel = self._skel
        q = np.zeros(skel.getNumDofs())
        for name, deg in self.config.initial_pose_deg.items():
            try:
                dof = skel.getDof(name)
            except Exception:  # pragma: no cover - pybind may raise instead of returning None
                dof = None
            if dof is None:
                raise ValueError(f"PlantConfig.initial_pose_deg: the robot has no joint {name!r}")
            q[dof.getIndexInSkeleton()] = math.radians(deg)
        skel.setPositions(q)
        skel.setVelocities(np.zeros_like(q))
        zmin = min(self._lowest_point(bn, sn) for bn, sn in self._sole_boxes)
        q[5] -= zmin
        skel.setPositions(q)

    @staticmethod
    def _lowest_point(bn, sn) -> float:
        """Lowest z [m] of the corners of a box collision shape."""
        shape = sn.getShape()
        if not isinstance(shape, dart.dynamics.BoxShape):
            raise ValueError(f"sole collision shape {sn.getName()!r} must be a box")
        half = 0.5 * np.asarray(shape.getSize())
        corners = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)]) * half
        T = sn.getWorldTransform()
        return float(np.min((corners @ T.rotation().T + T.translation())[:, 2]))

    # ------------------------------------------------------------------ properties
    @property
    def world(self):
        """The DART world (read it; do not step or modify it from outside)."""
        return self._world

    @property
    def skeleton(self):
        """The robot skeleton (read only)."""
        return self._skel

    @property
    def mass(self) -> float:
        """Total robot mass [kg]."""
        return self._mass

    @property
    def time(self) -> float:
        """World time [s]."""
        return float(self._world.getTime())

    @property
    def events(self) -> list[PlantEvent]:
        """Events so far (a copy)."""
        return list(self._events)

    @property
    def fallen(self) -> bool:
        """True once a fall has been detected."""
        return self._fallen

    @property
    def ground_reaction_force(self) -> np.ndarray:
        """Total environment force on the robot, averaged over the last control period (3,) [N]."""
        return self._last_grf.copy()

    @property
    def initial_measurement(self) -> Measurement:
        """The measurement at construction (initial pose)."""
        return _copy_measurement(self._initial_measurement)

    # ------------------------------------------------------------------ interface
    def measure(self) -> Measurement:
        """Measurement at the current time (the one returned by the last ``step``)."""
        return _copy_measurement(self._measurement)

    def joint_limit_violation(self) -> tuple[float, str]:
        """How far the joints are beyond their position limits now: the largest excess [rad]
        and that DoF's name (0.0 and "" when every joint is within its limits).

        Both controllers keep them within: the torque one with acceleration bounds
        (``IDGains.joint_limit_horizon``), the velocity one by clipping its commands."""
        q = self._skel.getPositions()[6:]
        excess = np.maximum(self._q_lo - q, q - self._q_hi)
        i = int(np.argmax(excess))
        if not excess[i] > 0.0:
            return 0.0, ""
        return float(excess[i]), self._skel.getDof(6 + i).getName()

    def apply_push(self, force: Sequence[float], duration: float, body: str = "torso") -> None:
        """Apply ``force`` [N] (world frame) at the CoM of ``body`` for ``duration`` [s].

        The force is re-applied at every internal DART step, starting with the next
        one, for ``round(duration / internal_dt)`` steps (at least one), so the
        impulse is force * that number * internal_dt.  Several pushes add up.
        """
        f = _vec("apply_push force", force, 3)
        d = _scalar("apply_push duration", duration)
        n = int(round(d / self.config.internal_dt))
        if d <= 0.0 or n < 1:
            raise ValueError(
                f"apply_push duration: must be >= internal_dt/2 = {self.config.internal_dt / 2} s, got {d}"
            )
        if not self._skel.getBodyNode(body):
            raise ValueError(f"apply_push body: the robot has no body {body!r}")
        self._pushes.append(_Push(body, f, n))

    def step(self, refs: TaskReferences) -> Measurement:
        """Advance one control period under the whole-body controller; return the new measurement.

        ``refs`` are the desired values at the end of the period.  The feedback
        terms compare the current positions with the references shifted back to
        the current time, p - T v + T^2/2 a (feet: p - T v); the CoM feed-forward
        velocity is ramped over the n DART steps of the period, v - (n - i) dt a
        for step i = 1..n (see ``cosim.wbc``), so that the measured CoM velocity
        at the end of the period is v.  When the references come from a gait
        generator that starts from the measured state (c_ref = c + T c_dot +
        T^2/2 a, v = c_dot + T a) the feedback error is then zero and the CoM
        ends the period at v exactly and (n/2) dt^2 a ahead of c_ref (about 5 um
        for a = 0.2 m/s^2: DART's semi-implicit Euler integrates positions with
        the new velocities), which the next reference absorbs.

        Raises:
            ValueError: a reference that is not finite or has an absurd magnitude
                (see ``PlantConfig.max_reference_*``); DART is not touched then.
        """
        if self._torque:
            return self._step_torque(refs)
        targets = self._targets(refs)
        n = self.config.steps_per_period
        if self.control_enabled:
            self._commands[:, 6:] = self._wbc.compute(targets, n, self.config.internal_dt)
        else:
            self._commands[:] = 0.0
        self._simulate_period()
        return self.measure()

    def _step_torque(self, refs: TaskReferences) -> Measurement:
        """``step`` with the inverse-dynamics controller (module docstring, "Torque control")."""
        vecs, r = self._validated(refs)
        if not self.control_enabled:
            self._set_joint_actuators("velocity")
            self._commands[:] = 0.0
            self._simulate_period()
            return self.measure()
        self._set_joint_actuators("force")
        cfg = self.config
        T, dt = cfg.control_period, cfg.internal_dt
        every = cfg.id_gains.qp_every
        # the references' 3-vectors (r) and the controller memory as Python floats: the targets
        # of each QP are a few element-wise operations on them (numpy calls on 3-vectors cost more)
        prev = self._prev_refs.tolist()
        yaws = [float(refs.lfoot_yaw), float(refs.rfoot_yaw), float(refs.torso_yaw)]
        # feed-forward foot accelerations a_f = (v_ref - v_ref,prev) / T and yaw rates (module docstring)
        vel_f = (r["lfoot_vel"], r["rfoot_vel"])
        acc_f = [[(v - v0) / T for v, v0 in zip(vel, prev[3 * j : 3 * j + 3])] for j, vel in enumerate(vel_f)]
        rate = [math.remainder(y - y0, 2.0 * math.pi) / T for y, y0 in zip(yaws, prev[6:9])]
        still = (not any(vel_f[0]), not any(vel_f[1]))
        c, cv, a = r["com_pos"], r["com_vel"], r["com_acc"]
        # CoM jerk over the period (PlantConfig.com_jerk_feedforward): the acceleration at the start
        # of the period is a_ref - T j, not a_ref
        jerk = r["com_jerk"] if cfg.com_jerk_feedforward else [0.0] * 3
        tau = np.zeros(self._skel.getNumDofs())
        # per foot: position and velocity references, feed-forward acceleration (list and array), angular velocity
        ff = acc_f[0] + [0.0, 0.0, rate[0]] + acc_f[1] + [0.0, 0.0, rate[1]]
        acc_l, w_l, acc_r, w_r = np.array(ff).reshape(4, 3)
        feet_refs = [
            (_frame_origin(r["lfoot_pos"], yaws[0], self._foot_offsets[0]), vel_f[0], acc_f[0], acc_l, w_l),
            (_frame_origin(r["rfoot_pos"], yaws[1], self._foot_offsets[1]), vel_f[1], acc_f[1], acc_r, w_r),
        ]

        def command(i: int) -> np.ndarray:
            if i % every == 0:
                s = T - i * dt  # time left to the end of the period, where the references are
                h = 0.5 * s * s
                # references shifted back by s (constant acceleration): x - s v + s^2/2 a and v - s a, for the
                # CoM and each foot, built as one (6, 3) array (rows: CoM, left, right foot; position, velocity)
                flat = _shifted_cubic(c, cv, a, jerk, s, h)
                # the QP's torques are held for `every` DART steps: aim at the mean of the (linearly
                # changing) acceleration over them, the value half-way, not the one at their start
                flat[6:9] = [x + 0.5 * every * dt * y for x, y in zip(flat[6:9], jerk)]
                for p, v, af, _, _ in feet_refs:
                    flat += _shifted(p, v, af, s, h)
                com_p, com_v, com_a, lfoot_p, lfoot_v, rfoot_p, rfoot_v = np.array(flat).reshape(7, 3)
                lfoot_r, rfoot_r, torso_r = rotz_stack([yaws[j] - s * rate[j] for j in range(3)])
                (_, _, _, lfoot_a, lfoot_w), (_, _, _, rfoot_a, rfoot_w) = feet_refs
                stance = (still[0] and self._touching[0], still[1] and self._touching[1])
                t = IDTargets(
                    com_p, com_v, com_a,
                    lfoot_p, lfoot_v, lfoot_a, lfoot_r, lfoot_w,
                    rfoot_p, rfoot_v, rfoot_a, rfoot_r, rfoot_w,
                    torso_rot=torso_r, base_rot=torso_r, lfoot_stance=stance[0], rfoot_stance=stance[1],
                )  # fmt: skip
                self._last_id = self._idc.compute(t)
                tau[6:] = self._last_id.tau
            return tau

        self._simulate_period(command)
        self._prev_refs = np.array(vel_f[0] + vel_f[1] + yaws)
        return self.measure()

    def save_state(self) -> PlantState:
        """Snapshot of everything that evolves (see ``PlantState``)."""
        return PlantState(
            positions=self._skel.getPositions().copy(),
            velocities=self._skel.getVelocities().copy(),
            time=float(self._world.getTime()),
            step_count=self._step_count,
            measurement=_copy_measurement(self._measurement),
            last_zmp=self._last_zmp.copy(),
            pushes=tuple((p.body, tuple(float(x) for x in p.force), p.remaining_steps) for p in self._pushes),
            events=tuple(self._events),
            active_contacts=tuple(self._active_contacts.items()),
            fallen=self._fallen,
            control_enabled=self.control_enabled,
            foot_forces=tuple(tuple(float(x) for x in f) for f in self._foot_forces),
            controller_memory=tuple(float(x) for x in self._prev_refs),
        )

    def restore_state(self, s: PlantState) -> None:
        """Return to a state from ``save_state`` (of a plant with the same config and obstacles)."""
        if not isinstance(s, PlantState):
            raise ValueError(f"restore_state: expected a PlantState, got {type(s).__name__}")
        if np.shape(s.positions) != (self._skel.getNumDofs(),):
            raise ValueError("restore_state: the state comes from a robot with a different number of DoFs")
        self._skel.clearExternalForces()
        self._ext_forces = False
        self._skel.resetCommands()
        self._skel.setPositions(np.array(s.positions, dtype=float))
        self._skel.setVelocities(np.array(s.velocities, dtype=float))
        self._world.setTime(float(s.time))
        self._step_count = int(s.step_count)
        self._measurement = _copy_measurement(s.measurement)
        self._last_zmp = np.array(s.last_zmp, dtype=float)
        self._pushes = [_Push(b, np.array(f, dtype=float), int(n)) for b, f, n in s.pushes]
        self._events = list(s.events)
        self._active_contacts = dict(s.active_contacts)
        self._fallen = bool(s.fallen)
        self.control_enabled = bool(s.control_enabled)
        self._foot_forces = np.array(s.foot_forces, dtype=float).reshape(2, 3) if s.foot_forces else np.zeros((2, 3))
        self._prev_refs = (
            np.array(s.controller_memory, dtype=float) if s.controller_memory else self._initial_prev_refs()
        )

    # ------------------------------------------------------------------ internals
    def _targets(self, r: TaskReferences) -> TaskTargets:
        """Validate the references and turn them into WBC targets at the current time."""
        vecs, _ = self._validated(r)
        m = self._measurement
        T = self.config.control_period
        acc = vecs["com_acc"]
        torso = rotz(float(r.torso_yaw))
        # the reference shifted back to the current time (constant acceleration)
        com_now = vecs["com_pos"] - T * vecs["com_vel"] + 0.5 * T * T * acc
        return TaskTargets(
            com_pos=com_now,
            com_vel=vecs["com_vel"],
            com_acc=acc,
            lfoot_pos=np.array(_frame_origin(vecs["lfoot_pos"].tolist(), float(r.lfoot_yaw), self._foot_offsets[0]))
            - T * vecs["lfoot_vel"],
            lfoot_vel=vecs["lfoot_vel"],
            lfoot_rot=rotz(float(r.lfoot_yaw)),
            rfoot_pos=np.array(_frame_origin(vecs["rfoot_pos"].tolist(), float(r.rfoot_yaw), self._foot_offsets[1]))
            - T * vecs["rfoot_vel"],
            rfoot_vel=vecs["rfoot_vel"],
            rfoot_rot=rotz(float(r.rfoot_yaw)),
            torso_rot=torso,
            base_rot=torso,
            lfoot_stance=bool(m.contact_left and not np.any(vecs["lfoot_vel"])),
            rfoot_stance=bool(m.contact_right and not np.any(vecs["rfoot_vel"])),
        )

    def _validated(self, r: TaskReferences) -> tuple[dict[str, np.ndarray], dict[str, list[float]]]:
        """Check the references (types, finiteness, magnitudes); return the vectors by name.

        The fields were checked on construction but may have been replaced
        since, so they are checked again (``_vectors_3``: one numpy conversion
        for the 7 vectors).  Returns the vectors as (3,) arrays and as lists of
        Python floats (the magnitudes here and the targets of the torque
        controller are float arithmetic).
        """
        if not isinstance(r, TaskReferences):
            raise ValueError(f"step: expected TaskReferences, got {type(r).__name__}")
        cfg = self.config
        m = self._measurement
        names = TaskReferences._VECTORS
        stacked = _vectors_3(r, names, "TaskReferences")
        vecs = dict(zip(names, stacked))
        floats = dict(zip(names, stacked.tolist()))
        for name in TaskReferences._SCALARS:
            y = _scalar(f"TaskReferences.{name}", getattr(r, name))
            if abs(y) > 1.0e3:
                raise ValueError(f"TaskReferences.{name}: |yaw| = {abs(y):.3g} rad is absurd (limit 1e3 rad)")
        for name, current in (("com_pos", m.com_pos), ("lfoot_pos", m.lfoot_pos), ("rfoot_pos", m.rfoot_pos)):
            d = math.dist(floats[name], current.tolist())
            if d > cfg.max_reference_offset:
                raise ValueError(
                    f"TaskReferences.{name} = {floats[name]} is {d:.3g} m from the measured "
                    f"{current.tolist()} (limit PlantConfig.max_reference_offset = {cfg.max_reference_offset} m)"
                )
        for name in ("com_vel", "lfoot_vel", "rfoot_vel"):
            v = math.hypot(*floats[name])
            if v > cfg.max_reference_velocity:
                raise ValueError(
                    f"TaskReferences.{name}: |v| = {v:.3g} m/s exceeds "
                    f"PlantConfig.max_reference_velocity = {cfg.max_reference_velocity} m/s"
                )
        a = math.hypot(*floats["com_acc"])
        if a > cfg.max_reference_acceleration:
            raise ValueError(
                f"TaskReferences.com_acc: |a| = {a:.3g} m/s^2 exceeds "
                f"PlantConfig.max_reference_acceleration = {cfg.max_reference_acceleration} m/s^2"
            )
        return vecs, floats

    def _clear_external_forces(self) -> None:
        """Clear the robot's external forces, if the plant set any (none are set otherwise)."""
        if self._ext_forces:
            self._skel.clearExternalForces()
            self._ext_forces = False

    def _apply_pushes(self) -> None:
        self._clear_external_forces()
        if not self._pushes:
            return
        total: dict[str, np.ndarray] = {}
        for p in self._pushes:
            total[p.body] = total.get(p.body, np.zeros(3)) + p.force
            p.remaining_steps -= 1
        for name, f in total.items():
            bn = self._skel.getBodyNode(name)
            bn.setExtForce(f, bn.getLocalCOM(), False, True)
            self._ext_forces = True
        self._pushes = [p for p in self._pushes if p.remaining_steps > 0]

    def _simulate_period(self, command: Callable[[int], np.ndarray] | None = None) -> None:
        """The DART steps of one period; ``command(i)`` gives step i's commands (default: ``_commands[i]``)."""
        n = self.config.steps_per_period
        sums = _ContactSums()
        if self._ankles:
            self._set_ankle_limits()
        for i in range(n):
            self._skel.setCommands(self._commands[i] if command is None else command(i))
            self._apply_pushes()
            self._world.step(False)
            self._step_count += 1
            self._process_contacts(sums)
        self._clear_external_forces()
        self._check_diverged()
        fz, mx, my = sums.fz / n, sums.mx / n, sums.my / n
        forces = np.array(sums.grf + sums.feet[0] + sums.feet[1]).reshape(3, 3) / n  # total, left, right
        self._last_grf, self._foot_forces = forces[0], forces[1:]
        thr = self.config.contact_threshold
        if fz > thr:
            self._last_zmp = np.array([mx / fz, my / fz])
        self._contact = (bool(self._foot_forces[0, 2] > thr), bool(self._foot_forces[1, 2] > thr))
        self._measurement = self._measure()
        self._check_fall()

    def _process_contacts(self, sums: _ContactSums) -> None:
        """Add the last DART step's robot-environment contacts to ``sums``; detect contact events.

        The force of each contact is taken on the sole (sign flipped when the
        sole is ``collisionObject2``, module docstring) and its moment terms
        x f_z - z f_x, y f_z - z f_y are added in contact order, on Python floats
        (a handful of contacts: numpy calls on 3-vectors would cost more).
        """
        res = self._world.getLastCollisionResult()
        now: set[tuple[str, str]] = set()
        t = float(self._world.getTime())
        touching = [False, False]
        roles = self._role_cache
        grf, feet = sums.grf, sums.feet
        fz_sum, mx_sum, my_sum = sums.fz, sums.mx, sums.my  # locals in the loop, stored back below
        for c in res.getContacts():
            o1, o2 = c.collisionObject1, c.collisionObject2
            r1 = roles[o1] if o1 in roles else self._role(o1)
            r2 = roles[o2] if o2 in roles else self._role(o2)
            if r1 is None or r2 is None:
                continue
            if r1[0] == _SOLE:
                sole, env = r1, r2
                fx, fy, fz = c.force.tolist()
            elif r2[0] == _SOLE:
                sole, env = r2, r1
                fx, fy, fz = c.force.tolist()
                fx, fy, fz = -fx, -fy, -fz
            else:
                continue
            px, py, pz = c.point.tolist()
            fz_sum += fz
            mx_sum += px * fz - pz * fx
            my_sum += py * fz - pz * fy
            side = 0 if sole[1] == "left" else 1
            touching[side] = True
            foot = feet[side]
            foot[0] += fx
            foot[1] += fy
            foot[2] += fz
            grf[0] += fx
            grf[1] += fy
            grf[2] += fz
            if env[0] == _OBSTACLE:
                key = (sole[1], f"obstacle_{env[1]}")
                self._onset(now, key, "obstacle_contact", t, (px, py, pz), f"{sole[1]} sole - obstacle {env[1]}")
        sums.fz, sums.mx, sums.my = fz_sum, mx_sum, my_sum
        self._touching = (touching[0], touching[1])
        res = self._sole_result
        res.clear()
        if self._sole_groups[0].collide(self._sole_groups[1], self._sole_option, res) and res.getNumContacts():
            self._onset(now, ("sole_sole", ""), "sole_sole_contact", t, res.getContact(0).point, "left-right")
        for key in now:
            self._active_contacts[key] = t

    def _role(self, obj) -> tuple[str, Any] | None:
        """Role of a collision object (ground / obstacle / sole), cached by object.

        dartpy returns the same Python object for the same DART collision object,
        so the (slow) name lookup happens once per object.
        """
        try:
            return self._role_cache[obj]
        except KeyError:
            role = self._shape_roles.get(obj.getShapeFrame().getName())
            self._role_cache[obj] = role
            return role

    def _onset(self, now: set, key: tuple[str, str], kind: str, t: float, point, detail: str) -> None:
        """Record an event when a contact starts after ``contact_event_gap`` s without it."""
        if key in now:
            return
        last = self._active_contacts.get(key)
        if last is None or t - last > self.config.contact_event_gap + 1e-9:
            self._events.append(PlantEvent(kind, t, tuple(float(x) for x in point), detail))
        now.add(key)

    def _measure(self) -> Measurement:
        skel = self._skel
        # getTransform() = the world transform (default frame), cheaper than dartpy's getWorldTransform()
        lT = self._lsole.getTransform()
        rT = self._rsole.getTransform()
        bT = self._base.getTransform()
        return Measurement(
            time=float(self._world.getTime()),
            com_pos=skel.getCOM(),  # dartpy returns new arrays (by value): no copies needed
            com_vel=skel.getCOMLinearVelocity(),
            zmp=self._last_zmp.copy(),
            lfoot_pos=lT.translation() + lT.rotation() @ self._foot_offsets[0],
            rfoot_pos=rT.translation() + rT.rotation() @ self._foot_offsets[1],
            lfoot_yaw=yaw_of(lT.rotation()),
            rfoot_yaw=yaw_of(rT.rotation()),
            contact_left=self._contact[0],
            contact_right=self._contact[1],
            base_pos=bT.translation(),
            base_rpy=rpy_of(bT.rotation()),
        )

    def _check_diverged(self) -> None:
        """Raise if DART produced non-finite or absurd states (recording a fall first)."""
        q = self._skel.getPositions()
        v = self._skel.getVelocities()
        if np.isfinite(q).all() and np.abs(v).max() < 1.0e3:  # False for a NaN / inf in v too
            return
        if not self._fallen:
            self._fallen = True
            self._events.append(PlantEvent("fall", self.time, (math.nan,) * 3, "simulation diverged"))
        raise RuntimeError(
            f"DART simulation diverged at t = {self.time:.3f} s (non-finite or > 1e3 velocities); "
            "stop stepping, or restore_state() a saved state"
        )

    def torso_tilt(self) -> float:
        """Angle between the torso z axis and the vertical [rad]."""
        R = self._torso.getTransform().rotation()  # world transform
        return math.acos(max(-1.0, min(1.0, float(R[2, 2]))))

    def _check_fall(self) -> None:
        if self._fallen:
            return
        cfg = self.config
        m = self._measurement
        tilt = self.torso_tilt()
        why = ""
        if m.base_pos[2] < cfg.fall_base_height:
            why = f"base height {m.base_pos[2]:.3f} m < {cfg.fall_base_height} m"
        elif tilt > math.radians(cfg.fall_tilt_deg):
            why = f"torso tilt {math.degrees(tilt):.1f} deg > {cfg.fall_tilt_deg} deg"
        elif math.hypot(*m.com_vel.tolist()) > cfg.fall_com_speed:
            why = f"CoM speed {math.hypot(*m.com_vel.tolist()):.2f} m/s > {cfg.fall_com_speed} m/s"
        if why:
            self._fallen = True
            self._events.append(PlantEvent("fall", m.time, tuple(float(x) for x in m.base_pos), why))
