"""Headless DART HRP-4 plant under torque-level (default) or velocity-level whole-body control.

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
    state: PlantState = (WorldState, SensingState, ControllerState), see save_state/restore_state

The parts
---------
The plant declares its parts once, in its constructor, and each keeps its own state:

* ``cosim.hrp4_world.HRP4World``: the DART world (ground, obstacle boxes, the robot from its
  checked URDF, the sole geometry) and the pushes on the robot;
* ``cosim.sensing.Sensing``: contact sums -> ZMP and ``Measurement``, contact events, falls,
  divergence;
* a ``cosim.control.Controller``: ``cosim.torque_control.TorqueController`` (inverse-dynamics
  QP, DART FORCE actuators; the default) or ``cosim.velocity_control.VelocityController``
  (velocity-level WBC, DART VELOCITY actuators, CoP-bounded stance ankles).

One control period (``step``): the references are checked against the last measurement
(``check_references``: DART is not touched when they are absurd); the controller turns them
into the commands of each DART step (``Controller.commands``); ``control_period / internal_dt``
DART steps (default 0.01 / 0.005 = 2) are simulated, each one with its commands and the active
pushes, and its contacts are added to the period's sums; the sensing then averages them into the
measurement and checks for a fall.  Around each DART step of a single support
``cosim.sole_drift.SoleDriftCorrection`` cancels the stance sole's vertical integration drift
(``PlantConfig.sole_drift_correction``).  The torque controller's stance feet are the soles that
touched in the DART step before (``Sensing.touching``), so that too is part of the saved state,
and a restore replays bit-identically.
"""

from __future__ import annotations

import operator
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from cosim import CONTROLLERS
from cosim.control import Controller, ControllerState, StepCommands
from cosim.hrp4_world import HRP4World, WorldState, default_urdf_path
from cosim.plant_config import (
    DEFAULT_INTERNAL_DT,
    HRP4_INITIAL_POSE_DEG,
    PAPER_OBSTACLE_SIZE,
    ObstacleSpec,
    PlantConfig,
)
from cosim.plant_signals import (
    Measurement,
    PlantEvent,
    TaskReferences,
    check_references,
    copy_measurement,
    scalar,
    vec,
)
from cosim.sensing import ContactSums, Sensing, SensingState
from cosim.sole_drift import SoleDriftCorrection
from cosim.torque_control import TorqueController
from cosim.velocity_control import VelocityController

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
    "joint_limit_excess",
]


def joint_limit_excess(q_lo: list[float], q: list[float], q_hi: list[float]) -> tuple[float, int]:
    """The largest excess of the positions ``q`` over their limits [rad or m] and its index, or
    (0.0, -1) when every one is within (or an excess is NaN).

    Bit for bit what np.maximum(q_lo - q, q - q_hi) and np.argmax's first largest answer on the
    arrays (a NaN, which np.argmax picks and which is not > 0, answers "within"), on Python floats:
    numpy's reductions cost several times more in the loop.  The common case first: every q in
    [lo, hi] (False for a NaN) means every excess is <= 0; one chained comparison per joint costs
    a third of the element-wise excesses."""
    if all(map(operator.le, q_lo, q)) and all(map(operator.le, q, q_hi)):  # (C-level loops: ~1 us less)
        return 0.0, -1
    excess = []
    for lo, x, hi in zip(q_lo, q, q_hi):
        below, above = lo - x, x - hi
        excess.append(below if below >= above or below != below else above)
    if any(e != e for e in excess):
        return 0.0, -1
    worst = max(excess)
    if not worst > 0.0:
        return 0.0, -1
    return worst, excess.index(worst)


