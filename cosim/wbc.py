"""Velocity-level whole-body control (WBC) for a floating-base humanoid in DART.

@system WholeBodyController
    inputs:
        skeleton state (read from DART)  q (n,), v (n,), n = 6 + n_j
        TaskTargets (world frame, at the current time t):
            com_pos, com_vel, com_acc (3,)  [m], [m/s], [m/s^2]
            lfoot_pos, lfoot_vel      (3,)  [m], [m/s]   sole frame origin
            lfoot_rot                 (3,3) [-]          desired sole orientation
            rfoot_pos, rfoot_vel, rfoot_rot              likewise
            torso_rot, base_rot       (3,3) [-]          desired orientations
        substeps n, substep duration dt [s]   (the control period is T = n dt)
    outputs:
        joint velocity commands  qdot_j (n, n_j) [rad/s], one row per DART step,
        for DART VELOCITY actuators
    parameters:
        WBCGains (feedback gains [1/s], task weights [-], damping [-])
    state: none (a pure function of the skeleton state and the targets)

Math
----
Let v = (v_b, qdot_j) be the generalised velocity (6 floating-base + n_j joint
velocities, DART ordering).  Each task i has a world-frame Jacobian J_i (m_i x n)
and a desired task velocity with proportional feedback on the task error:

    feet (6D)    xdot_f* = [ k_f log(R_f* R_f^T) ;  v_f* + k_f (p_f* - p_f) ]
                 (k_f = k_stance_foot, default 0, for a stance foot: in contact
                 and v_f* = 0; it cannot move, so feedback would move the base)
    CoM (3D)     cdot*   = c_dot* + k_c (c* - c)
    torso (3D)   w_t*    = k_t log(R_t* R_t^T)       (angular rows only)
    base  (3D)   w_b*    = k_b log(R_b* R_b^T)
    posture      qdot_j* = k_p (q_j0 - q_j)           (regularisation)

``log`` is the SO(3) logarithm (rotation vector of the orientation error, in the
world frame, matching the angular rows of DART world Jacobians).  The command is
the solution of the weighted least-squares problem

    min_v  sum_i w_i || J_i v - xdot_i* ||^2 + w_p || S v - qdot_j* ||^2 + eps ||v||^2

(S selects the joint velocities), i.e. of the small linear system

    (A^T A + w_p S^T S + eps I) v = A^T b + w_p S^T qdot_j*,
    A = [sqrt(w_i) J_i]_i,  b = [sqrt(w_i) xdot_i*]_i.

The feet have the largest weight, so that a stance foot is (almost) not asked to
move; the floating-base part v_b of the solution is discarded: the base motion
results from DART's contact dynamics.  The joint part is uniformly scaled down if
any joint would exceed its velocity limit (this keeps the direction of the
task-space motion), then each joint's command is clipped so that the joint
reaches at most its position limit by the end of the period (q_lo - q) / T <=
qdot_j <= (q_hi - q) / T (a joint past a limit is driven back).  With the command held over a control period T, the error
dynamics of each task are e_{k+1} = (1 - k T) e_k, so gains must satisfy k < 2/T
(k <= 1/T for no overshoot).

CoM acceleration feed-forward
-----------------------------
The references describe the end of the period (``com_vel`` is the velocity
wanted at t + T).  With DART velocity actuators a command is reached within one
DART step, so the period is split in its n DART steps and step i = 1..n gets the
CoM feed-forward velocity v* - (n - i) dt a*: the CoM velocity then ends the
period at v* (instead of lagging by T a*/2 with a constant command, which the
gait generator would see as a persistent loss of DCM).  The system is linear in
the right-hand side, so this costs one extra right-hand side in the same solve:
qdot_i = qdot(b) - (n - i) dt qdot(b_a), b_a = a* in the CoM rows, 0 elsewhere.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

import numpy as np

__all__ = [
    "WBCGains",
    "TaskTargets",
    "WholeBodyController",
    "rotz",
    "rotz_entries",
    "rotz_stack",
    "so3_log",
    "so3_log_xyz",
    "yaw_of",
    "rpy_of",
]


@dataclass(frozen=True)
class WBCGains:
    """Feedback gains [1/s] and weights [-] of the whole-body controller.

    Gains multiply the task errors (m or rad) to give a corrective velocity.
    Set every ``k_*`` to 0 for pure feed-forward tracking.
    """

    k_foot: float = 20.0
    #: feedback gain of a foot that is in contact with zero reference velocity (a
    #: stance foot cannot move: feedback there only moves the base, i.e. the CoM)
    k_stance_foot: float = 0.0
    k_com: float = 20.0
    k_torso: float = 10.0
    k_base: float = 10.0
    k_posture: float = 2.0
    w_foot: float = 100.0
    w_com: float = 10.0
    w_torso: float = 1.0
    w_base: float = 0.3
    w_posture: float = 1.0e-4
    damping: float = 1.0e-6

    def __post_init__(self) -> None:
        for f in fields(self):
            v = getattr(self, f.name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or v < 0.0:
                raise ValueError(f"WBCGains.{f.name}: must be a finite number >= 0, got {v!r}")
        if self.w_foot <= 0.0:
            raise ValueError("WBCGains.w_foot: must be > 0 (the feet task keeps the stance foot still)")
        if self.damping <= 0.0 and self.w_posture <= 0.0:
            raise ValueError("WBCGains: damping or w_posture must be > 0 (otherwise the system can be singular)")


@dataclass
class TaskTargets:
    """Desired task-space quantities at the current time, world frame, SI units."""

    com_pos: np.ndarray
    com_vel: np.ndarray
    com_acc: np.ndarray
    lfoot_pos: np.ndarray
    lfoot_vel: np.ndarray
    lfoot_rot: np.ndarray
    rfoot_pos: np.ndarray
    rfoot_vel: np.ndarray
    rfoot_rot: np.ndarray
    torso_rot: np.ndarray
    base_rot: np.ndarray
    lfoot_stance: bool = False
    rfoot_stance: bool = False


# --------------------------------------------------------------------------- SO(3) helpers
def rotz(yaw: float) -> np.ndarray:
    """Rotation matrix about z by ``yaw`` [rad]."""
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def rotz_entries(yaws: list[float]) -> list[float]:
    """The entries of the rotation matrices about z of ``yaws`` [rad], row-major, one matrix after
    the other (9 per yaw): what ``rotz_stack`` converts, for a caller that converts them together
    with other values."""
    flat: list[float] = []
    for yaw in yaws:
        c, s = math.cos(yaw), math.sin(yaw)
        flat += (c, -s, 0.0, s, c, 0.0, 0.0, 0.0, 1.0)
    return flat


def rotz_stack(yaws: list[float]) -> np.ndarray:
    """Rotation matrices about z, one per yaw [rad]: (len(yaws), 3, 3), the same as ``rotz`` each.

    Built from one flat list (numpy converts nested lists element by element, ~3x slower).
    """
    return np.array(rotz_entries(yaws)).reshape(len(yaws), 3, 3)


def so3_log(R: np.ndarray) -> np.ndarray:
    """Rotation vector [rad] (axis * angle) of the rotation matrix ``R``.

    With the angle a from cos a = (trace R - 1) / 2 and the skew part
    w = (R_21 - R_12, R_02 - R_20, R_10 - R_01) = 2 sin(a) axis, the result is
    a / (2 sin a) w (w / 2 for a ~ 0; near a = pi the axis comes from the
    diagonal instead).
    """
    return np.array(so3_log_xyz(R))


def so3_log_xyz(R: np.ndarray) -> tuple[float, float, float]:
    """``so3_log(R)`` as three Python floats.

    The common case works on Python floats (numpy calls on 3-vectors would be
    most of the cost of this function); callers that go on with float
    arithmetic save the array round trip.
    """
    R = np.asarray(R, dtype=float)
    (r00, r01, r02), (r10, r11, r12), (r20, r21, r22) = R.tolist()
    cos_a = max(-1.0, min(1.0, 0.5 * (r00 + r11 + r22 - 1.0)))
    wx, wy, wz = r21 - r12, r02 - r20, r10 - r01
    angle = math.acos(cos_a)
    if angle < 1.0e-6:
        return (0.5 * wx, 0.5 * wy, 0.5 * wz)
    if angle > math.pi - 1.0e-4:
        # near pi: axis from the diagonal (sign fixed by the small skew part)
        w = (wx, wy, wz)
        axis = np.sqrt(np.maximum((np.diag(R) + 1.0) * 0.5, 0.0))
        k = int(np.argmax(axis))
        for i in range(3):
            if i != k:
                axis[i] = math.copysign(axis[i], R[k, i] + R[i, k])
        if w[k] < 0.0:
            axis = -axis
        x, y, z = (angle * axis / np.linalg.norm(axis)).tolist()
        return (x, y, z)
    scale = angle / (2.0 * math.sin(angle))
    return (scale * wx, scale * wy, scale * wz)


def yaw_of(R: np.ndarray) -> float:
    """Yaw [rad] (ZYX convention) of a rotation matrix (an array)."""
    # the entries as Python floats (one tolist costs less than two numpy scalar reads)
    (r00, _, _), (r10, _, _), _ = R.tolist()
    return math.atan2(r10, r00)


def rpy_of(R: np.ndarray) -> np.ndarray:
    """(roll, pitch, yaw) [rad] with R = Rz(yaw) Ry(pitch) Rx(roll) (R an array)."""
    (r00, _, _), (r10, _, _), (r20, r21, r22) = R.tolist()  # (one tolist: cheaper than five scalar reads)
    pitch = math.asin(max(-1.0, min(1.0, -r20)))
    return np.array([math.atan2(r21, r22), pitch, math.atan2(r10, r00)])


# --------------------------------------------------------------------------- controller
class WholeBodyController:
    """Weighted least-squares velocity-level WBC (see the module docstring).

    Args:
        skeleton: the DART skeleton (floating base first, 6 DoFs).
        gains: feedback gains and weights.
        lfoot, rfoot, torso: DART body nodes of the two sole frames and the torso.
        posture: joint reference for the posture task (n_j,) [rad].
        velocity_limits: joint velocity limits (n_j,) [rad/s] (positive).
    """

    def __init__(
        self,
        skeleton,
        gains: WBCGains,
        lfoot,
        rfoot,
        torso,
        posture: np.ndarray,
        velocity_limits: np.ndarray,
    ) -> None:
        self._skel = skeleton
        self.gains = gains
        self._lfoot = lfoot
        self._rfoot = rfoot
        self._torso = torso
        self._base = skeleton.getRootBodyNode()
        self._n = int(skeleton.getNumDofs())
        self._nj = self._n - 6
        posture = np.asarray(posture, dtype=float)
        if posture.shape != (self._nj,):
            raise ValueError(f"posture: expected shape ({self._nj},), got {posture.shape}")
        vlim = np.asarray(velocity_limits, dtype=float)
        if vlim.shape != (self._nj,) or not np.all(vlim > 0.0):
            raise ValueError(f"velocity_limits: expected {self._nj} positive values")
        self._posture = posture.copy()
        self._vlim = vlim.copy()
        # joint position limits [rad] (inf = none): the commands never drive a joint past them
        self._q_lo = np.asarray(skeleton.getPositionLowerLimits(), dtype=float)[6:]
        self._q_hi = np.asarray(skeleton.getPositionUpperLimits(), dtype=float)[6:]
        if np.any(self._q_lo > self._q_hi):
            raise ValueError("skeleton: a joint has a position lower limit above its upper limit")
        self._zero3 = np.zeros(3)
        g = gains
        # constant part of the normal matrix: posture regularisation + damping
        reg = np.full(self._n, g.damping)
        reg[6:] += g.w_posture
        self._reg = np.diag(reg)
        self._sw = np.sqrt(np.array([g.w_foot] * 12 + [g.w_com] * 3 + [g.w_torso] * 3 + [g.w_base] * 3))

    def desired_task_velocities(self, t: TaskTargets) -> tuple[np.ndarray, np.ndarray]:
        """Task Jacobian A (21 x n, unweighted) and desired task velocities b (21,)."""
        g = self.gains
        skel = self._skel
        rows = []
        rhs = []
        for node, pos, vel, rot, stance in (
            (self._lfoot, t.lfoot_pos, t.lfoot_vel, t.lfoot_rot, t.lfoot_stance),
            (self._rfoot, t.rfoot_pos, t.rfoot_vel, t.rfoot_rot, t.rfoot_stance),
        ):
            T = node.getTransform()  # = getWorldTransform() (world is the default frame), cheaper in dartpy
            k = g.k_stance_foot if stance else g.k_foot
            rows.append(skel.getWorldJacobian(node, self._zero3))
            rhs.append(k * so3_log(rot @ T.rotation().T))
            rhs.append(vel + k * (pos - T.translation()))
        rows.append(skel.getCOMLinearJacobian())
        rhs.append(t.com_vel + g.k_com * (t.com_pos - skel.getCOM()))
        for node, rot, k in ((self._torso, t.torso_rot, g.k_torso), (self._base, t.base_rot, g.k_base)):
            rows.append(skel.getWorldJacobian(node, self._zero3)[:3])
            rhs.append(k * so3_log(rot @ node.getTransform().rotation().T))
        return np.vstack(rows), np.concatenate(rhs)

    def compute(self, targets: TaskTargets, substeps: int = 1, dt: float = 0.0) -> np.ndarray:
        """Joint velocity commands (substeps, n_j) [rad/s] for the current skeleton state.

        Row i (0-based) is for DART step i + 1 of the period; see the module docstring.
        """
        A, b = self.desired_task_velocities(targets)
        A = A * self._sw[:, None]
        B = np.zeros((b.size, 2))
        B[:, 0] = b * self._sw
        B[12:15, 1] = targets.com_acc * self._sw[12:15]
        q_j = self._skel.getPositions()[6:]
        H = A.T @ A + self._reg
        rhs = A.T @ B
        rhs[6:, 0] += self.gains.w_posture * self.gains.k_posture * (self._posture - q_j)
        sol = np.linalg.solve(H, rhs)[6:]
        lag = (substeps - 1 - np.arange(substeps)) * dt  # (n - i) dt for i = 1..n
        qdot = sol[:, 0][None, :] - lag[:, None] * sol[:, 1][None, :]
        ratio = float(np.max(np.abs(qdot) / self._vlim))
        if ratio > 1.0:
            qdot = qdot / ratio
        if dt > 0.0:  # joint position limits: at most reach them by the end of the period
            T = substeps * dt
            np.clip(qdot, (self._q_lo - q_j) / T, (self._q_hi - q_j) / T, out=qdot)
        return qdot
