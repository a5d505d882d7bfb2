"""The plant's signals: the references it takes, the measurement and events it gives (SI units, world frame).

``TaskReferences`` come in once per control period, ``Measurement`` goes out, ``PlantEvent`` records
what happened.  ``check_references`` validates a period's references against the current
measurement before DART is touched (types, finiteness, absurd magnitudes).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, NamedTuple

import numpy as np

if TYPE_CHECKING:
    from cosim.plant_config import PlantConfig

__all__ = ["CheckedReferences", "Measurement", "PlantEvent", "TaskReferences", "check_references",
           "copy_measurement", "mean_angle"]


def vec(name: str, value: Any, n: int) -> np.ndarray:
    try:
        a = np.array(value, dtype=float).reshape(-1)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name}: expected {n} real numbers, got {value!r}") from exc
    if a.shape != (n,):
        raise ValueError(f"{name}: expected shape ({n},), got {np.shape(value)}")
    if not np.isfinite(a).all():
        raise ValueError(f"{name}: must be finite, got {a.tolist()}")
    return a


def vectors_3(obj: Any, names: Sequence[str], owner: str) -> np.ndarray:
    """The attributes ``names`` of ``obj`` as finite floats, one row each: (len(names), 3) (a copy).

    All of them are converted in one numpy call; if that fails (a wrong shape,
    a non-number, a non-finite value) ``vec`` converts them one by one and
    raises with the offending name.
    """
    try:
        stacked = np.array([getattr(obj, name) for name in names], dtype=float)
    except (TypeError, ValueError):
        stacked = None
    # finiteness on Python floats: the test np.isfinite(stacked).all() makes, whose numpy reduction
    # costs several times more in the loop
    if stacked is not None and stacked.shape == (len(names), 3) and all(map(math.isfinite, stacked.ravel().tolist())):
        return stacked
    return np.array([vec(f"{owner}.{name}", getattr(obj, name), 3) for name in names])


def scalar(name: str, value: Any) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name}: expected a real number, got {value!r}") from exc
    if not math.isfinite(v):
        raise ValueError(f"{name}: must be finite, got {v}")
    return v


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

    # the record of what construction checked lives in a slot, outside the instance's __dict__ (which
    # holds the fields only: TaskReferences(**refs.__dict__) rebuilds references)
    __slots__ = ("_checked", "__dict__")

    _VECTORS = ("com_pos", "com_vel", "com_acc", "lfoot_pos", "lfoot_vel", "rfoot_pos", "rfoot_vel", "com_jerk")
    _SCALARS = ("lfoot_yaw", "rfoot_yaw", "torso_yaw")

    def __post_init__(self) -> None:
        stacked = vectors_3(self, self._VECTORS, "TaskReferences")
        rows = []  # (collected in the loop: tuple(stacked) costs ~0.5 us more)
        for name, v in zip(self._VECTORS, stacked):
            setattr(self, name, v)
            rows.append(v)
        for name in self._SCALARS:
            setattr(self, name, scalar(f"TaskReferences.{name}", getattr(self, name)))
        # what was checked here: the fields' arrays and their values (check_references takes them as
        # checked while every field is still that array with those values)
        self._checked = (rows, stacked.tolist())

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
            torso_yaw=mean_angle(m.lfoot_yaw, m.rfoot_yaw),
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
            torso_yaw=mean_angle(ly, ry) if torso_yaw is None else torso_yaw,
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


def copy_measurement(m: Measurement) -> Measurement:
    """Copy of a measurement with its own arrays (cheaper than copy.deepcopy)."""
    return Measurement(
        m.time, m.com_pos.copy(), m.com_vel.copy(), m.zmp.copy(), m.lfoot_pos.copy(),
        m.rfoot_pos.copy(), m.lfoot_yaw, m.rfoot_yaw, m.contact_left, m.contact_right,
        m.base_pos.copy(), m.base_rpy.copy(),
    )  # fmt: skip


def frame_origin(p: list[float], yaw: float, offset: tuple[float, float, float]) -> list[float]:
    """The sole frame's origin for the referenced point ``p`` of the sole (``offset`` in the sole
    frame, ``PlantConfig.feet_at_sole_centre``) at yaw ``yaw`` (a flat sole) [m]."""
    c, s = math.cos(yaw), math.sin(yaw)
    return [p[0] - (c * offset[0] - s * offset[1]), p[1] - (s * offset[0] + c * offset[1]), p[2] - offset[2]]


def mean_angle(a: float, b: float) -> float:
    """The angle half-way from a to b along the shorter arc [rad]."""
    return a + 0.5 * math.atan2(math.sin(b - a), math.cos(b - a))



class CheckedReferences(NamedTuple):
    """One period's references after ``check_references``.

    ``floats``: the vectors by name as lists of Python floats (the magnitudes and the torque
    controller's targets are float arithmetic, cheaper than numpy calls on 3-vectors); ``vectors``:
    the same as (3,) arrays (new ones, built when asked: the velocity controller's targets).
    """

    refs: TaskReferences
    floats: dict[str, list[float]]

    @property
    def vectors(self) -> dict[str, np.ndarray]:
        return {name: np.array(v) for name, v in self.floats.items()}


def check_references(r: TaskReferences, m: Measurement, cfg: PlantConfig) -> CheckedReferences:
    """Check the references (types, finiteness, magnitudes against the measurement ``m``).

    The fields were checked on construction but may have been replaced or changed in place since:
    they are taken as checked only while every one is still the array construction made, with the
    values it had then, and checked again otherwise (``vectors_3``: one numpy conversion for the 8
    vectors; the identity and value test costs half of it).

    Raises:
        ValueError: naming the field and the ``PlantConfig.max_reference_*`` limit it breaks.
    """
    if not isinstance(r, TaskReferences):
        raise ValueError(f"step: expected TaskReferences, got {type(r).__name__}")
    names = TaskReferences._VECTORS
    rows, values = getattr(r, "_checked", ((), None))
    current = None
    if values is not None and all(getattr(r, n) is x for n, x in zip(names, rows)):
        current = [x.tolist() for x in rows]  # new lists (what a consumer changes is not the record)
    if current is None or current != values:
        current = vectors_3(r, names, "TaskReferences").tolist()
    floats = dict(zip(names, current))
    for name in TaskReferences._SCALARS:
        y = scalar(f"TaskReferences.{name}", getattr(r, name))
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
    return CheckedReferences(r, floats)
