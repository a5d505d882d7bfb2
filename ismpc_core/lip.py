"""Linear Inverted Pendulum with ZMP-velocity input (paper Sect. III-A, eq. (1)).

State per axis ``(x_c, xdot_c, x_z)`` [m, m/s, m], input ``xdot_z`` [m/s],
piecewise constant over the sampling time ``delta`` [s]:

    xddot_c = eta^2 (x_c - x_z),   eta = sqrt(g / z_c) [1/s].

The discretisation is exact (matrix exponential in closed form), not Euler.
The DCM (capture point) is ``x_u = x_c + xdot_c / eta`` with
``xdot_u = eta (x_u - x_z)``.
"""

from __future__ import annotations

import numpy as np


def discrete_lip(eta: float, delta: float) -> tuple[np.ndarray, np.ndarray]:
    """Exact ``(A_d, B_d)`` of the LIP with ZMP-velocity input over ``delta`` seconds."""
    ch, sh = np.cosh(eta * delta), np.sinh(eta * delta)
    A = np.array(
        [
            [ch, sh / eta, 1.0 - ch],
            [eta * sh, ch, -eta * sh],
            [0.0, 0.0, 1.0],
        ]
    )
    B = np.array([delta - sh / eta, 1.0 - ch, delta])
    return A, B


def dcm(com_pos: np.ndarray, com_vel: np.ndarray, eta: float) -> np.ndarray:
    """Divergent component of motion ``x_u = x_c + xdot_c / eta`` [m]."""
    return np.asarray(com_pos, float) + np.asarray(com_vel, float) / eta


def lip_acceleration(com_pos: np.ndarray, zmp: np.ndarray, eta: float) -> np.ndarray:
    """CoM acceleration of the LIP, eta^2 (x_c - x_z) [m/s^2]."""
    return eta**2 * (np.asarray(com_pos, float) - np.asarray(zmp, float))