@dataclass(frozen=True)
class PlantState:
    """Everything ``HRP4Plant.restore_state`` needs for a bit-identical replay: its parts' states."""

    world: WorldState
    sensing: SensingState
    controller: ControllerState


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
        self._hrp4 = HRP4World(self.config, obstacles)
        controller_type = TorqueController if self.config.controller == "torque" else VelocityController
        self._controller: Controller = controller_type(self._hrp4, self.config)
        self._sensing = Sensing(self._hrp4, self.config)
        w = self._hrp4
        #: cancels the single-support stance sole's integration drift around each DART step (None: off)
        self._drift = (
            SoleDriftCorrection(w.skeleton, (w.lsole, w.rsole), (w.sole_corners(w.lsole), w.sole_corners(w.rsole)),
                                self.config.internal_dt)
            if self.config.sole_drift_correction else None
        )
        self._initial_measurement = self._sensing.measurement
        skel = self._hrp4.skeleton
        # joint position limits [rad or m] of the actuated DoFs (for joint_limit_violation)
        self._q_lo = np.asarray(skel.getPositionLowerLimits(), dtype=float)[6:]
        self._q_hi = np.asarray(skel.getPositionUpperLimits(), dtype=float)[6:]
        self._q_lo_list, self._q_hi_list = self._q_lo.tolist(), self._q_hi.tolist()

    # ------------------------------------------------------------------ parts
    @property
    def hrp4(self) -> HRP4World:
        """The world and robot part (bodies, sole geometry; read it, do not modify it)."""
        return self._hrp4

    @property
    def sensing(self) -> Sensing:
        """The sensing part (measurement, contacts, events, falls)."""
        return self._sensing

    @property
    def controller(self) -> Controller:
        """The whole-body controller part (``TorqueController`` or ``VelocityController``)."""
        return self._controller

    # ------------------------------------------------------------------ properties
    @property
    def world(self):
        """The DART world (read it; do not step or modify it from outside)."""
        return self._hrp4.world

    @property
    def skeleton(self):
        """The robot skeleton (read only)."""
        return self._hrp4.skeleton

    @property
    def mass(self) -> float:
        """Total robot mass [kg]."""
        return self._hrp4.mass

    @property
    def time(self) -> float:
        """World time [s]."""
        return float(self._hrp4.world.getTime())

    @property
    def events(self) -> list[PlantEvent]:
        """Events so far (a copy)."""
        return list(self._sensing.events)

    @property
    def fallen(self) -> bool:
        """True once a fall has been detected."""
        return self._sensing.fallen

    @property
    def control_enabled(self) -> bool:
        """False = joints hold their posture (zero velocity command) whatever the references."""
        return self._controller.enabled

    @control_enabled.setter
    def control_enabled(self, on: bool) -> None:
        self._controller.enabled = bool(on)

    @property
    def ground_reaction_force(self) -> np.ndarray:
        """Total environment force on the robot, averaged over the last control period (3,) [N]."""
        return self._sensing.ground_reaction_force.copy()

    @property
    def initial_measurement(self) -> Measurement:
        """The measurement at construction (initial pose)."""
        return copy_measurement(self._initial_measurement)

    # ------------------------------------------------------------------ interface
    def measure(self) -> Measurement:
        """Measurement at the current time (the one returned by the last ``step``)."""
        return copy_measurement(self._sensing.measurement)

    def torso_tilt(self) -> float:
        """Angle between the torso z axis and the vertical [rad]."""
        return self._sensing.torso_tilt()

    def joint_limit_violation(self) -> tuple[float, str]:
        """How far the joints are beyond their position limits now: the largest excess [rad]
        and that DoF's name (0.0 and "" when every joint is within its limits).

        Both controllers keep them within: the torque one with acceleration bounds
        (``IDGains.joint_limit_horizon``), the velocity one by clipping its commands."""
        skel = self._hrp4.skeleton
        worst, i = joint_limit_excess(self._q_lo_list, skel.getPositions().tolist()[6:], self._q_hi_list)
        return (worst, skel.getDof(6 + i).getName()) if i >= 0 else (0.0, "")

    def apply_push(self, force: Sequence[float], duration: float, body: str = "torso") -> None:
        """Apply ``force`` [N] (world frame) at the CoM of ``body`` for ``duration`` [s].

        The force is re-applied at every internal DART step, starting with the next
        one, for ``round(duration / internal_dt)`` steps (at least one), so the
        impulse is force * that number * internal_dt.  Several pushes add up.
        """
        f = vec("apply_push force", force, 3)
        d = scalar("apply_push duration", duration)
        n = int(round(d / self.config.internal_dt))
        if d <= 0.0 or n < 1:
            raise ValueError(
                f"apply_push duration: must be >= internal_dt/2 = {self.config.internal_dt / 2} s, got {d}"
            )
        if not self._hrp4.skeleton.getBodyNode(body):
            into = self._hrp4.merged_links.get(body)
            if into is not None:
                raise ValueError(f"apply_push body: {body!r} is welded to {into!r} and merged into it; list it in "
                                 f"PlantConfig.keep_links to push it")
            raise ValueError(f"apply_push body: the robot has no body {body!r}")
        self._hrp4.add_push(body, f, n)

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
        the new velocities), which the next reference absorbs.  (That is the
        velocity controller; the torque controller's targets are in
        ``cosim.torque_control``.)

        Raises:
            ValueError: a reference that is not finite or has an absurd magnitude
                (see ``PlantConfig.max_reference_*``); DART is not touched then.
            RuntimeError: DART diverged (a fall is recorded first).
        """
        sensed = self._sensing
        checked = check_references(refs, sensed.measurement, self.config)
        command = self._controller.commands(checked, sensed.measurement, sensed.foot_forces)
        self._simulate_period(command)
        return self.measure()

    def save_state(self) -> PlantState:
        """Snapshot of everything that evolves: the states of the world, the sensing and the controller."""
        return PlantState(self._hrp4.save(), self._sensing.save(), self._controller.save())

    def restore_state(self, s: PlantState) -> None:
        """Return to a state from ``save_state`` (of a plant with the same config and obstacles)."""
        if not isinstance(s, PlantState):
            raise ValueError(f"restore_state: expected a PlantState, got {type(s).__name__}")
        self._hrp4.restore(s.world)
        self._sensing.restore(s.sensing)
        self._controller.restore(s.controller)

    # ------------------------------------------------------------------ internals
    def _simulate_period(self, command: StepCommands) -> None:
        """The DART steps of one period, each with ``command(i, touching)``; then the period's measurement."""
        n = self.config.steps_per_period
        w, sensed = self._hrp4, self._sensing
        skel, world = w.skeleton, w.world
        sums = ContactSums()
        drift = self._drift
        for i in range(n):
            tau = command(i, sensed.touching)
            # before setCommands, which makes DART recompute what the drift query needs (~0.17 ms)
            dz = drift.drift(sensed.touching) if drift is not None else 0.0
            skel.setCommands(tau)
            w.apply_pushes()
            world.step(False)
            sensed.add_contacts(sums)
            if dz:
                drift.shift(dz)
        w.clear_external_forces()
        sensed.finish_period(sums, n)
