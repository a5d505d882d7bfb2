"""Torque-level whole-body control: an inverse-dynamics QP for a floating-base biped in DART.

@system InverseDynamicsController
    inputs (one call of ``compute`` per QP, i.e. every ``IDGains.qp_every`` DART steps):
        skeleton state (read from DART)  q (n,), qd (n,), n = 6 + n_j
        IDTargets (world frame, SI, at the current time t):
            com_pos, com_vel, com_acc          (3,)  [m], [m/s], [m/s^2]
            lfoot_pos, lfoot_vel, lfoot_acc    (3,)  [m], [m/s], [m/s^2]  sole frame origin
            lfoot_rot (3,3) [-], lfoot_angvel (3,) [rad/s]                desired orientation
            rfoot_* likewise
            torso_rot, base_rot                (3,3) [-]
            lfoot_stance, rfoot_stance         bool  the foot is a contact (fixed) foot
    outputs:
        joint torques tau_j (n_j,) [N m] for DART FORCE actuators;
        IDSolution: qdd (n,) [rad/s^2, m/s^2], contact forces (k, 3) [N] at the
        sole corners (world frame), their points (k, 3) [m], solver exit flag
    parameters:
        IDGains (PD gains [1/s^2], [1/s], task weights [-], regularisation [-]),
        friction coefficient mu [-], joint effort limits (n_j,) [N m],
        posture q_j0 (n_j,) [rad]
    state: none (a pure function of the skeleton state and the targets)

Math
----
Equations of motion of the floating-base robot (DART ordering: the 6 free-joint
coordinates first, then the n_j joints):

    M(q) qdd + h(q, qd) = S^T tau + sum_c J_c(q)^T f_c,

with M the mass matrix, h = Coriolis + gravity forces (``getCoriolisAndGravityForces``),
S = [0 I] the joint selection, J_c (3 x n) the world linear Jacobian of contact
point c and f_c (3,) [N] the ground force on it.  The contact points are the 4
bottom corners of each sole box in contact, moved towards the sole centre by
the factor ``IDGains.cop_margin`` (so the planned CoP keeps off the edges).  The
decision variables of the QP
are x = (phi, qdd) with phi = f / m (m the robot mass; forces per unit mass,
[m/s^2], for conditioning).

Hard constraints:

* floating base (the 6 unactuated rows, divided by m):
  M_b qdd / m - J_cb^T phi = -h_b / m;
* each stance foot (6 rows): J_f qdd + Jdot_f qd = -k_stance v_f, with J_f the
  world Jacobian [angular; linear] of the sole frame (``getWorldJacobian``) and
  Jdot_f its classical time derivative (``getJacobianClassicDeriv`` in the world
  frame), v_f the sole's spatial velocity (the damping keeps drift from
  accumulating; 0 = pure rigid contact);
* linearised friction pyramid at each corner (flat ground, world z normal):
  |phi_x| <= mu phi_z, |phi_y| <= mu phi_z, phi_z >= phi_min (>= 0);
* joint position limits q_lo <= q_j <= q_hi (the skeleton's, from the URDF), as
  bounds on the joint accelerations with a look-ahead h
  (``IDGains.joint_limit_horizon``): q_j + h qd_j + h^2/2 qdd_j in [q_lo, q_hi],
      2 (q_lo - q_j - h qd_j) / h^2 <= qdd_j <= 2 (q_hi - q_j - h qd_j) / h^2
  (the interval is never empty; a joint past a limit is driven back).  DAQP
  takes them as simple bounds.  If the QP has no solution with them (a stance
  leg at a limit whose foot and base cannot both be held) it is solved again
  without them, and ``IDSolution.joint_limits`` says so.

Cost (sum of weighted squared residuals; every feedback term is a PD):

* CoM acceleration: the Newton equation m cdd = sum f + m g makes the CoM task
  linear in the forces, cdd = sum phi + g, with the target
  cdd* = cdd_ref + Kp (c_ref - c) + Kd (cd_ref - cd)                 [m/s^2];
* centroidal angular momentum damping: Ldot = sum (p_c - c) x f_c (the Euler
  equation about the CoM; pushes are not known to the controller), target
  Ldot* = -K_L L, with L = A_L qd [N m s].  A_L comes from the mass matrix: the
  free-joint rows M_b qd are the generalised momentum of the base coordinates,
  i.e. J_rel^T (L_o^B, P^B) with J_rel the free joint's relative Jacobian and
  (L_o^B, P^B) the spatial momentum about the base origin o in the base frame,
  so with R the base rotation
      (L_o, P) = blockdiag(R, R) J_rel^{-T} M_b qd,     L = L_o - (c - o) x P.
  (dartpy 6.20's FreeJoint uses world-frame [w; v] velocities, J_rel =
  blockdiag(R^T, R^T): then (L_o, P) = M_b qd, A_L = M[0:3] - [c - o]x M[3:6]
  and L = (M_b qd)[0:3] - (c - o) x (M_b qd)[3:6], without the 6 x 6 solve.
  The controller checks this convention once, at construction, on the actual
  root joint (``cosim.centroidal.root_velocities_are_world_twist``: J_rel(q) against
  blockdiag(R(q)^T, R(q)^T) at probe poses, without touching the skeleton's
  state) and uses the general form otherwise.  With that convention the base's
  angular velocity is qd[0:3] as well: its angular Jacobian is [I 0] and its
  time derivative 0, so the base orientation task below does not ask DART
  for them.)  The residual is divided by m;
* swing foot (6D): J_f qdd + Jdot_f qd = a_f*, linear part
  a* = a_ref + Kp (p_ref - p) + Kd (v_ref - v), angular part
  alpha* = Kp log(R_ref R^T) + Kd (w_ref - w);
* torso and base orientation (angular rows only): alpha* = Kp log(R_ref R^T) - Kd w,
  with a weight that grows with the error e = |log(R_ref R^T)|, w (1 + (e / e_0)^2):
  they give way to the CoM task for small leans but not without bound (a
  torso that gives way entirely runs away in the hip strategy, 35 deg in 0.3 s);
* posture: qdd_j* = Kp (q_j0 - q_j) - Kd qd_j (a much lower weight on the leg
  joints, which the feet, CoM and base tasks already determine: a posture
  pull there fights the CoM acceleration);
* regularisation: w_qdd ||qdd||^2 + w_force ||phi||^2.

The QP min 1/2 x^T H x + g^T x subject to the constraints is solved with DAQP.
The joint torques are the actuated rows of the inverse dynamics,

    tau = (M qdd + h - J_c^T f)[6:],

clipped to the joint effort limits.  Priorities are set by the weights: the CoM
task has the largest, so when the references ask for a centre of pressure
outside the soles the QP keeps the CoM acceleration and lets the angular
momentum, the torso / base orientation, the swing foot and the posture give way
(e.g. the upper body rotates: the "hip strategy").  A foot that leaves the
ground is a swing foot: its forces are not variables, so the QP never pulls
on the ground.

Implementation
--------------
The QP's buffers are built once per contact set and written in place (``cosim.id_qp_layout``); the
angular momentum comes from the mass matrix (``cosim.centroidal``).  DART is asked once per call
for M, h, each Jacobian and each transform (world transforms with ``Frame.getTransform()``, whose
default frame is the world: the same matrix as ``getWorldTransform()``, whose dartpy binding costs
~2 us more per call).  Small 3- and 6-vector arithmetic is done on Python floats, in the same order
as the vector expressions it stands for (numpy costs 1-5 us per call on such vectors).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Union

import daqp
import dartpy as dart
import numpy as np

from cosim.centroidal import (
    angular_momentum_general,
    angular_momentum_world_twist,
    root_velocities_are_world_twist,
    skew,
    skew_stack,
)
from cosim.id_gains import IDGains
from cosim.id_qp_layout import INF, QPLayout, build_layout
from cosim.wbc import so3_log_xyz

__all__ = ["IDGains", "IDSolution", "IDTargets", "InverseDynamicsController", "skew"]

_G = (0.0, 0.0, -9.81)  # gravity [m/s^2]


#: a 3-vector target: a list of 3 Python floats (what ``compute`` computes with) or a (3,) array
Vec3 = Union[list[float], np.ndarray]  # noqa: UP007 (a runtime alias)


def _floats(x: Vec3) -> list[float]:
    """A 3-vector target as Python floats (a list as it is: ``cosim.torque_control`` builds them so)."""
    return x if type(x) is list else np.asarray(x, dtype=float).tolist()


@dataclass
class IDTargets:
    """Desired task quantities at the current time (world frame, SI units).

    The 3-vectors are lists of 3 floats or (3,) arrays (``compute`` works on Python floats: lists
    save a conversion each way); the rotations are (3, 3) arrays (``compute`` multiplies them)."""

    com_pos: Vec3
    com_vel: Vec3
    com_acc: Vec3
    lfoot_pos: Vec3
    lfoot_vel: Vec3
    lfoot_acc: Vec3
    lfoot_rot: np.ndarray
    lfoot_angvel: Vec3
    rfoot_pos: Vec3
    rfoot_vel: Vec3
    rfoot_acc: Vec3
    rfoot_rot: np.ndarray
    rfoot_angvel: Vec3
    torso_rot: np.ndarray
    base_rot: np.ndarray
    lfoot_stance: bool = True
    rfoot_stance: bool = True


@dataclass
class IDSolution:
    """One QP solution.

    Attributes:
        tau: joint torques after clipping (n_j,) [N m].
        qdd: generalised accelerations (n,).
        forces: ground forces on the contact points (k, 3) [N], world frame.
        points: the contact points (k, 3) [m], world frame (4 per stance sole).
        exitflag: DAQP's exit flag (1, 2: optimal; otherwise the torques are the
            gravity-compensating fallback, see ``InverseDynamicsController.compute``).
        joint_limits: the joint-limit bounds were in the solved QP (False: not
            enforced, or the QP had no solution with them).
    """

    tau: np.ndarray
    qdd: np.ndarray
    forces: np.ndarray
    points: np.ndarray
    exitflag: int
    joint_limits: bool = False



class InverseDynamicsController:
    """Inverse-dynamics QP whole-body controller (see the module docstring).

    Args:
        skeleton: the DART skeleton (FreeJoint root, 6 DoFs first).
        gains: gains and weights.
        lfoot, rfoot, torso: body nodes of the two sole frames and the torso.
        sole_corners: (left, right) bottom corners of each sole, (4, 3) each, in
            the sole body frame [m].
        posture: joint reference of the posture task (n_j,) [rad].
        friction: Coulomb friction coefficient of the sole-ground contact [-].
        effort_limits: joint torque limits (n_j,) [N m] (inf = none).
    """

    def __init__(
        self,
        skeleton,
        gains: IDGains,
        lfoot,
        rfoot,
        torso,
        sole_corners: tuple[np.ndarray, np.ndarray],
        posture: np.ndarray,
        friction: float,
        effort_limits: np.ndarray,
    ) -> None:
        self._skel = skeleton
        self.gains = gains
        self._feet = (lfoot, rfoot)
        self._torso = torso
        self._base = skeleton.getRootBodyNode()
        self._root = skeleton.getRootJoint()
        self._n = int(skeleton.getNumDofs())
        self._nj = self._n - 6
        self._mass = float(skeleton.getMass())
        corners = [np.asarray(c, dtype=float).reshape(4, 3) for c in sole_corners]
        mid = [c.mean(axis=0) for c in corners]
        self._corners = tuple(m + gains.cop_margin * (c - m) for c, m in zip(corners, mid))
        posture = np.asarray(posture, dtype=float)
        if posture.shape != (self._nj,):
            raise ValueError(f"posture: expected shape ({self._nj},), got {posture.shape}")
        lim = np.asarray(effort_limits, dtype=float)
        if lim.shape != (self._nj,) or np.any(lim <= 0.0):
            raise ValueError(f"effort_limits: expected {self._nj} values > 0 (inf = unlimited)")
        if not (friction >= 0.0 and math.isfinite(friction)):
            raise ValueError(f"friction: must be a finite number >= 0, got {friction!r}")
        self._posture = posture.copy()
        # posture weight per joint: the leg chains (sole .. root) get w_posture_legs
        self._w_posture = np.full(self._nj, gains.w_posture)
        for foot in self._feet:
            bn = foot
            while bn is not None:
                joint = bn.getParentJoint()
                for i in range(joint.getNumDofs()):
                    k = joint.getIndexInSkeleton(i) - 6
                    if k >= 0:
                        self._w_posture[k] = gains.w_posture_legs
                bn = bn.getParentBodyNode()
        self._tau_max = lim.copy()
        # joint position limits [rad] (inf = none); enforced as acceleration bounds if the horizon is > 0
        self._q_lo = np.asarray(skeleton.getPositionLowerLimits(), dtype=float)[6:]
        self._q_hi = np.asarray(skeleton.getPositionUpperLimits(), dtype=float)[6:]
        if np.any(self._q_lo > self._q_hi):
            raise ValueError("skeleton: a joint has a position lower limit above its upper limit")
        self._q_lim = np.stack([self._q_hi, self._q_lo])  # (2, n_j): the rows of QPViews.bounds_j
        self._tau_min = -self._tau_max
        self._mu = float(friction)
        self._world = dart.dynamics.Frame.World()
        # posture task on the joints, folded into the gradient: -2 w_p (Kp (q_j0 - q_j) - Kd qd_j)
        self._w_posture2 = 2.0 * self._w_posture
        self._layouts: dict[tuple[bool, bool], QPLayout] = {}
        self._layouts_gains = gains  # the gains the cached layouts were built with
        # the free joint's velocities are the base's world twist: L without the 6 x 6 solve
        self._world_twist = root_velocities_are_world_twist(self._root)

    # ------------------------------------------------------------------ helpers
    def centroidal_momentum_matrix(self, M: np.ndarray | None = None) -> np.ndarray:
        """A_L (3, n): the centroidal angular momentum L = A_L qd [N m s] (module docstring)."""
        if M is None:
            M = self._skel.getMassMatrix()
        T = self._base.getWorldTransform()
        R = T.rotation()
        o = T.translation()
        c = self._skel.getCOM()
        # spatial momentum about o in base coordinates: J_rel^{-T} M_b qd
        hb = np.linalg.solve(np.asarray(self._root.getRelativeJacobian()).T, M[0:6])
        return R @ hb[0:3] - skew(c - o) @ (R @ hb[3:6])

    def angular_momentum(self, M: np.ndarray | None = None) -> np.ndarray:
        """Centroidal angular momentum L = A_L qd (3,) [N m s], world frame."""
        if M is None:
            M = self._skel.getMassMatrix()
        skel = self._skel
        return self._angular_momentum(M, skel.getVelocities(), skel.getCOM(), self._base.getWorldTransform())

    def _angular_momentum(self, M: np.ndarray, qd: np.ndarray, c: np.ndarray, T_base) -> np.ndarray:
        """L from the mass matrix, the velocities, the CoM and the base's world transform.

        With world-twist free-joint velocities (checked at construction) the
        spatial momentum about the base origin o is M_b qd itself; otherwise the
        general form (module docstring) maps it through J_rel^{-T}.
        """
        if not self._world_twist:
            return angular_momentum_general(self._root, M, qd, c, T_base)
        return angular_momentum_world_twist(M, qd, c, T_base)

    def _angular_momentum_general(self, M: np.ndarray, qd: np.ndarray, c: np.ndarray, T_base) -> np.ndarray:
        """L for any free-joint velocity convention (``cosim.centroidal.angular_momentum_general``)."""
        return angular_momentum_general(self._root, M, qd, c, T_base)

    # ------------------------------------------------------------------ the QP
    def _layout(self, stance: tuple[bool, bool]) -> QPLayout:
        """The QP layout of a contact set (built on first use, then reused while ``gains`` is the same)."""
        if self.gains is not self._layouts_gains:
            self._layouts.clear()
            self._layouts_gains = self.gains
        hit = self._layouts.get(stance)
        if hit is None:
            hit = build_layout(stance, self.gains, self._n, self._mass, self._mu, self._corners, self._w_posture,
                               self._world_twist)
            self._layouts[stance] = hit
        return hit

    def _orientation_rows(self, node, R: np.ndarray, rot: np.ndarray, kp: float, kd: float, w: float, e0: float,
                          qd: np.ndarray, A_task: np.ndarray, row: int, nb_rows: list[float],
                          w2_rows: list[float]) -> int:
        """The 3 angular task rows of a body's orientation (J into ``A_task`` at ``row``, the targets
        Kp e - Kd w - Jdot qd, negated, onto ``nb_rows``, twice the error-grown weight onto ``w2_rows``); the
        next row."""
        skel, world = self._skel, self._world
        e = so3_log_xyz(rot @ R.T)
        J = skel.getAngularJacobian(node, world)
        A_task[row : row + 3] = J
        v = (J @ qd).tolist()
        jd = (skel.getAngularJacobianDeriv(node, world) @ qd).tolist()
        nb_rows += (-(kp * e[0] - kd * v[0] - jd[0]), -(kp * e[1] - kd * v[1] - jd[1]), -(kp * e[2] - kd * v[2] - jd[2]))
        if e0 > 0.0:
            err = np.array(e)
            w = w * (1.0 + float(err @ err) / (e0 * e0))
        w2 = 2.0 * w
        w2_rows += (w2, w2, w2)
        return row + 3

    def compute(self, t: IDTargets) -> IDSolution:
        """Solve the QP for the current skeleton state; return torques, accelerations and forces.

        If DAQP does not report an optimal solution (it should not happen: f = 0
        with free-fall accelerations is always feasible) the torques are
        tau = h_j (gravity and Coriolis compensation of the joints) and
        ``exitflag`` says why.
        """
        g = self.gains
        skel = self._skel
        n, m = self._n, self._mass
        world = self._world
        q = skel.getPositions()
        qd = skel.getVelocities()
        M = skel.getMassMatrix()
        h = skel.getCoriolisAndGravityForces()
        c = skel.getCOM()
        cd = skel.getCOMLinearVelocity()
        stance = (bool(t.lfoot_stance), bool(t.rfoot_stance))
        # the cached layout of this contact set, looked up inline (a method call per QP costs more)
        lay = self._layouts.get(stance) if g is self._layouts_gains else None
        if lay is None:
            lay = self._layout(stance)
        k, nf = lay.k, lay.nf
        A, lo, H, grad = lay.A, lay.lo, lay.H, lay.grad
        A_task, nb_task = lay.A_task, lay.nb_task

        # feet: a stance foot's Jacobian goes to its equality rows, a swing foot's to a 6D motion task
        # (rows of A_task, targets b = a* - Jdot qd)
        s, row = 0, 0
        # the targets b of the task rows in row order, negated (-b: the gradient's sign, see the cost
        # below), written into nb_task at once (one conversion of a list: a slice assignment per task
        # converts a tuple each time)
        nb_rows: list[float] = []
        for i, node in enumerate(self._feet):
            T = node.getTransform()  # = getWorldTransform() (world is the default frame), cheaper in dartpy
            if lay.stance[i]:
                lay.J_stance[s] = skel.getWorldJacobian(node)  # at the frame origin (no offset argument)
                lay.Jd_stance[6 * s : 6 * s + 6] = skel.getJacobianClassicDeriv(node, world)
                lay.T_stance[s] = T.matrix()
                s += 1
            else:
                J = skel.getWorldJacobian(node)
                A_task[row : row + 6] = J
                # (the swing foot's targets read here only: a stance foot has none)
                pos, vel, acc, rot, w_ref = (
                    (t.lfoot_pos, t.lfoot_vel, t.lfoot_acc, t.lfoot_rot, t.lfoot_angvel) if i == 0
                    else (t.rfoot_pos, t.rfoot_vel, t.rfoot_acc, t.rfoot_rot, t.rfoot_angvel)
                )  # fmt: skip
                pos, vel, acc, w_ref = _floats(pos), _floats(vel), _floats(acc), _floats(w_ref)
                # b = [Kp log(R_ref R^T) + Kd (w_ref - w); a_ref + Kp (p_ref - p) + Kd (v_ref - v)] - Jdot qd,
                # element by element on Python floats (6- and 3-vectors: one numpy call each costs more)
                jd = (skel.getJacobianClassicDeriv(node, world) @ qd).tolist()
                v = (J @ qd).tolist()
                e = so3_log_xyz(rot @ T.rotation().T)
                kp, kd = g.kp_foot, g.kd_foot
                p = T.translation().tolist()
                nb_rows += (
                    -(kp * e[0] + kd * (w_ref[0] - v[0]) - jd[0]),
                    -(kp * e[1] + kd * (w_ref[1] - v[1]) - jd[1]),
                    -(kp * e[2] + kd * (w_ref[2] - v[2]) - jd[2]),
                    -(acc[0] + kp * (pos[0] - p[0]) + kd * (vel[0] - v[3]) - jd[3]),
                    -(acc[1] + kp * (pos[1] - p[1]) + kd * (vel[1] - v[4]) - jd[4]),
                    -(acc[2] + kp * (pos[2] - p[2]) + kd * (vel[2] - v[5]) - jd[5]),
                )
                row += 6
        # torso and base orientation (angular rows), weights growing with the error; the base is the
        # second of the two, unrolled (the loop's tuple of per-task arguments cost ~3 us per QP)
        e0 = math.radians(g.orientation_soft_deg)
        T_base = self._base.getTransform()
        w2_rows: list[float] = []  # twice their weights, written at once
        torso = self._torso
        row = self._orientation_rows(torso, torso.getTransform().rotation(), t.torso_rot, g.kp_torso, g.kd_torso,
                                     g.w_torso, e0, qd, A_task, row, nb_rows, w2_rows)
        if self._world_twist:
            # the root's velocities are the base's world twist: w = qd[0:3], J = [I 0] (set by
            # _layout), Jdot = 0 (DART's own products R R^T give these up to ~1e-13 round-off;
            # x - 0.0 is x, so the Jdot qd term is left out)
            e = so3_log_xyz(t.base_rot @ T_base.rotation().T)
            v = qd[0:3].tolist()
            kp, kd, w = g.kp_base, g.kd_base, g.w_base
            nb_rows += (-(kp * e[0] - kd * v[0]), -(kp * e[1] - kd * v[1]), -(kp * e[2] - kd * v[2]))  # Kp e - Kd w
            if e0 > 0.0:
                err = np.array(e)
                w = w * (1.0 + float(err @ err) / (e0 * e0))
            w2 = 2.0 * w
            w2_rows += (w2, w2, w2)
            row += 3
        else:
            row = self._orientation_rows(self._base, T_base.rotation(), t.base_rot, g.kp_base, g.kd_base, g.w_base,
                                         e0, qd, A_task, row, nb_rows, w2_rows)
        nb_task[:] = nb_rows  # every row: the swing feet's, the torso's, the base's
        lay.w2_task[row - 6 : row] = w2_rows  # (the swing rows' weights are constant, set by the layout)

        # cost: motion tasks on qdd; CoM and angular momentum on phi; diagonal terms
        V = lay.views
        # 2 A^T W A and -2 A^T W b as A^T (2W A) and (2W A)^T (-b): scaling by 2 and negating are
        # exact in floating point (the products and sums scale with them; no subnormal weighted entries
        # here), so the same bits with 2 numpy calls fewer; matmul writes into the views with BLAS
        WA2 = np.multiply(A_task, V.w2_col, out=V.WA2)
        np.matmul(A_task.T, WA2, out=V.H_qdd)
        np.matmul(WA2.T, nb_task, out=V.grad_qdd)
        if k:
            # stance feet: J qdd = -Jdot qd - k_stance v
            # (element by element on floats: the same operations as -(a) - k b on the arrays, 3 numpy calls fewer)
            ks = g.k_stance
            # (into both bounds at once: an equality; hi and lo are the rows of one buffer)
            V.eq_stance[:] = [-a - ks * b for a, b in zip((lay.Jd_stance @ qd).tolist(), (V.A_stance_qdd @ qd).tolist())]
            r = lay.corners @ V.R_stance_T  # (n_stance, 4, 3) corner offsets, world
            points = (V.p_col + r).reshape(k, 3)
            # linear Jacobian of each corner: J_v - [r]x J_w
            ns = len(r)
            np.subtract(
                V.J_lin, (skew_stack(r.reshape(k, 3)).reshape(ns, 12, 3) @ V.J_ang).reshape(ns, 4, 3, n), out=V.Jc4
            )
            # CoM acceleration (Newton: cdd = sum phi + g) and angular momentum rate (Euler, / m);
            # -2 w_com (cdd* - g) with cdd* = a_ref + Kp (c_ref - c) + Kd (cd_ref - cd), on Python floats
            w2, kp, kd = -2.0 * g.w_com, g.kp_com, g.kd_com
            a, p, v, ci, vi = _floats(t.com_acc), _floats(t.com_pos), _floats(t.com_vel), c.tolist(), cd.tolist()
            com_grad = (
                w2 * (a[0] + kp * (p[0] - ci[0]) + kd * (v[0] - vi[0]) - _G[0]),
                w2 * (a[1] + kp * (p[1] - ci[1]) + kd * (v[1] - vi[1]) - _G[1]),
                w2 * (a[2] + kp * (p[2] - ci[2]) + kd * (v[2] - vi[2]) - _G[2]),
            )
            L = self._angular_momentum(M, qd, c, T_base)
            # cost w_com |S phi - (cdd* - g)|^2 + w_momentum |R_x phi + k_L L / m|^2, with
            # R_x = [[r_1]x ... [r_k]x], r = p - c (its transpose: [-r]x = [r]x^T stacked)
            RxT = skew_stack(c - points).reshape(nf, 3)
            np.add(lay.H_force, (2.0 * g.w_momentum) * (RxT @ RxT.T), out=V.H_phi)
            np.add(
                com_grad,  # -2 w_com S^T (cdd* - g): the same 3-block for every point
                (RxT @ ((2.0 * g.w_momentum * g.k_momentum / m) * L)).reshape(k, 3),
                out=V.grad_phi,
            )
        else:
            points = np.zeros((0, 3))
        lay.H_diag += lay.diag
        V.grad_joints -= self._w_posture2 * (g.kp_posture * (self._posture - q[6:]) - g.kd_posture * qd[6:])

        # constraints: floating base (6 rows), then the stance feet (written above), then friction (constant)
        np.negative(V.Jc_base_T, out=V.A_base_phi)
        np.divide(M[0:6], m, out=V.A_base_qdd)
        np.divide(h[0:6], -m, out=V.eq_base)  # = -h_b / m exactly, into both bounds (broadcast over the 2 rows)
        hi = lay.hi
        Jc = lay.Jc
        hj = g.joint_limit_horizon
        limited = hj > 0.0
        if limited:
            # 2 (q_lim - q - h qd) / h^2 on the joint accelerations (the last n_j variables);
            # an infinite limit gives an infinite bound, clipped to DAQP's "none"
            c2, ahead = 2.0 / (hj * hj), q[6:] + hj * qd[6:]
            # both bounds at once, (hi; lo) rows of one view, element by element as c2 * (q_lim - ahead);
            # clipped as maximum then minimum (what np.clip computes, NaN included), without np.clip's
            # Python-level argument handling (~4 us per call)
            lim = V.bounds_j
            np.subtract(self._q_lim, ahead, out=lim)
            np.multiply(c2, lim, out=lim)
            np.minimum(np.maximum(lim, -INF, out=lim), INF, out=lim)
            x, _fval, exitflag, _info = daqp.solve(H, grad, A, lay.hi_b, lay.lo_b, lay.sense_b)
            exitflag = int(exitflag)
            if exitflag not in (1, 2):  # no solution with the limits: keep the robot controlled without them
                limited = False
        if not limited:
            x, _fval, exitflag, _info = daqp.solve(H, grad, A, hi, lo, lay.sense)
            exitflag = int(exitflag)
        if exitflag in (1, 2):
            x = np.asarray(x)
            qdd = x[nf:]
            f = m * x[:nf]
            tau = (M @ qdd + h - Jc.T @ f)[6:]
        else:
            qdd = np.zeros(n)
            f = np.zeros(nf)
            tau = h[6:].copy()
        tau = np.minimum(np.maximum(tau, self._tau_min), self._tau_max)  # = np.clip, cheaper
        return IDSolution(tau=tau, qdd=qdd, forces=f.reshape(k, 3), points=points, exitflag=exitflag,
                          joint_limits=limited)
