"""The velocity controller of the plant: the velocity-level WBC (``cosim.wbc``) and its ankle torque limits.

@system VelocityController (a ``cosim.control.Controller``)
    inputs: the period's checked TaskReferences, the measurement and the feet's ground forces
    outputs: joint velocity commands, one row per DART step (zero-order hold of the WBC over the
        period, with its CoM feed-forward ramp), for DART VELOCITY actuators
    parameters: PlantConfig (``gains``, ``ankle_torque_limit``, ``ankle_cop_margin``)
    state: ControllerState (``enabled`` only)

The revolute joints use DART ``VELOCITY`` actuators, so the robot motion comes from DART's contact
dynamics (positions are never written while it runs).  It is the faster of the two controllers
(``benchmarks/bench_plant.py --controller velocity|torque``; README, "Performance"), but its
double-support load split is not determined by its tasks: with torque-limited stance ankles,
DART's contact impacts pick one, and a straight walk starting with the right foot falls (strides
0.2 and 0.3 m; the left-foot start does not), which the torque controller, whose contact forces
are decision variables, does not do.

Stance-ankle torque limits (the ZMP criterion)
----------------------------------------------
With VELOCITY actuators DART tracks every joint velocity command exactly, with whatever torque that
takes (VELOCITY ignores the joint force limits).  For the ankles this is unphysical: a push that
needs more ankle torque than the weight on the sole can balance (e.g. ~190 N m about the sole edge
for the paper's push, against m g * 0.125 m ~ 49 N m) then tips the whole stance foot about a sole
edge: the ZMP locks at a corner and the robot pivots on it like one rigid body.  A real foot cannot
do that while flat: the ankle torque is bounded by where the centre of pressure (CoP) can be, i.e.
inside the sole.  With ``PlantConfig.ankle_torque_limit`` (default on) the ankle pitch and roll
joints use DART ``SERVO`` actuators instead (the constraint solver tracks the same velocity
command, but only within the joint force limits), and before every control period the limits of a
foot that was in contact are set from the ground force f (sole frame, averaged over the previous
period) so that the CoP stays inside the sole shrunk by ``ankle_cop_margin``.  For an ankle at
height h above the sole and a CoP at (r_x, r_y) from the ankle's ground projection, the
quasi-static moment balance of the foot gives the ankle torque on it

    tau_pitch = r_x f_z + h f_x,     tau_roll = -r_y f_z - h f_y,

so r_x in [x_min, x_max] (the sole box edges, times the margin) bounds tau_pitch to
[x_min f_z + h f_x, x_max f_z + h f_x], and likewise for roll (HRP-4: h = 0.093 m, sole 0.25 x
0.13 m, x in +-0.125 m, y in [-0.055, 0.075] m on the left sole, mirrored on the right; with f_z =
m g = 393 N: +-49 N m pitch, -29..+22 N m roll at the default margin 1).  Beyond that the ankle
yields: the body rotates over a flat foot and the CoP saturates at the sole edge, the LIP picture
of a ZMP at the edge of the support polygon, instead of the foot tipping.  A foot without contact
(swing) keeps unlimited torque.  This stands for an ideal foot-flat stabilizer (ankle admittance /
ZMP damping), not for the HRP-4 motor ratings (163 N m pitch, 42 N m roll, above the tipping
torques).

Limits of the model: the force is the previous period's (one period of lag) and the balance is
quasi-static, so at margin 1 a sole can still lift by a fraction of a degree (half the paper's push
in single support: 0.4 deg instead of 4 deg without the limits); in double support the feet can
still tip together (the closed chain through the kinematically driven legs).  A margin below 1
keeps the soles flatter but the kinematic whole-body controller does not know the limits, and the
measured ZMP of normal walking already reaches the sole edges at contact changes: with 0.9 or 0.95
some 10 s IS-MPC walks fall, so the default is 1 (the physical bound itself).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import dartpy as dart
import numpy as np

from cosim.control import ControllerState, StepCommands
from cosim.hrp4_world import HRP4World, box_corners
from cosim.plant_config import PlantConfig
from cosim.plant_signals import CheckedReferences, Measurement, frame_origin
from cosim.wbc import TaskTargets, WholeBodyController, rotz

__all__ = ["AnkleLimits", "VelocityController"]


@dataclass(frozen=True)
class AnkleLimits:
    """One sole's ankle pitch / roll DoFs and the CoP bounds that limit their torques (module docstring).

    ``x_bounds``, ``y_bounds``: the CoP range [m] relative to the ankle's ground projection, in the
    sole frame, already shrunk by the margin; ``height``: h [m]; ``*_sign``: the joint axis' sign
    along the sole's y (pitch) or x (roll) axis.
    """

    pitch: Any
    pitch_sign: float
    x_bounds: tuple[float, float]
    roll: Any
    roll_sign: float
    y_bounds: tuple[float, float]
    height: float
    sole: Any


class VelocityController:
    """The velocity-level WBC with its zero-order hold and ankle torque limits (module docstring)."""

    def __init__(self, world: HRP4World, config: PlantConfig) -> None:
        self._w = world
        self.config = config
        # the feet references are at these sole-frame points (PlantConfig.feet_at_sole_centre)
        self._foot_points = world.foot_points(config.feet_at_sole_centre)
        skel = world.skeleton
        q = skel.getPositions()
        vlim = np.minimum(np.abs(skel.getVelocityLowerLimits()[6:]), skel.getVelocityUpperLimits()[6:])
        vlim = np.where(np.isfinite(vlim) & (vlim > 0.0), vlim, 5.0)
        #: the whole-body controller (``compute(targets, substeps, dt)``), read at every call
        self.whole_body = WholeBodyController(skel, config.gains, world.lsole, world.rsole, world.torso, q[6:], vlim)
        world.set_joint_actuators("velocity")
        self.enabled = bool(config.control_enabled)
        # one row of DART commands per DART step (floating base: 0)
        self._commands = np.zeros((config.steps_per_period, skel.getNumDofs()))
        self._ankles = self._setup_ankles() if config.ankle_torque_limit else []

    def commands(self, refs: CheckedReferences, measurement: Measurement, foot_forces: np.ndarray) -> StepCommands:
        targets = self._targets(refs, measurement)
        n = self.config.steps_per_period
        if self.enabled:
            self._commands[:, 6:] = self.whole_body.compute(targets, n, self.config.internal_dt)
        else:
            self._commands[:] = 0.0
        if self._ankles:
            self._set_ankle_limits(foot_forces)
        rows = self._commands
        return lambda i, _touching: rows[i]

    def save(self) -> ControllerState:
        return ControllerState(self.enabled)

    def restore(self, state: ControllerState) -> None:
        self.enabled = bool(state.enabled)

    def _targets(self, checked: CheckedReferences, m: Measurement) -> TaskTargets:
        """The WBC targets at the current time: the references shifted back by one period."""
        r, vecs = checked.refs, checked.vectors
        T = self.config.control_period
        acc = vecs["com_acc"]
        torso = rotz(float(r.torso_yaw))
        # the reference shifted back to the current time (constant acceleration)
        com_now = vecs["com_pos"] - T * vecs["com_vel"] + 0.5 * T * T * acc
        return TaskTargets(
            com_pos=com_now,
            com_vel=vecs["com_vel"],
            com_acc=acc,
            lfoot_pos=np.array(frame_origin(vecs["lfoot_pos"].tolist(), float(r.lfoot_yaw), self._foot_points[0]))
            - T * vecs["lfoot_vel"],
            lfoot_vel=vecs["lfoot_vel"],
            lfoot_rot=rotz(float(r.lfoot_yaw)),
            rfoot_pos=np.array(frame_origin(vecs["rfoot_pos"].tolist(), float(r.rfoot_yaw), self._foot_points[1]))
            - T * vecs["rfoot_vel"],
            rfoot_vel=vecs["rfoot_vel"],
            rfoot_rot=rotz(float(r.rfoot_yaw)),
            torso_rot=torso,
            base_rot=torso,
            lfoot_stance=bool(m.contact_left and not np.any(vecs["lfoot_vel"])),
            rfoot_stance=bool(m.contact_right and not np.any(vecs["rfoot_vel"])),
        )

    def _setup_ankles(self) -> list[AnkleLimits]:
        """Each sole's ankle pitch / roll DoFs (switched to SERVO actuators) and CoP bounds.

        For each sole: the first two one-DoF joints above the sole frame, told apart
        by their axis in the sole frame (~y: pitch, ~x: roll).
        """
        cfg, w = self.config, self._w
        out = []
        for sole in (w.lsole, w.rsole):
            box = w.sole_box(sole)
            Ts = sole.getWorldTransform()
            Rs = Ts.rotation()
            bottom = (box_corners(box, box.getWorldTransform()) - Ts.translation()) @ Rs  # sole frame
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
                dofs.append((w.skeleton.getDof(joint.getDofName(0)), sign))
            out.append(AnkleLimits(dofs[0][0], dofs[0][1], xb, dofs[1][0], dofs[1][1], yb, h, sole))
        return out

    def _set_ankle_limits(self, foot_forces: np.ndarray) -> None:
        """Ankle torque limits of this period from the feet's ground forces of the last one."""
        thr = self.config.contact_threshold
        for i, a in enumerate(self._ankles):
            (x0, x1), (y0, y1), h = a.x_bounds, a.y_bounds, a.height
            f = a.sole.getTransform().rotation().T @ foot_forces[i]  # world rotation
            if f[2] > thr:
                lo_p, hi_p = x0 * f[2] + h * f[0], x1 * f[2] + h * f[0]
                lo_r, hi_r = -y1 * f[2] - h * f[1], -y0 * f[2] - h * f[1]
            else:  # swing foot: unlimited, as a VELOCITY actuator
                lo_p = lo_r = -math.inf
                hi_p = hi_r = math.inf
            for dof, sign, lo, hi in ((a.pitch, a.pitch_sign, lo_p, hi_p), (a.roll, a.roll_sign, lo_r, hi_r)):
                if sign < 0.0:
                    lo, hi = -hi, -lo
                dof.setForceLowerLimit(lo)
                dof.setForceUpperLimit(hi)
