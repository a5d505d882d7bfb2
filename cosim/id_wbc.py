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
bottom corners of each sole box in contact.  The decision variables of the QP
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
  |phi_x| <= mu phi_z, |phi_y| <= mu phi_z, phi_z >= phi_min (>= 0).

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
  blockdiag(R^T, R^T): then A_L = M[0:3] - [c - o]x M[3:6]; the general form
  above works for either convention.)  The residual is divided by m;
* swing foot (6D): J_f qdd + Jdot_f qd = a_f*, linear part
  a* = a_ref + Kp (p_ref - p) + Kd (v_ref - v), angular part
  alpha* = Kp log(R_ref R^T) + Kd (w_ref - w);
* torso and base orientation (angular rows only): alpha* = Kp log(R_ref R^T) - Kd w;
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
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

import daqp
import dartpy as dart
import numpy as np

from cosim.wbc import so3_log

__all__ = ["IDGains", "IDSolution", "IDTargets", "InverseDynamicsController", "skew"]

_G = np.array([0.0, 0.0, -9.81])
_INF = 1.0e30  # DAQP's "no bound"


@dataclass(frozen=True)
class IDGains:
    """Gains and weights of the inverse-dynamics QP (SI units).

    ``kp_*`` [1/s^2] and ``kd_*`` [1/s] are PD gains on task errors (m or rad)
    giving a desired acceleration; ``w_*`` [-] weight the squared acceleration
    residuals (the angular-momentum one divided by the mass, see the module
    docstring).  ``qp_every`` is how many DART steps one QP solution (the joint
    torques) is held; ``k_stance`` [1/s] damps the velocity of a stance foot;
    ``min_normal_force`` [N] is the least normal force per sole corner in contact;
    ``w_posture_legs`` replaces ``w_posture`` for the joints between the soles and
    the root (the legs are set by the feet, CoM and base tasks; a leg posture task
    would resist the CoM motion).  ``cop_margin`` in (0, 1] shrinks the sole corners the QP puts forces on towards
    the sole centre (the planned CoP then stays that far from the edges, where a
    small model error tips the foot).
    """

    kp_com: float = 100.0
    kd_com: float = 20.0
    kp_foot: float = 900.0
    kd_foot: float = 60.0
    kp_torso: float = 200.0
    kd_torso: float = 28.0
    kp_base: float = 200.0
    kd_base: float = 28.0
    k_momentum: float = 5.0
    kp_posture: float = 100.0
    kd_posture: float = 20.0
    k_stance: float = 10.0
    w_com: float = 10.0
    w_momentum: float = 0.1
    w_swing: float = 1.0
    w_torso: float = 0.1
    w_base: float = 0.05
    w_posture: float = 0.01
    w_posture_legs: float = 1.0e-5
    w_qdd: float = 1.0e-6
    w_force: float = 1.0e-4
    min_normal_force: float = 0.0
    cop_margin: float = 0.85
    qp_every: int = 1

    def __post_init__(self) -> None:
        for f in fields(self):
            v = getattr(self, f.name)
            if f.name == "qp_every":
                if isinstance(v, bool) or not isinstance(v, int) or v < 1:
                    raise ValueError(f"IDGains.qp_every: must be an integer >= 1, got {v!r}")
                continue
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or v < 0.0:
                raise ValueError(f"IDGains.{f.name}: must be a finite number >= 0, got {v!r}")
        if not 0.0 < self.cop_margin <= 1.0:
            raise ValueError(f"IDGains.cop_margin: must be in (0, 1], got {self.cop_margin!r}")
        if self.w_qdd <= 0.0 or self.w_force <= 0.0:
            raise ValueError("IDGains: w_qdd and w_force must be > 0 (the QP Hessian must be positive definite)")


