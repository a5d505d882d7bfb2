"""The stance sole's integration drift in DART, and its cancellation (issue #17).

@system SoleDriftCorrection (called by ``cosim.plant.HRP4Plant`` around every DART step)
    inputs: the skeleton's state before the step (q, qd), which soles DART had in contact in the last one
    outputs: the floating base's height moved by -dz (the robot translated vertically as a whole)
    parameters: the sole frames and their boxes' bottom corners [m],
        the DART step dt [s]
    state: none

Why: DART integrates semi-implicitly in joint space, qd+ = qd + dt qdd, q+ = q + dt qd+, so a
body point p(q) moves by

    p(q + dt qd+) - p(q) = dt J qd+ + dt^2 / 2 (Jdot qd) + O(dt^3),

while the contact constraint only sets its velocity, J qd+ (a loaded sole: the normal velocity is
DART's error-reduction bias, ERP / dt * depth = 2 depth per second at dt = 5 ms, pushing it out
of the ground).  The second-order term is not corrected: a loaded stance sole drifts by
dt^2 / 2 (Jdot qd)_z per step (measured on the plain walk: up to +0.45 mm/s late in each single
support, matching the measured change of DART's penetration depth to within 5 %).  The error
reduction can only push a sole out, so an outward drift lifts it until DART loses the contact
for a DART step: the whole-body QP's torques, computed for a supported foot, then slam it
0.2-1.9 mm into the ground and the DCM error of that sample is 0.4-0.8 mm (the single supports of
the plain walk above 2 mm, issue #17).  Whether it happens in a single support depends on the
depth at touch-down, which is anywhere between 0 and the landing speed times dt.

The correction: after each DART step of a single support, the floating base is moved vertically
by the mean of -dt^2 / 2 (Jdot qd)_z over the loaded sole's corners that are in the ground (below
z = 0, DART's box-box contacts), which cancels their drift (the whole robot moves by a few
micrometres; joint angles and all velocities are unchanged).  The corners, not the sole's centre:
a sole rocking on an edge rotates, and only the corners on the ground are held by the contact
(measured on push_recovery, the centre's term gives the same results).  In double support the
two soles drift differently and one translation cannot cancel both: nothing is done there
(measured, with IDGains.w_com 1000: correcting by their mean or maximum leaves the plain walk as
it is and costs 0.87x one fallback sample).

The point term: for a point r (world, from the sole origin) of a body with angular velocity w,
(Jdot qd)_p = (Jdot qd)_lin + (Jdot qd)_ang x r + w x (w x r).
"""

from __future__ import annotations

from collections.abc import Sequence

import dartpy as dart
import numpy as np

__all__ = ["SoleDriftCorrection", "corner_drifts", "step_drift"]


