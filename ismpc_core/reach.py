"""The swing foot's reach in the gait generator (:class:`ismpc_core.controller.ISMPC`): the
first-footstep sub-regions cut to what the swing foot can still reach before touch-down.

A mixin, as :class:`ismpc_core.timing_search.StepTimingSearch`: it reads the controller's plan,
parameters and state. The boxes are :mod:`ismpc_core.swing`'s (:func:`~ismpc_core.swing.reach_box`,
:func:`~ismpc_core.swing.crossing_reach_box`, :func:`~ismpc_core.swing.accel_reach_box`); what
they share across one sample's sub-regions (the swing foot's position and velocity, the clock)
is computed once per sample, in a ``memo`` dict, and the positions enter them as Python floats
(the same IEEE arithmetic as on the arrays' elements, without a numpy scalar per operation).
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from .regions import ConvexRegion
from .swing import SPEED_CAP_FACTOR, accel_reach_box, crossing_reach_box, crossing_route, intersect_boxes, reach_box
from .timing_search import adapted_route

if TYPE_CHECKING:  # the attributes this mixin reads, for type checkers
    from .iteration import ControllerState
    from .params import ISMPCParams
    from .plan import FootstepPlan


class SwingReach:
    """Mixin of :class:`~ismpc_core.controller.ISMPC`: the swing clock and the reach cut."""

    params: "ISMPCParams"
    plan: "FootstepPlan"
    state: "ControllerState"

    def _swing_clock(self, n: int, t_plan: float) -> tuple[float, float]:
        """``(elapsed, duration)`` of step ``n``'s swing at plan time ``t_plan`` [s]: the plan's
        single support, or the re-timed one after a step-timing adaptation."""
        s, sc = self.plan.steps[n], self.state.swing_clock
        if sc is not None and sc[0] == n:
            return t_plan - s.t_ss_start + sc[2], sc[1]
        return t_plan - s.t_ss_start, s.T_ss

    def _reach(
        self, n: int, stance: np.ndarray, clock: tuple[float, float], region: ConvexRegion | None = None,
        shortened: bool = True, memo: dict | None = None,
    ) -> tuple[float, float, float, float]:
        """The swing-reach box (:func:`ismpc_core.swing.reach_box`) for the swing clock ``clock``;
        with ``region``, of a ``shortened`` step (the running one, or one the timing search
        considers): through the stance sole's corner if the tangent route must pass it to get
        there (:func:`ismpc_core.swing.crossing_reach_box`, through the corners of
        :func:`ismpc_core.swing.crossing_route`). With ``swing_max_accel``, cut to what the limited
        swing reaches (:func:`ismpc_core.swing.accel_reach_box`; with ``region``, past the corner
        its route passes). ``memo``: shared by one sample's sub-regions (what does not depend on them)."""
        pr, s = self.params, self.plan.steps[n]
        memo = {} if memo is None else memo
        floats = memo.get("floats")
        if floats is None:  # the swing foot and the stance as Python floats, once per sample (the
            # same arithmetic on them as on the arrays' elements, without a numpy scalar per operation)
            foot = self.state.feet_pos[s.swing_foot]
            floats = memo["floats"] = ((float(foot[0]), float(foot[1])), (float(stance[0]), float(stance[1])))
        foot, sf = floats
        box = None
        corners: tuple[tuple[float, float], ...] = ()
        if region is not None:
            x0, x1, y0, y1 = region.bounds
            centre = (sf[0] + 0.5 * (x0 + x1), sf[1] + 0.5 * (y0 + y1))
            side = 1.0 if s.swing_foot == "left" else -1.0
            route = adapted_route(pr.crossing_swing) if shortened else pr.crossing_swing
            if route != "direct":
                corners = crossing_route(foot, centre, sf, side, pr.foot_length, pr.foot_width)
            if corners and shortened and route == "tangent":  # the route must pass the stance sole's corners
                box = crossing_reach_box(foot, sf, corners[-1], clock[0], clock[1], pr.swing_max_speed,
                                         pr.min_region_size, corners[:-1])
        # without a corner the boxes do not depend on the sub-region: once per sample (``memo``)
        plain = box is None
        if plain:
            box = memo.get("plain")
            if box is None:
                box = memo["plain"] = reach_box(foot, sf, clock[0], clock[1], pr.swing_max_speed, pr.min_region_size)
        if pr.swing_max_accel > 0.0:  # what the bounded swing reaches from its position and velocity
            corner = corners[0] if len(corners) == 1 else None
            if corner is None and plain and "cut" in memo:
                return memo["cut"]
            acc_box = None if corner is not None else memo.get("accel")
            if acc_box is None:  # (``memo`` also keeps the box before the corner)
                acc_box = accel_reach_box(foot, self.state.feet_vel[s.swing_foot], sf, clock[0], clock[1],
                                          pr.swing_max_accel, SPEED_CAP_FACTOR * pr.swing_max_speed / math.sqrt(2.0),
                                          pr.min_region_size, corner, pr.foot_length, pr.foot_width,
                                          None if region is None else region.bounds, memo)
            if corner is None:
                memo["accel"] = acc_box
            box = intersect_boxes(box, acc_box, pr.min_region_size)
            if corner is None and plain:
                memo["cut"] = box
        return box

    def _reachable(self, regions: list[ConvexRegion], n: int, t_k: float, stance: np.ndarray) -> list[ConvexRegion]:
        """Sub-regions cut to what the swing foot can still reach before touch-down (see
        :func:`ismpc_core.swing.reach_box`); if none is reachable, the sub-regions as they are (the
        swing then saturates at its speed limit and lands where it gets to). A shortened step's
        crossing regions are reached along its route (:meth:`_reach`)."""
        pr = self.params
        clock = self._swing_clock(n, t_k)
        adapted = self.state.adapted_step == n
        if adapted or pr.swing_max_accel > 0.0:  # per region: routes through corners
            memo: dict = {}  # what the sub-regions share (the same swing state and clock)
            boxes = [self._reach(n, stance, clock, r, adapted, memo) for r in regions]
        else:
            boxes = [self._reach(n, stance, clock)] * len(regions)
        if all(x0 <= b[0] and b[1] <= x1 and y0 <= b[2] and b[3] <= y1
               for (x0, x1, y0, y1), b in zip(boxes, (r.bounds for r in regions))):
            return regions  # everything is still reachable
        out = [c for c in (r.clipped(*box, min_size=pr.min_region_size) for r, box in zip(regions, boxes))
               if c is not None]
        return out or regions