@dataclass
class IDTargets:
    """Desired task quantities at the current time (world frame, SI units)."""

    com_pos: np.ndarray
    com_vel: np.ndarray
    com_acc: np.ndarray
    lfoot_pos: np.ndarray
    lfoot_vel: np.ndarray
    lfoot_acc: np.ndarray
    lfoot_rot: np.ndarray
    lfoot_angvel: np.ndarray
    rfoot_pos: np.ndarray
    rfoot_vel: np.ndarray
    rfoot_acc: np.ndarray
    rfoot_rot: np.ndarray
    rfoot_angvel: np.ndarray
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
    """

    tau: np.ndarray
    qdd: np.ndarray
    forces: np.ndarray
    points: np.ndarray
    exitflag: int


def skew(a: np.ndarray) -> np.ndarray:
    """Cross-product matrix [a]x with [a]x b = a x b."""
    return np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])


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
        self._mu = float(friction)
        self._zero3 = np.zeros(3)
        self._world = dart.dynamics.Frame.World()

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

    def angular_momentum(self) -> np.ndarray:
        """Centroidal angular momentum L (3,) [N m s], world frame."""
        return self.centroidal_momentum_matrix() @ self._skel.getVelocities()

    # ------------------------------------------------------------------ the QP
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
        q = skel.getPositions()
        qd = skel.getVelocities()
        M = skel.getMassMatrix()
        h = skel.getCoriolisAndGravityForces()
        c = skel.getCOM()
        cd = skel.getCOMLinearVelocity()

        stance = (bool(t.lfoot_stance), bool(t.rfoot_stance))
        feet_J = []
        feet_b = []  # Jdot qd
        feet_v = []
        feet_T = []
        for node in self._feet:
            J = skel.getWorldJacobian(node, self._zero3)
            Jd = skel.getJacobianClassicDeriv(node, self._zero3, self._world)
            feet_J.append(J)
            feet_b.append(Jd @ qd)
            feet_v.append(J @ qd)
            feet_T.append(node.getWorldTransform())

        # contact points and their Jacobians
        pts: list[np.ndarray] = []
        Jc_rows: list[np.ndarray] = []
        for i in (0, 1):
            if not stance[i]:
                continue
            T = feet_T[i]
            R, p = T.rotation(), T.translation()
            J = feet_J[i]
            for corner in self._corners[i]:
                r = R @ corner
                pts.append(p + r)
                Jc_rows.append(J[3:6] - skew(r) @ J[0:3])
        k = len(pts)
        nf = 3 * k
        nx = nf + n
        Jc = np.vstack(Jc_rows) if k else np.zeros((0, n))
        points = np.array(pts) if k else np.zeros((0, 3))

        H = np.zeros((nx, nx))
        grad = np.zeros(nx)

        def add(rows_f: np.ndarray | None, rows_q: np.ndarray | None, target: np.ndarray, w: float) -> None:
            """Add w || A x - target ||^2 (A = [rows_f, rows_q]) to 1/2 x^T H x + grad^T x."""
            if w <= 0.0:
                return
            A = np.zeros((target.size, nx))
            if rows_f is not None:
                A[:, :nf] = rows_f
            if rows_q is not None:
                A[:, nf:] = rows_q
            H[:, :] += 2.0 * w * (A.T @ A)
            grad[:] -= 2.0 * w * (A.T @ target)

        # CoM acceleration (Newton: cdd = sum phi + g)
        cdd_star = t.com_acc + g.kp_com * (t.com_pos - c) + g.kd_com * (t.com_vel - cd)
        if k:
            S = np.tile(np.eye(3), (1, k))
            add(S, None, cdd_star - _G, g.w_com)
            # angular momentum rate about the CoM (Euler), divided by m
            A_L = self.centroidal_momentum_matrix(M)
            L = A_L @ qd
            Rx = np.hstack([skew(p - c) for p in points])
            add(Rx, None, -g.k_momentum * L / m, g.w_momentum)
        # swing feet
        for i, (pos, vel, acc, rot, w_ref) in enumerate(
            (
                (t.lfoot_pos, t.lfoot_vel, t.lfoot_acc, t.lfoot_rot, t.lfoot_angvel),
                (t.rfoot_pos, t.rfoot_vel, t.rfoot_acc, t.rfoot_rot, t.rfoot_angvel),
            )
        ):
            if stance[i]:
                continue
            T = feet_T[i]
            v = feet_v[i]
            ang = g.kp_foot * so3_log(rot @ T.rotation().T) + g.kd_foot * (w_ref - v[0:3])
            lin = acc + g.kp_foot * (pos - T.translation()) + g.kd_foot * (vel - v[3:6])
            add(None, feet_J[i], np.concatenate([ang, lin]) - feet_b[i], g.w_swing)
        # torso and base orientation
        for node, rot, kp, kd, w in (
            (self._torso, t.torso_rot, g.kp_torso, g.kd_torso, g.w_torso),
            (self._base, t.base_rot, g.kp_base, g.kd_base, g.w_base),
        ):
            J = skel.getWorldJacobian(node, self._zero3)[0:3]
            Jd = skel.getJacobianClassicDeriv(node, self._zero3, self._world)[0:3]
            alpha = kp * so3_log(rot @ node.getWorldTransform().rotation().T) - kd * (J @ qd)
            add(None, J, alpha - Jd @ qd, w)
        # posture and regularisation (diagonal)
        idx_j = np.arange(nf + 6, nx)
        H[idx_j, idx_j] += 2.0 * self._w_posture
        grad[idx_j] -= 2.0 * self._w_posture * (g.kp_posture * (self._posture - q[6:]) - g.kd_posture * qd[6:])
        diag = np.arange(nx)
        H[diag, diag] += 2.0 * np.where(diag < nf, g.w_force, g.w_qdd)

        # constraints: general rows [floating base (6); stance feet (6 each); friction (4 per corner)]
        n_st = sum(stance)
        n_eq = 6 + 6 * n_st
        n_in = 5 * k
        A = np.zeros((n_eq + n_in, nx))
        lo = np.zeros(n_eq + n_in)
        hi = np.zeros(n_eq + n_in)
        A[0:6, :nf] = -Jc[:, 0:6].T
        A[0:6, nf:] = M[0:6] / m
        lo[0:6] = hi[0:6] = -h[0:6] / m
        r = 6
        for i in (0, 1):
            if stance[i]:
                A[r : r + 6, nf:] = feet_J[i]
                lo[r : r + 6] = hi[r : r + 6] = -feet_b[i] - g.k_stance * feet_v[i]
                r += 6
        mu = self._mu
        for j in range(k):
            ix, iy, iz = 3 * j, 3 * j + 1, 3 * j + 2
            for axis in (ix, iy):  # -mu phi_z <= phi_axis <= mu phi_z as two one-sided rows
                A[r, axis], A[r, iz] = 1.0, -mu
                lo[r], hi[r] = -_INF, 0.0
                A[r + 1, axis], A[r + 1, iz] = 1.0, mu
                lo[r + 1], hi[r + 1] = 0.0, _INF
                r += 2
            A[r, iz] = 1.0
            lo[r], hi[r] = g.min_normal_force / m, _INF
            r += 1
        sense = np.zeros(n_eq + n_in, dtype=np.int32)
        sense[:n_eq] = 5
        x, _fval, exitflag, _info = daqp.solve(H, grad, A, hi, lo, sense)
        exitflag = int(exitflag)
        if exitflag in (1, 2):
            x = np.asarray(x)
            phi = x[:nf]
            qdd = x[nf:]
            f = m * phi
            tau = (M @ qdd + h - Jc.T @ f)[6:]
        else:
            qdd = np.zeros(n)
            f = np.zeros(nf)
            tau = h[6:].copy()
        tau = np.clip(tau, -self._tau_max, self._tau_max)
        return IDSolution(tau=tau, qdd=qdd, forces=f.reshape(k, 3), points=points, exitflag=exitflag)
