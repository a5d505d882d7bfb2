"""``envelope.png``: the robustness envelope of a sweep as a polar plot.

Radius: the largest recovered impulse [N s] in each push direction (0 deg = +x, forward; 90 deg =
+y, left), one closed curve per variant. The scenario's own push is drawn as an arrow (its
direction and impulse). An inset shows the feet at the push instant, from the footstep plan, in
the same orientation: the support foot filled, the swing foot's lift-off position outlined, so
that "towards the support foot" can be read off the polar plot.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from .lip_run import HRP4_LEFT_FOOT, HRP4_RIGHT_FOOT
from .scenario import Scenario

COLOURS = {"standard": "tab:blue", "standard+timing": "tab:cyan", "nonconvex": "tab:red",
           "nonconvex+timing": "tab:orange"}  # fmt: skip


def feet_at(scenario: Scenario, t: float) -> tuple[str, tuple[float, float], tuple[float, float]]:
    """(support foot's name, its position, the other foot's last position) [m] at ``t`` [s], from
    the scenario's footstep plan with the HRP-4's initial feet (the candidates, as planned)."""
    params = scenario.ismpc_params()
    plan = scenario.plan(params, HRP4_LEFT_FOOT, HRP4_RIGHT_FOOT)
    pos = {"left": tuple(HRP4_LEFT_FOOT), "right": tuple(HRP4_RIGHT_FOOT)}
    for s in plan.steps:
        if t < s.t_end - 1e-9:
            if t >= s.t_ss_start - 1e-9:  # single support: the swing foot is in the air
                stance = s.stance_foot
                return stance, pos[stance], pos[s.swing_foot]
            break
        pos[s.swing_foot] = tuple(s.target)
    # double support (or after the plan): the foot that landed last is the one ahead
    return "both", pos["left"], pos["right"]


def envelope_plot(summary: dict[str, Any], scenario: Scenario, path: str | Path) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Rectangle

    path = Path(path)
    fig = plt.figure(figsize=(7.5, 6.5))
    ax = fig.add_subplot(projection="polar")
    rmax = 0.0
    for v in summary["variants"]:
        rows = sorted((r for r in summary["results"] if r["variant"] == v), key=lambda r: r["direction_deg"])
        th = np.radians([r["direction_deg"] for r in rows])
        rr = np.array([r["max_impulse_Ns"] for r in rows])
        rmax = max(rmax, float(np.max(rr, initial=0.0)))
        ax.plot(np.append(th, th[:1]), np.append(rr, rr[:1]), "-o", ms=3, color=COLOURS.get(v), label=v)
    push = summary["push"]
    a = math.radians(push["scenario_direction_deg"])
    imp = push["scenario_impulse_Ns"]
    rmax = max(rmax, imp) * 1.1 or 1.0
    ax.annotate("", xy=(a, imp), xytext=(0.0, 0.0),
                arrowprops={"arrowstyle": "->", "color": "k", "lw": 1.5})
    ax.text(a, imp * 1.03, f"scenario push\n{imp:.1f} N s", fontsize=8, ha="center")
    ax.set_ylim(0.0, rmax)
    ax.set_theta_zero_location("E")
    ax.set_title(f"{summary['scenario']} ({summary['plant']}): largest recovered impulse [N s]\n"
                 f"push at t = {push['time']:g} s for {push['duration']:g} s on the {push['body']}", fontsize=10)
    ax.legend(loc="lower left", bbox_to_anchor=(-0.12, -0.12), fontsize=8)

    stance, sp, op = feet_at(scenario, push["time"])
    inset = fig.add_axes([0.76, 0.72, 0.2, 0.2])
    p = scenario.ismpc_params()
    L, W = p.foot_length, p.foot_width
    for xy, filled, label in ((sp, True, f"support ({stance})" if stance != "both" else "left"),
                              (op, False, "swing lift-off" if stance != "both" else "right")):
        inset.add_patch(Rectangle((xy[0] - L / 2, xy[1] - W / 2), L, W, fill=filled, alpha=0.6 if filled else 1.0,
                                  ec="k", fc="0.5"))
        inset.text(xy[0], xy[1] + W * 0.8, label, fontsize=6, ha="center")
    cx, cy = 0.5 * (sp[0] + op[0]), 0.5 * (sp[1] + op[1])
    d = 0.12
    inset.annotate("", xy=(cx + d * math.cos(a), cy + d * math.sin(a)), xytext=(cx, cy),
                   arrowprops={"arrowstyle": "->", "color": "k"})
    inset.set_xlim(cx - 0.25, cx + 0.25)
    inset.set_ylim(cy - 0.25, cy + 0.25)
    inset.set_aspect("equal")
    inset.set_xticks([])
    inset.set_yticks([])
    inset.set_title("feet at the push, top view", fontsize=7)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
