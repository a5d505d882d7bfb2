"""Centroidal angular momentum of a floating-base robot from its mass matrix (``cosim.id_wbc``, "Cost").

L = A_L qd [N m s] about the CoM, world frame.  The free-joint rows M_b qd of the mass matrix are the
generalised momentum of the base coordinates, J_rel^T (L_o^B, P^B), so in general

    (L_o, P) = blockdiag(R, R) J_rel^{-T} M_b qd,     L = L_o - (c - o) x P,

with J_rel the free joint's relative Jacobian, R the base rotation and o the base origin.  When the
free joint's velocities are the base's world twist [w; v] (dartpy 6.20: J_rel = blockdiag(R^T, R^T),
checked once per robot by ``root_velocities_are_world_twist``) M_b qd is (L_o, P) itself, without
the 6 x 6 solve.
"""

from __future__ import annotations

import dartpy as dart
import numpy as np

__all__ = ["angular_momentum_general", "angular_momentum_world_twist", "root_velocities_are_world_twist", "skew",
           "skew_stack"]


def root_velocities_are_world_twist(root, probes: int = 3, tol: float = 1.0e-12) -> bool:
    """True if the root joint's velocities are the base's world twist [w; v].

    That is J_rel(q) = blockdiag(R(q)^T, R(q)^T), with J_rel the joint's
    relative Jacobian (in the child body frame) and R(q) the base's world
    rotation, checked at a few fixed, non-trivial probe positions of the joint
    (``getRelativeJacobian(q)`` and ``convertToTransform(q)`` do not touch the
    skeleton's state).  Then the generalised momentum of the root coordinates,
    M_b qd, is the spatial momentum about the base origin in world coordinates
    (module docstring).  False for any other joint or convention.
    """
    if not isinstance(root, dart.dynamics.FreeJoint):
        return False
    T_parent = root.getTransformFromParentBodyNode().matrix()
    T_child_inv = np.linalg.inv(root.getTransformFromChildBodyNode().matrix())
    rng = np.random.default_rng(20240611)  # fixed probes: the check is deterministic
    for _ in range(probes):
        q = rng.uniform(-1.0, 1.0, 6)
        R = (T_parent @ dart.dynamics.FreeJoint.convertToTransform(q).matrix() @ T_child_inv)[:3, :3]
        expected = np.zeros((6, 6))
        expected[0:3, 0:3] = expected[3:6, 3:6] = R.T
        J = np.asarray(root.getRelativeJacobian(q))
        if J.shape != (6, 6) or not np.allclose(J, expected, rtol=0.0, atol=tol):
            return False
    return True


def skew(a: np.ndarray) -> np.ndarray:
    """Cross-product matrix [a]x with [a]x b = a x b."""
    return np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])


# skew(r).ravel() = r @ _SKEW_MAP (exact: one +-1 term per entry)
_SKEW_MAP = np.zeros((3, 9))
_SKEW_MAP[2, 1], _SKEW_MAP[1, 2] = -1.0, 1.0
_SKEW_MAP[2, 3], _SKEW_MAP[0, 5] = 1.0, -1.0
_SKEW_MAP[1, 6], _SKEW_MAP[0, 7] = -1.0, 1.0
_SKEW_MAP.flags.writeable = False


def skew_stack(r: np.ndarray) -> np.ndarray:
    """Cross-product matrices of the rows of r (k, 3) -> (k, 3, 3)."""
    return (r @ _SKEW_MAP).reshape(-1, 3, 3)



def angular_momentum_world_twist(M: np.ndarray, qd: np.ndarray, c: np.ndarray, T_base) -> np.ndarray:
    """L (3,) [N m s] for world-twist free-joint velocities: (L_o, P) = M_b qd, L = L_o - (c - o) x P.

    On Python floats (3-vectors: numpy calls cost more), in the order of the vector expression.
    """
    lx, ly, lz, px, py, pz = (M[0:6] @ qd).tolist()
    cx, cy, cz = c.tolist()
    ox, oy, oz = T_base.translation().tolist()
    rx, ry, rz = cx - ox, cy - oy, cz - oz
    return np.array([lx - (ry * pz - rz * py), ly - (rz * px - rx * pz), lz - (rx * py - ry * px)])


def angular_momentum_general(root, M: np.ndarray, qd: np.ndarray, c: np.ndarray, T_base) -> np.ndarray:
    """L (3,) [N m s] for any free-joint velocity convention: (L_o, P) = blockdiag(R, R) J_rel^{-T} M_b qd."""
    R = T_base.rotation()
    hb = np.linalg.solve(root.getRelativeJacobian().T, M[0:6] @ qd)
    return R @ hb[0:3] - skew(c - T_base.translation()) @ (R @ hb[3:6])
