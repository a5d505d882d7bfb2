"""The LIP prediction model (paper Sect. III-A, eq. (1)).

Claim: ``discrete_lip`` is the *exact* discretisation of

    xddot_c = eta^2 (x_c - x_z),   xdot_z = const over one sampling interval delta,

i.e. one step of ``(A_d, B_d)`` equals the continuous LIP integrated over ``delta``; and the DCM
``x_u = x_c + xdot_c / eta`` then evolves as ``xdot_u = eta (x_u - x_z)``. Both are checked
against computations that do not use the library's closed form: an adaptive Runge-Kutta
integration of the ODE, the matrix exponential of the continuous system, and the DCM's own
closed-form solution. An explicit Euler discretisation (used by some public code) is only
first-order accurate and fails these checks by many orders of magnitude.
"""

from __future__ import annotations

import numpy as np
from hypothesis import given
from hypothesis import strategies as st
from scipy.integrate import solve_ivp
from scipy.linalg import expm

from ismpc_core.lip import dcm, discrete_lip, lip_acceleration

TOL = 1e-9  # m, m/s: the accuracy requirement

# eta = sqrt(g / z_c) for CoM heights of about 0.3..2 m; delta from 1 ms to 0.1 s (the project uses 0.01 s)
eta_st = st.floats(2.0, 6.0)
delta_st = st.sampled_from([0.001, 0.005, 0.01, 0.02, 0.05, 0.1])
state_st = st.tuples(st.floats(-0.5, 0.5), st.floats(-1.0, 1.0), st.floats(-0.5, 0.5))
input_st = st.floats(-1.0, 1.0)


def _continuous(eta: float) -> tuple[np.ndarray, np.ndarray]:
    """The continuous LIP with ZMP-velocity input, d/dt (x_c, xdot_c, x_z) = Ac x + Bc xdot_z."""
    Ac = np.array([[0.0, 1.0, 0.0], [eta**2, 0.0, -(eta**2)], [0.0, 0.0, 0.0]])
    Bc = np.array([0.0, 0.0, 1.0])
    return Ac, Bc


def _integrate(eta: float, delta: float, x0: np.ndarray, zd: float) -> np.ndarray:
    """The LIP ODE integrated numerically over ``delta`` (DOP853, tolerances far below TOL)."""
    Ac, Bc = _continuous(eta)
    sol = solve_ivp(lambda t, x: Ac @ x + Bc * zd, (0.0, delta), x0, method="DOP853", rtol=1e-13, atol=1e-14)
    assert sol.success
    return sol.y[:, -1]


@given(eta=eta_st, delta=delta_st, x0=state_st, zd=input_st)
def test_one_step_equals_the_numerically_integrated_lip(eta, delta, x0, zd):
    """Sect. III-A: the prediction model's step is the LIP's flow over delta with constant xdot_z."""
    A, B = discrete_lip(eta, delta)
    x0 = np.asarray(x0, float)
    expected = _integrate(eta, delta, x0, zd)
    assert np.max(np.abs(A @ x0 + B * zd - expected)) < TOL


@given(eta=eta_st, delta=delta_st)
def test_matrices_equal_the_matrix_exponential_of_the_continuous_lip(eta, delta):
    """Exact zero-order-hold discretisation: [A_d B_d; 0 1] = expm([Ac Bc; 0 0] delta) (Van Loan)."""
    Ac, Bc = _continuous(eta)
    M = np.zeros((4, 4))
    M[:3, :3], M[:3, 3] = Ac, Bc
    E = expm(M * delta)
    A, B = discrete_lip(eta, delta)
    assert np.max(np.abs(A - E[:3, :3])) < TOL
    assert np.max(np.abs(B - E[:3, 3])) < TOL


@given(eta=eta_st, delta=delta_st, x0=state_st, zd=input_st, n=st.integers(1, 50))
def test_the_dcm_evolves_exactly_as_xdot_u_equals_eta_times_u_minus_zmp(eta, delta, x0, zd, n):
    """Sect. III-A: with x_z(t) = z0 + zd t, xdot_u = eta (x_u - x_z) has the solution
    x_u(t) = x_z(t) + e^{eta t} (x_u(0) - z0) - zd (e^{eta t} - 1) / eta; n steps of (A_d, B_d)
    reproduce it at t = n delta (a relative tolerance: the DCM diverges as e^{eta t})."""
    A, B = discrete_lip(eta, delta)
    x = np.asarray(x0, float)
    u0 = float(dcm(x[0], x[1], eta))
    for _ in range(n):
        x = A @ x + B * zd
    t = n * delta
    e = np.exp(eta * t)
    z_t = x0[2] + zd * t
    expected_u = z_t + e * (u0 - x0[2]) - zd * (e - 1.0) / eta
    assert abs(float(dcm(x[0], x[1], eta)) - expected_u) < TOL * max(1.0, e)
    assert abs(x[2] - z_t) < TOL  # the ZMP integrates its velocity exactly


@given(eta=eta_st, x=st.floats(-0.5, 0.5), v=st.floats(-1.0, 1.0), z=st.floats(-0.5, 0.5))
def test_dcm_and_acceleration_follow_their_definitions(eta, x, v, z):
    """x_u = x_c + xdot_c / eta and xddot_c = eta^2 (x_c - x_z) (Sect. III-A), per axis."""
    assert float(dcm(np.array([x]), np.array([v]), eta)[0]) == x + v / eta
    assert float(lip_acceleration(np.array([x]), np.array([z]), eta)[0]) == eta**2 * (x - z)
