"""Non-convex IS-MPC humanoid gait generation (robot-agnostic library).

Public API: :class:`ISMPCParams`, :class:`FootstepPlan`, :class:`ISMPC`,
:class:`Obstacle`, :class:`ConvexRegion`, :class:`MPCOutput`.
"""

from .controller import ISMPC, ControllerState, MPCOutput
from .decomposition import Obstacle
from .params import ISMPCParams
from .plan import FootstepPlan, Step
from .regions import KIND_CODES, ConvexRegion

__all__ = [
    "ISMPC",
    "ControllerState",
    "ConvexRegion",
    "FootstepPlan",
    "ISMPCParams",
    "KIND_CODES",
    "MPCOutput",
    "Obstacle",
    "Step",
]
