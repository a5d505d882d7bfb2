"""What the plant senses: contact forces -> the ZMP and the measurement, contact events, falls, divergence.

@system Sensing
    inputs: the DART world after each DART step (its last collision result, the robot's state)
    outputs: Measurement at the end of each control period; the soles that touched in the last DART
        step (``touching``); the period-averaged ground force on each sole (``foot_forces``) and in
        total (``ground_reaction_force``); events (PlantEvent); ``fallen``
    parameters: PlantConfig (contact threshold, event gap, fall criteria)
    state: SensingState

Contact forces and the ZMP
--------------------------
DART's ``contact.force`` is the force acting on ``contact.collisionObject1``; which object comes
first depends on the collision detector, so both objects are looked at and the sign is flipped
when the robot is ``collisionObject2``.  The ZMP is the point of the ground plane z = 0 where the
moment of the ground reaction forces has no horizontal component:

    p_x = sum_i (x_i f_z,i - z_i f_x,i) / sum_i f_z,i,
    p_y = sum_i (y_i f_z,i - z_i f_y,i) / sum_i f_z,i,

summed over all robot-environment contacts (ground and obstacles) of all the DART steps of the
period (so it is the period-averaged ZMP).  With less than ``PlantConfig.contact_threshold``
newtons of normal force (no contact, e.g. a jump or a fall) the ZMP is undefined: the last valid
value is held (the CoM ground projection before the first contact), so it never jumps to the
origin.  A foot is "in contact" when its period-averaged normal force exceeds the same threshold.

Events
------
``obstacle_contact`` (a sole touches an obstacle box) and ``sole_sole_contact`` (the two sole
boxes touch) are recorded at the onset of the contact (after ``PlantConfig.contact_event_gap``
without it), with the world time and the contact point.  Sole-sole contact is detected only, not
simulated (``cosim.hrp4_world``).  ``fall`` is recorded once, when the base height drops below
``PlantConfig.fall_base_height``, the torso tilt exceeds ``PlantConfig.fall_tilt_deg`` or the CoM
speed exceeds ``PlantConfig.fall_com_speed``; ``fallen`` then stays True.  Non-finite or absurd
DART states (divergence) record a fall and raise.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import dartpy as dart
import numpy as np

from cosim.hrp4_world import OBSTACLE, SOLE, HRP4World
from cosim.plant_config import PlantConfig
from cosim.plant_signals import Measurement, PlantEvent, copy_measurement
from cosim.wbc import rpy_of, yaw_of

__all__ = ["MAX_SANE_VELOCITY", "ContactSums", "Sensing", "SensingState", "state_is_sane"]


#: a DART velocity at or above this magnitude [m/s or rad/s] is a divergence
MAX_SANE_VELOCITY = 1.0e3


def state_is_sane(q: list[float], v: list[float]) -> bool:
    """Every position finite and every |velocity| < ``MAX_SANE_VELOCITY`` (False for a NaN or an inf).

    The test np.isfinite(q).all() and np.abs(v).max() < 1e3 makes, on Python floats (numpy's
    reductions cost several times more in the loop), and through the sums first (~1 us less per
    sample than element by element): an inf or a NaN makes a sum non-finite, so a finite sum of q
    means every q is finite; a sum of v that is not NaN means v has no NaN, and then its max and min
    bound every element.  Only when a sum fails are the elements tested one by one."""
    lim = MAX_SANE_VELOCITY
    if not (math.isfinite(sum(q)) or all(map(math.isfinite, q))):
        return False
    sv = sum(v)
    if sv == sv:
        return not v or (max(v) < lim and min(v) > -lim)
    return all(-lim < x < lim for x in v)


@dataclass
class ContactSums:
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


@dataclass(frozen=True)
class SensingState:
    """Everything the sensing remembers between periods (``Sensing.save`` / ``restore``)."""

    measurement: Measurement
    last_zmp: np.ndarray  # (2,) [m], held while no contact
    ground_reaction_force: np.ndarray  # (3,) [N], last period's average
    #: period-averaged ground force on each sole (2, 3) [N] (the velocity controller's ankle limits)
    foot_forces: np.ndarray
    #: the soles with a DART contact (any force) in the last DART step (the torque controller's stance)
    touching: tuple[bool, bool]
    events: tuple[PlantEvent, ...]
    #: last time [s] each (sole, obstacle) / sole-sole contact was seen
    active_contacts: tuple[tuple[tuple[str, str], float], ...]
    fallen: bool


class Sensing:
    """Contact sums, the measurement, events and falls of one ``HRP4World`` (module docstring)."""

    def __init__(self, world: HRP4World, config: PlantConfig) -> None:
        self._w = world
        self.config = config
        self._role_cache: dict[Any, tuple[str, Any] | None] = {}
        self._pair_cache: dict[tuple[Any, Any], tuple[bool, bool, tuple[tuple[str, str], str] | None] | None] = {}
        self._sole_option = dart.collision.CollisionOption()
        self._sole_option.maxNumContacts = 1
        self._sole_result = dart.collision.CollisionResult()
        self.events: list[PlantEvent] = []
        self._active_contacts: dict[tuple[str, str], float] = {}
        self.fallen = False
        self._last_zmp = world.skeleton.getCOM()[:2].copy()
        self.ground_reaction_force = np.zeros(3)
        self._contact = (True, True)
        self.touching = (True, True)
        self.foot_forces = np.zeros((2, 3))
        # sole-frame offsets of the points the feet are measured at (PlantConfig.feet_at_sole_centre)
        self._foot_points = world.foot_points(config.feet_at_sole_centre)
        # as arrays once: R @ p converts a tuple p to this same array on every call
        self._foot_point_arrays = tuple(np.array(p, dtype=float) for p in self._foot_points)
        self.measurement = self.measure()

    # ------------------------------------------------------------------ one period
    def add_contacts(self, sums: ContactSums) -> None:
        """Add the last DART step's robot-environment contacts to ``sums``; detect contact events.

        The force of each contact is taken on the sole (sign flipped when the
        sole is ``collisionObject2``, module docstring) and its moment terms
        x f_z - z f_x, y f_z - z f_y are added in contact order, on Python floats
        (a handful of contacts: numpy calls on 3-vectors would cost more).
        """
        world = self._w.world
        res = world.getLastCollisionResult()
        now: set[tuple[str, str]] = set()
        t = None  # the world time, read from DART only for an event's contact (most steps have none)
        touching_l = touching_r = False
        pairs = self._pair_cache
        # every sum is a local in the loop and stored back below (each list-item update costs more);
        # each one still adds the contacts in contact order, onto the period's sums so far
        fz_sum, mx_sum, my_sum = sums.fz, sums.mx, sums.my
        gx, gy, gz = sums.grf
        (lx, ly, lz), (rx, ry, rz) = sums.feet
        for c in res.getContacts():
            key = (c.collisionObject1, c.collisionObject2)
            pair = pairs[key] if key in pairs else self._pair(key)
            if pair is None:  # not a sole on the environment
                continue
            left, flip, obstacle = pair
            fx, fy, fz = c.force.tolist()
            if flip:  # the sole is collisionObject2
                fx, fy, fz = -fx, -fy, -fz
            px, py, pz = c.point.tolist()
            fz_sum += fz
            mx_sum += px * fz - pz * fx
            my_sum += py * fz - pz * fy
            if left:
                touching_l = True
                lx += fx
                ly += fy
                lz += fz
            else:
                touching_r = True
                rx += fx
                ry += fy
                rz += fz
            gx += fx
            gy += fy
            gz += fz
            if obstacle is not None:
                if t is None:
                    t = float(world.getTime())
                self._onset(now, obstacle[0], "obstacle_contact", t, (px, py, pz), obstacle[1])
        sums.fz, sums.mx, sums.my = fz_sum, mx_sum, my_sum
        sums.grf[:] = (gx, gy, gz)
        sums.feet[0][:] = (lx, ly, lz)
        sums.feet[1][:] = (rx, ry, rz)
        self.touching = (touching_l, touching_r)
        res = self._sole_result
        res.clear()
        left, right = self._w.sole_groups
        if left.collide(right, self._sole_option, res) and res.getNumContacts():
            if t is None:
                t = float(world.getTime())
            self._onset(now, ("sole_sole", ""), "sole_sole_contact", t, res.getContact(0).point, "left-right")
        for key in now:
            self._active_contacts[key] = t

    def finish_period(self, sums: ContactSums, n: int) -> None:
        """After the ``n`` DART steps of a period: divergence, averages, ZMP, measurement, fall."""
        self._check_diverged()
        fz, mx, my = sums.fz / n, sums.mx / n, sums.my / n
        # the averages on Python floats (the same divisions as an array / n), one array of them
        avg = [f / n for f in sums.grf + sums.feet[0] + sums.feet[1]]  # total, left, right
        forces = np.array(avg).reshape(3, 3)
        self.ground_reaction_force, self.foot_forces = forces[0], forces[1:]
        thr = self.config.contact_threshold
        if fz > thr:
            self._last_zmp = np.array([mx / fz, my / fz])
        self._contact = (avg[5] > thr, avg[8] > thr)  # the soles' normal forces
        self.measurement = self.measure()
        self._check_fall()

    def _pair(self, key: tuple[Any, Any]) -> tuple[bool, bool, tuple[tuple[str, str], str] | None] | None:
        """What a contact between two collision objects is, cached by the pair: None unless a sole
        touches the environment (ground or obstacle), else (the sole is the left one, the sole is
        ``collisionObject2``, for an obstacle its event key and detail, else None)."""
        r1, r2 = self._role(key[0]), self._role(key[1])
        pair = None
        if r1 is not None and r2 is not None:
            if r1[0] == SOLE:
                sole, env, flip = r1, r2, False
            elif r2[0] == SOLE:
                sole, env, flip = r2, r1, True
            else:
                sole = None
            if sole is not None:
                obstacle = None
                if env[0] == OBSTACLE:
                    obstacle = ((sole[1], f"obstacle_{env[1]}"), f"{sole[1]} sole - obstacle {env[1]}")
                pair = (sole[1] == "left", flip, obstacle)
        self._pair_cache[key] = pair
        return pair

    def _role(self, obj) -> tuple[str, Any] | None:
        """Role of a collision object (ground / obstacle / sole), cached by object.

        dartpy returns the same Python object for the same DART collision object,
        so the (slow) name lookup happens once per object.
        """
        try:
            return self._role_cache[obj]
        except KeyError:
            role = self._w.shape_roles.get(obj.getShapeFrame().getName())
            self._role_cache[obj] = role
            return role

    def _onset(self, now: set, key: tuple[str, str], kind: str, t: float, point, detail: str) -> None:
        """Record an event when a contact starts after ``contact_event_gap`` s without it."""
        if key in now:
            return
        last = self._active_contacts.get(key)
        if last is None or t - last > self.config.contact_event_gap + 1e-9:
            self.events.append(PlantEvent(kind, t, tuple(float(x) for x in point), detail))
        now.add(key)

    # ------------------------------------------------------------------ outputs
    def measure(self) -> Measurement:
        """The measurement of the robot's current state, with the last period's ZMP and contacts."""
        w = self._w
        skel = w.skeleton
        # getTransform() = the world transform (default frame), cheaper than dartpy's getWorldTransform()
        lT = w.lsole.getTransform()
        rT = w.rsole.getTransform()
        bT = w.base.getTransform()
        # each rotation() is a new copy of the same matrix: one per transform serves both uses
        lR, rR = lT.rotation(), rT.rotation()
        return Measurement(
            time=float(w.world.getTime()),
            com_pos=skel.getCOM(),  # dartpy returns new arrays (by value): no copies needed
            com_vel=skel.getCOMLinearVelocity(),
            zmp=self._last_zmp.copy(),
            lfoot_pos=lT.translation() + lR @ self._foot_point_arrays[0],
            rfoot_pos=rT.translation() + rR @ self._foot_point_arrays[1],
            lfoot_yaw=yaw_of(lR),
            rfoot_yaw=yaw_of(rR),
            contact_left=self._contact[0],
            contact_right=self._contact[1],
            base_pos=bT.translation(),
            base_rpy=rpy_of(bT.rotation()),
        )

    def torso_tilt(self) -> float:
        """Angle between the torso z axis and the vertical [rad]."""
        R = self._w.torso.getTransform().rotation()  # world transform
        return math.acos(max(-1.0, min(1.0, float(R[2, 2]))))

    def record_fall(self, time: float, position: tuple[float, float, float], why: str) -> None:
        """Record the fall (once): ``fallen`` stays True from now on."""
        if not self.fallen:
            self.fallen = True
            self.events.append(PlantEvent("fall", time, position, why))

    def _check_diverged(self) -> None:
        """Raise if DART produced non-finite or absurd states (recording a fall first)."""
        skel = self._w.skeleton
        q = skel.getPositions().tolist()
        v = skel.getVelocities().tolist()
        if state_is_sane(q, v):
            return
        t = float(self._w.world.getTime())
        self.record_fall(t, (math.nan,) * 3, "simulation diverged")
        raise RuntimeError(
            f"DART simulation diverged at t = {t:.3f} s (non-finite or > 1e3 velocities); "
            "stop stepping, or restore_state() a saved state"
        )

    def _check_fall(self) -> None:
        if self.fallen:
            return
        cfg = self.config
        m = self.measurement
        tilt = self.torso_tilt()
        why = ""
        if m.base_pos[2] < cfg.fall_base_height:
            why = f"base height {m.base_pos[2]:.3f} m < {cfg.fall_base_height} m"
        elif tilt > math.radians(cfg.fall_tilt_deg):
            why = f"torso tilt {math.degrees(tilt):.1f} deg > {cfg.fall_tilt_deg} deg"
        elif math.hypot(*m.com_vel.tolist()) > cfg.fall_com_speed:
            why = f"CoM speed {math.hypot(*m.com_vel.tolist()):.2f} m/s > {cfg.fall_com_speed} m/s"
        if why:
            self.record_fall(m.time, tuple(float(x) for x in m.base_pos), why)

    # ------------------------------------------------------------------ state
    def save(self) -> SensingState:
        return SensingState(
            measurement=copy_measurement(self.measurement),
            last_zmp=self._last_zmp.copy(),
            ground_reaction_force=self.ground_reaction_force.copy(),
            foot_forces=self.foot_forces.copy(),
            touching=self.touching,
            events=tuple(self.events),
            active_contacts=tuple(self._active_contacts.items()),
            fallen=self.fallen,
        )

    def restore(self, s: SensingState) -> None:
        self.measurement = copy_measurement(s.measurement)
        self._last_zmp = np.array(s.last_zmp, dtype=float)
        self.ground_reaction_force = np.array(s.ground_reaction_force, dtype=float)
        self.foot_forces = np.array(s.foot_forces, dtype=float).reshape(2, 3)
        self._contact = (bool(s.measurement.contact_left), bool(s.measurement.contact_right))
        self.touching = (bool(s.touching[0]), bool(s.touching[1]))
        self.events = list(s.events)
        self._active_contacts = dict(s.active_contacts)
        self.fallen = bool(s.fallen)
