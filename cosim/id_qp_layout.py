"""The inverse-dynamics QP's buffers for one contact set, built once and written in place per call.

The cost has no (phi, qdd) cross terms: H = blockdiag(H_phi, H_qdd) + D with

    H_phi = 2 w_com S^T S + 2 w_momentum R_x^T R_x,   S = [I ... I],  R_x = [[r_1]x ... [r_k]x],
    H_qdd = 2 A_task^T W A_task                        (swing feet, torso, base rows),

r_c = p_c - c and D the diagonal of the posture and regularisation terms (``cosim.id_wbc``).  The
QP's dimensions, sparsity, friction rows, S^T S and D depend only on the contact set (which feet are
stance), so they are built once per set (``build_layout``) and each call of
``InverseDynamicsController.compute`` writes the state-dependent blocks in place, through views
made once here (``QPViews``): the stance feet's Jacobians straight into their equality rows, the
corner Jacobians J_v - [r]x J_w of all stance corners in one batched product.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from cosim.id_gains import IDGains

__all__ = ["INF", "QPLayout", "QPViews", "build_layout"]

INF = 1.0e30  # DAQP's "no bound"


@dataclass
class QPLayout:
    """Buffers and constant blocks of the QP for one contact set (which feet are stance).

    The QP's dimensions, its sparsity and the friction rows depend only on the
    contact set, so they are built once per set and the per-call blocks are
    written in place: ``InverseDynamicsController.compute`` fills every block that changes, the others
    (friction rows, the zero blocks) keep their values.
    """

    stance: tuple[bool, bool]
    k: int  # contact points (4 per stance foot)
    nf: int  # force variables (3 k)
    n_eq: int  # equality rows: floating base (6) + 6 per stance foot
    H: np.ndarray  # (nx, nx) Hessian; the (phi, qdd) cross blocks stay 0
    H_diag: np.ndarray  # (nx,) view of the diagonal of H
    grad: np.ndarray  # (nx,)
    A: np.ndarray  # (n_eq + 5 k, nx); friction rows constant, A[6:n_eq, :nf] = 0
    J_stance: np.ndarray  # (n_stance, 6, n) view of A[6:n_eq, nf:]: the stance feet's world Jacobians
    Jd_stance: np.ndarray  # (6 n_stance, n) their classical time derivatives
    T_stance: np.ndarray  # (n_stance, 4, 4) their world transforms
    R_stance: np.ndarray  # (n_stance, 3, 3) view of T_stance: their rotations
    p_stance: np.ndarray  # (n_stance, 3) view of T_stance: their positions
    corners: np.ndarray  # (n_stance, 4, 3) the contact points in the sole frames
    lo: np.ndarray  # (n_eq + 5 k,) view of lo_b[nx:]
    hi: np.ndarray
    sense: np.ndarray  # int32: 5 (equality) on the first n_eq rows; view of sense_b[nx:]
    lo_b: np.ndarray  # (nx + n_eq + 5 k,): simple bounds on x (DAQP's convention: first), then lo
    hi_b: np.ndarray
    sense_b: np.ndarray
    H_force: np.ndarray  # (nf, nf) constant part of the force Hessian: 2 w_com S^T S
    diag: np.ndarray  # (nx,) regularisation and posture diagonal of H
    A_task: np.ndarray  # (n_task, n) motion-task rows: 6 per swing foot, 3 torso, 3 base
    nb_task: np.ndarray  # (n_task,) their targets, negated: -b
    w2_task: np.ndarray  # (n_task,) twice their weights, 2 w (torso / base rewritten per call)
    Jc: np.ndarray  # (nf, n) contact-point linear Jacobians
    views: QPViews  # named views of the blocks above that ``compute`` writes


@dataclass
class QPViews:
    """Views into the buffers of a ``QPLayout``, made once (each costs ~0.3-1 us per call otherwise)."""

    H_phi: np.ndarray  # H[:nf, :nf]
    H_qdd: np.ndarray  # H[nf:, nf:]
    grad_phi: np.ndarray  # grad[:nf] as (k, 3)
    grad_qdd: np.ndarray  # grad[nf:]
    grad_joints: np.ndarray  # grad[nf + 6:]
    A_base_phi: np.ndarray  # A[0:6, :nf]
    A_base_qdd: np.ndarray  # A[0:6, nf:]
    A_stance_qdd: np.ndarray  # A[6:n_eq, nf:] (= J_stance as (6 n_stance, n))
    eq_base: np.ndarray  # (2, 6) view of (hi, lo)[:, 0:6]: both bounds of the floating-base rows (equalities)
    eq_stance: np.ndarray  # (2, 6 n_stance) view of (hi, lo)[:, 6:n_eq]: both bounds of the stance rows
    w2_col: np.ndarray  # w2_task[:, None]
    WA2: np.ndarray  # (n_task, n) buffer: the task rows weighted by 2 w
    R_stance_T: np.ndarray  # R_stance transposed per foot (n_stance, 3, 3)
    p_col: np.ndarray  # p_stance[:, None, :]
    J_lin: np.ndarray  # J_stance[:, None, 3:6]: the linear rows, broadcast over the 4 corners
    J_ang: np.ndarray  # J_stance[:, 0:3]: the angular rows
    Jc4: np.ndarray  # Jc as (n_stance, 4, 3, n)
    Jc_base_T: np.ndarray  # Jc[:, 0:6].T
    bounds_j: np.ndarray  # (2, n_j) view of (hi_b, lo_b)[:, nf + 6 : nf + n]: the joint accelerations' bounds



def build_layout(
    stance: tuple[bool, bool],
    gains: IDGains,
    n: int,
    mass: float,
    mu: float,
    corners: tuple[np.ndarray, np.ndarray],
    w_posture: np.ndarray,
    world_twist: bool,
) -> QPLayout:
    """The QP layout of a contact set.

    Args:
        stance: (left, right) foot is a contact.
        gains: the controller's gains (weights, least normal force).
        n: generalised coordinates (6 + n_j); mass: robot mass [kg]; mu: friction coefficient [-].
        corners: (left, right) contact points (4, 3) in the sole frames [m].
        w_posture: posture weights of the joints (n_j,).
        world_twist: the free joint's velocities are the base's world twist (``cosim.centroidal``):
            the base's angular Jacobian is then the constant [I 0].
    """
    g = gains
    ns = sum(stance)
    k = 4 * ns
    nf = 3 * k
    nx = nf + n
    n_eq = 6 + 6 * ns
    n_task = 6 * (2 - ns) + 6
    A = np.zeros((n_eq + 5 * k, nx))
    # simple bounds on x first (only the joint accelerations' are finite: set per call), then the rows
    # hi_b and lo_b as the two rows of one buffer: the joint accelerations' bounds of both are then one
    # (2, n_j) view (QPViews.bounds_j), written by 4 numpy calls per QP instead of 8
    bounds = np.empty((2, nx + n_eq + 5 * k))
    hi_b, lo_b = bounds[0], bounds[1]
    hi_b[:], lo_b[:] = INF, -INF
    lo, hi = lo_b[nx:], hi_b[nx:]
    lo[:], hi[:] = 0.0, 0.0
    for j in range(k):
        r, ix, iy, iz = n_eq + 5 * j, 3 * j, 3 * j + 1, 3 * j + 2
        # -mu phi_z <= phi_x, phi_y <= mu phi_z as one-sided rows; phi_z >= phi_min
        A[r, [ix, iz]] = (1.0, -mu)
        A[r + 1, [ix, iz]] = (1.0, mu)
        A[r + 2, [iy, iz]] = (1.0, -mu)
        A[r + 3, [iy, iz]] = (1.0, mu)
        A[r + 4, iz] = 1.0
        lo[r : r + 5] = (-INF, 0.0, -INF, 0.0, g.min_normal_force / mass)
        hi[r : r + 5] = (0.0, INF, 0.0, INF, INF)
    sense_b = np.zeros(nx + n_eq + 5 * k, dtype=np.int32)
    sense = sense_b[nx:]
    sense[:n_eq] = 5  # equality
    S = np.tile(np.eye(3), (1, k))  # the CoM task: sum phi = S phi
    w2_task = np.zeros(n_task)
    w2_task[: 6 * (2 - ns)] = 2.0 * g.w_swing
    H = np.zeros((nx, nx))
    A_task = np.zeros((n_task, n))  # rows: swing foot (6, if any), torso (3), base (3)
    if world_twist:  # the base's angular Jacobian is constant: [I 0] (see InverseDynamicsController.compute)
        A_task[n_task - 3 :, 0:3] = np.eye(3)
    J_stance = A[6:n_eq, nf:].reshape(ns, 6, n)
    assert ns == 0 or np.shares_memory(J_stance, A)  # a view: writes go to A
    grad = np.zeros(nx)
    T_stance, Jc = np.zeros((ns, 4, 4)), np.zeros((nf, n))
    R_stance, p_stance = T_stance[:, 0:3, 0:3], T_stance[:, 0:3, 3]
    views = QPViews(
        H_phi=H[:nf, :nf], H_qdd=H[nf:, nf:], grad_phi=grad[:nf].reshape(k, 3), grad_qdd=grad[nf:],
        grad_joints=grad[nf + 6 :], A_base_phi=A[0:6, :nf], A_base_qdd=A[0:6, nf:], A_stance_qdd=A[6:n_eq, nf:],
        eq_base=bounds[:, nx : nx + 6], eq_stance=bounds[:, nx + 6 : nx + n_eq],
        w2_col=w2_task[:, None], WA2=np.zeros((n_task, n)), R_stance_T=R_stance.transpose(0, 2, 1),
        p_col=p_stance[:, None, :], J_lin=J_stance[:, None, 3:6], J_ang=J_stance[:, 0:3],
        Jc4=Jc.reshape(ns, 4, 3, n), Jc_base_T=Jc[:, 0:6].T, bounds_j=bounds[:, nf + 6 : nx],
    )  # fmt: skip
    return QPLayout(
        stance=stance, k=k, nf=nf, n_eq=n_eq,
        H=H, H_diag=H.reshape(-1)[:: nx + 1], grad=grad, A=A,
        J_stance=J_stance, Jd_stance=np.zeros((6 * ns, n)),
        T_stance=T_stance, R_stance=R_stance, p_stance=p_stance,
        corners=np.array([c for c, s in zip(corners, stance) if s]).reshape(ns, 4, 3),
        lo=lo, hi=hi, sense=sense, lo_b=lo_b, hi_b=hi_b, sense_b=sense_b,
        H_force=2.0 * g.w_com * (S.T @ S),
        diag=2.0 * np.concatenate([np.full(nf, g.w_force), np.full(6, g.w_qdd), w_posture + g.w_qdd]),
        A_task=A_task, nb_task=np.zeros(n_task), w2_task=w2_task, Jc=Jc, views=views,
    )  # fmt: skip
