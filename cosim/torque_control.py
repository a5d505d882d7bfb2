"""The torque controller of the plant: the inverse-dynamics QP (``cosim.id_wbc``) fed per DART step.

@system TorqueController (a ``cosim.control.Controller``; the plant's default)
    inputs: the period's checked TaskReferences; per DART step, the soles that touched in the last one
    outputs: joint torques for DART FORCE actuators, one QP every ``IDGains.qp_every`` DART steps
    parameters: PlantConfig (``id_gains``, ``friction``), the URDF's effort limits
    state: ControllerState (``enabled``; memory: the previous period's feet velocity references
        (6,) [m/s] and left / right foot and torso yaw references (3,) [rad])

The joints use DART ``FORCE`` actuators and the QP computes their torques from the generator's CoM
acceleration, feet and torso references, the contact forces at the corners of the stance soles
being decision variables (friction pyramid, unilateral): the CoP is bounded by the forces
themselves, so the velocity controller's CoP-based ankle limits (``PlantConfig.ankle_torque_limit``)
do not apply.  The QP is solved every ``IDGains.qp_every`` DART steps (default 1: every step) and
its torques are held in between.  It keeps the joints within the URDF's position limits
(acceleration bounds, ``IDGains.joint_limit_horizon``).  At DART step i = 0..n-1 of a period, with
s = T - i dt the time left to the end of the period (where the references are):

    CoM    c* = c_ref - s v_ref + s^2/2 a_ref - s^3/6 j,  cd* = v_ref - s a_ref + s^2/2 j,
           cdd* = a_ref - (s - dt_h/2) j,                   j = com_jerk
    feet   p* = p_ref - s v_ref + s^2/2 a_f,    v* = v_ref - s a_f,     a_f = (v_ref - v_ref,prev) / T
    yaws   psi* = psi_ref - s r,  r = (psi_ref - psi_ref,prev) / T  (feet, torso)

(the CoM on the references' constant jerk j, the LIP's acceleration changing over the period,
``PlantConfig.com_jerk_feedforward``, j = 0 without it; cdd* is the mean over the dt_h =
qp_every dt that the QP's torques are held, issue #17; the feet on a constant acceleration;
``v_ref,prev`` and ``psi_ref,prev``, the previous period's references, i.e. the references at the
current time, are the controller's memory).  The feet references are the centres of the soles'
bottom faces (``PlantConfig.feet_at_sole_centre``), converted to the sole frames here.  A foot is a
contact of the QP while its reference velocity is zero and DART reports a contact on its sole in
the last DART step (any force: a stance sole the QP happens to unload stays a support); a foot at
rest that DART does not report on the ground yet is aimed ``PlantConfig.touchdown_press`` below its
reference, so that it lands when the generator's double support starts.
``enabled = False`` switches the joints back to ``VELOCITY`` actuators with zero command (the
stiff robot of the velocity plant).  The default DART step is 5 ms (``DEFAULT_INTERNAL_DT``):
contact is stable with it, and 2 ms neither improved the walk nor the push recovery (measured on
push_recovery).
"""

from __future__ import annotations

import math
import struct

import numpy as np

from cosim.control import ControllerState, StepCommands
from cosim.hrp4_world import HRP4World
from cosim.id_wbc import IDSolution, IDTargets, InverseDynamicsController
from cosim.plant_config import PlantConfig
from cosim.plant_signals import CheckedReferences, Measurement, frame_origin, mean_angle
from cosim.wbc import rotz_entries, yaw_of

__all__ = ["TorqueController"]

#: the bytes of 3 float64 yaws (a key that tells -0.0 from 0.0, unlike ==)
_PACK_YAWS = struct.Struct("3d").pack

#: a landed foot's reference is within this of the ground [m] (soles' bottom faces; flat ground at z = 0)
TOUCHDOWN_HEIGHT = 1e-3


def _shifted_cubic(p: list[float], v: list[float], a: list[float], j: list[float], s: float,
                   h: float) -> tuple[list[float], list[float], list[float]]:
    """Position, velocity and acceleration s earlier under the constant jerk j (h = s^2 / 2):
    p - s v + h a - s h j / 3, v - s a + h j, a - s j."""
    g = s * h / 3.0
    return (
        [p[0] - s * v[0] + h * a[0] - g * j[0], p[1] - s * v[1] + h * a[1] - g * j[1],
         p[2] - s * v[2] + h * a[2] - g * j[2]],
        [v[0] - s * a[0] + h * j[0], v[1] - s * a[1] + h * j[1], v[2] - s * a[2] + h * j[2]],
        [a[0] - s * j[0], a[1] - s * j[1], a[2] - s * j[2]],
    )  # fmt: skip