def corner_drifts(skeleton, sole, corners: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """The corners' world heights z (4,) [m] and vertical integration drifts dz = dt^2 / 2
    (Jdot qd)_z (4,) [m] over one DART step of dt [s] at the skeleton's current velocities;
    ``corners`` (4, 3) [m] in the sole frame."""
    z, dz = _corner_drift_lists(skeleton, sole, corners, dt)
    return np.array(z), np.array(dz)


def _corner_drift_lists(skeleton, sole, corners: np.ndarray, dt: float, world=None) -> tuple[list[float], list[float]]:
    """``corner_drifts`` as lists of Python floats (what ``SoleDriftCorrection.drift`` reduces: numpy's
    comparisons, ``any``, boolean indexing and ``mean`` on 4 values cost ~8 us per DART step);
    ``world``: DART's world frame (looked up here if not given)."""
    if world is None:
        world = dart.dynamics.Frame.World()
    T = sole.getTransform()  # = getWorldTransform() (world is the default frame), cheaper in dartpy
    r = corners @ T.rotation().T  # corner offsets from the sole origin, world (a matrix product: stays numpy)
    a = (skeleton.getJacobianClassicDeriv(sole, world) @ skeleton.getVelocities()).tolist()
    wx, wy, wz = sole.getAngularVelocity().tolist()
    # z of a_lin + alpha x r + w x (w x r), with w x (w x r) = w (w . r) - r |w|^2, as one (3,) row
    # of coefficients on r (np.cross costs ~50 us per call here)
    k = np.array([wz * wx - a[1], wz * wy + a[0], wz * wz - (wx * wx + wy * wy + wz * wz)])
    # element-wise sums and products on floats: the same IEEE operations as numpy's on the arrays (the
    # height as a Python float too: numpy scalars make each sum and the comparisons after it slower)
    tz, h, az = T.translation().tolist()[2], 0.5 * dt * dt, a[5]
    return [tz + x for x in r[:, 2].tolist()], [h * (az + x) for x in (r @ k).tolist()]


def step_drift(z: list[float], drift: list[float]) -> float:
    """The step's drift [m] from the corners' heights ``z`` and drifts: the mean over the corners in
    the ground (z < 0), else the lowest corner's; bit for bit ``drift[z < 0].mean()`` if any, else
    ``drift[np.argmin(z)]`` on the arrays (without their ~8 us of numpy calls per DART step)."""
    down = [d for zi, d in zip(z, drift) if zi < 0.0]
    if down:
        # numpy's mean of the (up to 4) corners' values: the sum from 0.0 in order, then / count (its
        # pairwise summation is this plain loop below 8 values; tests/test_sole_drift.py checks the bits)
        total = 0.0
        for d in down:
            total += d
        return total / len(down)
    # np.argmin: the first minimum, a NaN counting as the minimum
    nan = [i for i, zi in enumerate(z) if zi != zi]
    return drift[nan[0] if nan else z.index(min(z))]


class SoleDriftCorrection:
    """Cancel the single-support stance sole's vertical integration drift (module docstring).

    Per DART step: ``drift`` before it, on the state the whole-body controller has just read (so
    DART's kinematics are up to date and the query costs ~5 us: after the step it would cost a
    kinematics update, ~0.15 ms), with the velocities before the step instead of after it (the
    stance chain's accelerations change them by ~1 % per step); ``shift`` after it.

    Args:
        skeleton: the robot (a FreeJoint root whose positions 3..5 are its world translation).
        soles: the (left, right) sole body nodes.
        corners: the (left, right) bottom corners of the sole boxes, (4, 3) each [m], sole frames.
        dt: the DART step [s].
    """

    def __init__(self, skeleton, soles: Sequence, corners: Sequence[np.ndarray], dt: float) -> None:
        if not isinstance(skeleton.getRootJoint(), dart.dynamics.FreeJoint):
            raise ValueError("SoleDriftCorrection: the skeleton's root joint must be a FreeJoint")
        if not dt > 0.0:
            raise ValueError(f"SoleDriftCorrection: dt must be > 0, got {dt!r}")
        self._skel = skeleton
        self._soles = tuple(soles)
        self._corners = tuple(np.asarray(c, dtype=float).reshape(4, 3) for c in corners)
        self._dt = float(dt)
        self._world = dart.dynamics.Frame.World()  # (three attribute lookups and a call per DART step)

    def drift(self, touching: tuple[bool, bool]) -> float:
        """dz [m] of the next DART step: if exactly one sole is ``touching`` (DART had it in contact
        in the last step), the mean drift of its corners in the ground (its lowest corner if none
        is below z = 0); 0 otherwise."""
        if touching[0] == touching[1]:
            return 0.0
        k = 0 if touching[0] else 1
        return step_drift(*_corner_drift_lists(self._skel, self._soles[k], self._corners[k], self._dt, self._world))

    def shift(self, dz: float) -> None:
        """Move the robot by -dz [m] vertically (the floating base; joints and velocities as they are)."""
        if dz:
            # FreeJoint: positions 3..5 are the root's world translation.  One DoF set to the same float
            # q_5 - dz as on the array: getPositions + setPositions of the whole vector cost ~20 us per
            # call in the loop, this ~14 (most of either is DART marking the bodies' kinematics dirty)
            skel = self._skel
            skel.setPosition(5, skel.getPosition(5) - dz)
