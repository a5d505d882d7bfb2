"""Gains and weights of the inverse-dynamics whole-body QP (``cosim.id_wbc``), with the measurements
that chose them (issue #17)."""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

__all__ = ["IDGains"]


@dataclass(frozen=True)
class IDGains:
    """Gains and weights of the inverse-dynamics QP (SI units).

    ``kp_*`` [1/s^2] and ``kd_*`` [1/s] are PD gains on task errors (m or rad)
    giving a desired acceleration; ``w_*`` [-] weight the squared acceleration
    residuals (the angular-momentum one divided by the mass, see the module
    docstring).  The CoM weight is by far the largest: the generator's CoM
    acceleration (LIP behaviour) comes first, the other tasks give way.
    ``w_com`` 5000 (1000 before issue #17's last round): measured on
    push_recovery, nonconvex, with ``PlantConfig.sole_drift_correction``
    (tools/fidelity_probe.py), 1000 / 2000 / 3000 / 5000 / 10000 give at 0.89x
    a fall (6.36 s, 215 fallback samples) / 11 / 0 / 0 / 0 fallback samples and
    at 0.9x a fall / 21 / 12 / 2 / 1, the largest per-single-support DCM-error
    sum at 0.89x 54 / 15 / 10 / 7.4 / 5.9 mm: the upper body, the swing foot and
    the angular momentum give way to the LIP's CoM acceleration sooner; 5000:
    0.9x's fallback samples down from 12 to 2, 10000 adds little.  Without the
    drift correction 5000 completes 0.87x, 0.89x and 0.9x with every QP optimal
    (21 / 33 / 27 mm) but the plain walk keeps its contact-loss events (2.5 mm).

    Attributes (besides the PD gains and weights):
        k_momentum: centroidal angular momentum damping, Ldot* = -k L [1/s].
        k_stance: velocity damping of a stance foot, J qdd + Jdot qd = -k v [1/s].
        w_posture_legs: posture weight of the leg joints (sole .. root); the legs
            are set by the feet, CoM and base tasks, and a leg posture pull
            resists the CoM motion (measured: the CoM velocity then lags its
            reference by ~4 %, enough to make the nominal walk infeasible).
        orientation_soft_deg: e_0 [deg]: the torso and base weights are
            w (1 + (e / e_0)^2) for an orientation error e (0 = constant).
            Default 20 (10 before issue #17): the upper body gives way more
            before its weight grows, the hip strategy the stance sole's CoP
            range needs after a push (measured: with 10 the non-convex scheme
            needs the fallback QPs at 0.87x of the paper's push, with 20 every
            QP stays optimal; a torso weight of 0.005 instead does as well at
            0.87x but falls at the full push with the timing adaptation).
        min_normal_force: least normal force per sole corner in contact [N].
        cop_margin: (0, 1]: the sole corners the QP puts forces on, shrunk towards
            the sole centre (the planned CoP stays that far from the edges,
            where a small model error tips the foot).  Default 1: the whole
            sole, the range the gait generator's sole fallback assumes (issue
            #17: with 0.85 the CoP pinned at the shrunk toe while the MPC
            planned within the full sole; measured, the full sole recovers
            pushes up to 0.87x of the paper's, 0.85 falls from 0.85x).
        qp_every: DART steps one QP solution (the joint torques) is held.
        joint_limit_horizon: h [s] of the joint position limits: each joint's
            acceleration is bounded so that q + h qd + h^2/2 qdd stays within the
            skeleton's position limits (0 = limits not enforced).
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
    w_com: float = 5000.0
    w_momentum: float = 0.1
    w_swing: float = 1.0
    w_torso: float = 0.02
    w_base: float = 0.02
    w_posture: float = 0.01
    w_posture_legs: float = 1.0e-5
    w_qdd: float = 1.0e-6
    w_force: float = 1.0e-4
    min_normal_force: float = 0.0
    orientation_soft_deg: float = 20.0
    cop_margin: float = 1.0
    qp_every: int = 1
    joint_limit_horizon: float = 0.1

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