def _shifted(p: list[float], v: list[float], a: list[float], s: float, h: float) -> tuple[list[float], list[float]]:
    """Position and velocity s earlier under the constant acceleration a: p - s v + h a, v - s a (h = s^2 / 2)."""
    return (
        [p[0] - s * v[0] + h * a[0], p[1] - s * v[1] + h * a[1], p[2] - s * v[2] + h * a[2]],
        [v[0] - s * a[0], v[1] - s * a[1], v[2] - s * a[2]],
    )  # fmt: skip


class TorqueController:
    """The inverse-dynamics QP with the reference shifting of the module docstring."""

    def __init__(self, world: HRP4World, config: PlantConfig) -> None:
        self._w = world
        self.config = config
        skel = world.skeleton
        lim = np.asarray(skel.getForceUpperLimits()[6:], dtype=float)
        lim = np.where(np.isfinite(lim) & (lim > 0.0), lim, np.inf)
        #: the QP (``compute(IDTargets) -> IDSolution``), read at every call
        self.whole_body = InverseDynamicsController(
            skel, config.id_gains, world.lsole, world.rsole, world.torso,
            (world.sole_corners(world.lsole), world.sole_corners(world.rsole)),
            skel.getPositions()[6:], config.friction, lim,
        )  # fmt: skip
        world.set_joint_actuators("force")
        self.enabled = bool(config.control_enabled)
        #: the last QP solution (for inspection), None before the first
        self.last_solution: IDSolution | None = None
        # before the first period: feet at rest, the current yaws
        ly = yaw_of(world.lsole.getWorldTransform().rotation())
        ry = yaw_of(world.rsole.getWorldTransform().rotation())
        # the memory as a list of Python floats: the targets are float arithmetic on it (an array would
        # be converted back every period)
        self._initial_memory: list[float] = [0.0] * 6 + [float(ly), float(ry), float(mean_angle(ly, ry))]
        self._prev_refs = list(self._initial_memory)
        #: per foot: it has swung and not touched the ground since (touchdown_press applies to it alone:
        #: a stance sole that rocks off the ground for a DART step is not pressed into it)
        self._landing = [False, False]
        #: the QP's rotation targets (left foot, right foot, torso) and the bytes of the yaws they are of
        self._rot: tuple[np.ndarray, ...] = ()
        self._rot_key = b""
        self._zero = np.zeros(skel.getNumDofs())
        self._tau = np.zeros(skel.getNumDofs())
        # the feet references are at these sole-frame points (PlantConfig.feet_at_sole_centre)
        self._foot_points = world.foot_points(config.feet_at_sole_centre)

    def save(self) -> ControllerState:
        return ControllerState(self.enabled, tuple(float(x) for x in self._prev_refs) + tuple(map(float, self._landing)))

    def restore(self, state: ControllerState) -> None:
        self.enabled = bool(state.enabled)
        mem = state.memory
        self._prev_refs = [float(x) for x in mem[:9]] if mem else list(self._initial_memory)
        self._landing = [bool(x) for x in mem[9:11]] if mem else [False, False]

    def commands(self, refs: CheckedReferences, measurement: Measurement, foot_forces: np.ndarray) -> StepCommands:
        w = self._w
        if not self.enabled:
            w.set_joint_actuators("velocity")
            self._zero[:] = 0.0
            zero = self._zero
            return lambda _i, _touching: zero
        w.set_joint_actuators("force")
        cfg = self.config
        T, dt = cfg.control_period, cfg.internal_dt
        every = cfg.id_gains.qp_every
        r, ref = refs.floats, refs.refs
        # the references' 3-vectors (r) and the memory as Python floats: the targets of each QP are a
        # few element-wise operations on them (numpy calls on 3-vectors cost more)
        prev = self._prev_refs
        yaws = [float(ref.lfoot_yaw), float(ref.rfoot_yaw), float(ref.torso_yaw)]
        # feed-forward foot accelerations a_f = (v_ref - v_ref,prev) / T and yaw rates (module docstring)
        vel_f = (r["lfoot_vel"], r["rfoot_vel"])
        acc_f = [[(v - v0) / T for v, v0 in zip(vel, prev[3 * j : 3 * j + 3])] for j, vel in enumerate(vel_f)]
        rate = [math.remainder(y - y0, 2.0 * math.pi) / T for y, y0 in zip(yaws, prev[6:9])]
        still = (not any(vel_f[0]), not any(vel_f[1]))
        landing = self._landing
        # the reference at the ground (a foot held at rest in the air is not pressed)
        low = (r["lfoot_pos"][2] <= TOUCHDOWN_HEIGHT, r["rfoot_pos"][2] <= TOUCHDOWN_HEIGHT)
        for k in (0, 1):
            if not still[k]:
                landing[k] = True
        c, cv, a = r["com_pos"], r["com_vel"], r["com_acc"]
        # CoM jerk over the period (PlantConfig.com_jerk_feedforward): the acceleration at the start
        # of the period is a_ref - T j, not a_ref
        jerk = r["com_jerk"] if cfg.com_jerk_feedforward else [0.0] * 3
        press = cfg.touchdown_press
        # the commands' buffer, reused (DART copies it at setCommands): its 6 base entries stay 0 and the
        # joint torques are written at i = 0 before it is first returned
        tau = self._tau
        # per foot: position and velocity references, feed-forward acceleration, angular velocity
        # (IDTargets takes the 3-vectors as lists of floats: what the QP computes with)
        feet_refs = [
            (frame_origin(r["lfoot_pos"], yaws[0], self._foot_points[0]), vel_f[0], acc_f[0], [0.0, 0.0, rate[0]]),
            (frame_origin(r["rfoot_pos"], yaws[1], self._foot_points[1]), vel_f[1], acc_f[1], [0.0, 0.0, rate[1]]),
        ]
        # the memory of the next period: this period's references
        self._prev_refs = vel_f[0] + vel_f[1] + yaws

        def command(i: int, touching: tuple[bool, bool]) -> np.ndarray:
            if i % every == 0:
                s = T - i * dt  # time left to the end of the period, where the references are
                h = 0.5 * s * s
                # references shifted back by s: the CoM's on its constant jerk, each foot's on its constant
                # acceleration (the 3-vectors the QP takes, built as lists: no list of all of them to slice)
                com_p, com_v, com_a = _shifted_cubic(c, cv, a, jerk, s, h)
                # the QP's torques are held for `every` DART steps: aim at the mean of the (linearly
                # changing) acceleration over them, the value half-way, not the one at their start
                com_a = [x + 0.5 * every * dt * y for x, y in zip(com_a, jerk)]
                feet = [_shifted(p, v, af, s, h) for p, v, af, _ in feet_refs]  # (position, velocity) each
                (lfoot_p, lfoot_v), (rfoot_p, rfoot_v) = feet
                for k in (0, 1):
                    if touching[k]:
                        landing[k] = False
                    elif still[k] and landing[k] and low[k]:
                        # landed on the plan but not on the ground: aim below it (touchdown_press), or the
                        # foot hovers a fraction of a mm above it, unloaded, for ~0.13 s of the double support
                        feet[k][0][2] -= press
                # then the feet's and the torso's rotations now (as rotz_stack builds them), in one array (the
                # QP multiplies them); the 3-vectors stay lists of floats, which the QP computes with (an
                # array of them would cost a conversion each way and a view per vector, ~10 us per QP)
                # (kept while their yaws are bit for bit those of the last QP, as through a straight walk's
                # periods: ~2.4 us less per QP, isolated, than the cosines, the array and its views;
                # read-only, since every QP holding them shares them)
                rot_yaws = [yaws[j] - s * rate[j] for j in range(3)]
                key = _PACK_YAWS(*rot_yaws)
                if key != self._rot_key:
                    rot = np.array(rotz_entries(rot_yaws)).reshape(3, 3, 3)
                    rot.setflags(write=False)
                    self._rot, self._rot_key = tuple(rot), key
                lfoot_r, rfoot_r, torso_r = self._rot
                (_, _, lfoot_a, lfoot_w), (_, _, rfoot_a, rfoot_w) = feet_refs
                stance = (still[0] and touching[0], still[1] and touching[1])
                t = IDTargets(
                    com_p, com_v, com_a,
                    lfoot_p, lfoot_v, lfoot_a, lfoot_r, lfoot_w,
                    rfoot_p, rfoot_v, rfoot_a, rfoot_r, rfoot_w,
                    torso_rot=torso_r, base_rot=torso_r, lfoot_stance=stance[0], rfoot_stance=stance[1],
                )  # fmt: skip
                self.last_solution = self.whole_body.compute(t)
                tau[6:] = self.last_solution.tau
            return tau

        return command
