"""Figures of a co-simulation run, in the paper's style (matplotlib, Agg backend).

- ``top_view_T.png``: at instant T, the soles, the footsteps so far, the
  current decomposition of the first footstep's region (sub-regions coloured
  by priority, the selected one outlined), the obstacles and their inflated
  rectangles, the CoM path and the DCM; next to it the feasibility regions
  F^k(K_nu) of every sub-region with the DCM (Figs. 3-6);
- ``com_zmp.png``: CoM and ZMP x and y against time with the ZMP bounds of
  the moving constraint (Fig. 7 bottom);
- ``top_view.gif``: the top view animated over the whole run.
"""

from __future__ import annotations

from pathlib import Path
from typing import Sequence

import numpy as np

from ismpc_core import KIND_CODES
from ismpc_core.decomposition import inflate_rect

from .master import CosimRun
from .summary import mpc_view, variant_label, zmp_box_centres

COLOURS = {1: "tab:green", 0: "tab:orange"}  # by priority


def _mpl():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Polygon, Rectangle

    return plt, Polygon, Rectangle


def _label(run: CosimRun) -> str:
    return variant_label(run.mode, run.scenario.params)


def default_instants(run: CosimRun) -> list[float]:
    """Where the paper looks: 0.45 s and 0.99 s after each push (Fig. 5); 0.3 s and 0.85 s after a
    sub-region cut by an obstacle is first selected (Fig. 6); otherwise mid-run."""
    t = run.log.array("t")
    out: list[float] = []
    for p in run.scenario.pushes:
        out += [p.time + 0.45, p.time + 0.99]
    if run.obstacles:
        kinds = run.log.array("selected_region_kind")
        split = np.flatnonzero(np.isin(kinds, [KIND_CODES[k] for k in ("K1f", "K1b", "K1l", "K1r")]))
        if len(split):
            t0 = float(t[split[0]])
            out += [t0 + 0.3, t0 + 0.85]
    if not out and len(t):
        out = [float(t[len(t) // 2])]
    last = float(t[-1]) if len(t) else 0.0
    return sorted({round(min(x, last), 2) for x in out})


def _draw_scene(ax, run: CosimRun, k: int, Polygon, Rectangle, trail: bool = True) -> None:
    p, log = run.params, run.log
    L, W = p.foot_length, p.foot_width
    for f in run.footsteps:
        if f.t <= k * p.sampling_time + 1e-9:
            ax.add_patch(Rectangle((f.measured[0] - L / 2, f.measured[1] - W / 2), L, W, fill=False,
                                   color="tab:red" if f.foot == "left" else "tab:blue", lw=0.8, alpha=0.6))
    for foot, c in (("l", "tab:red"), ("r", "tab:blue")):
        x, y = log.columns[f"{foot}foot_x"][k], log.columns[f"{foot}foot_y"][k]
        ax.add_patch(Rectangle((x - L / 2, y - W / 2), L, W, color=c, alpha=0.35))
    for (cx, cy), (sx, sy, _) in run.obstacles:
        x0, x1, y0, y1 = inflate_rect(p, (cx - sx / 2, cx + sx / 2, cy - sy / 2, cy + sy / 2))
        ax.add_patch(Rectangle((x0, y0), x1 - x0, y1 - y0, fill=False, ls=":", color="k"))
        ax.add_patch(Rectangle((cx - sx / 2, cy - sy / 2), sx, sy, color="k"))
    it = mpc_view(run, k)
    sel = it.selection.index if it.selection is not None and it.selection.feasible else None
    for i, r in enumerate(it.regions):
        v = r.vertices + it.stance
        ax.add_patch(Polygon(v, closed=True, alpha=0.25, color=COLOURS.get(r.priority, "tab:gray")))
        ax.add_patch(Polygon(v, closed=True, fill=False, lw=2.0 if i == sel else 0.6, color="k" if i == sel else "gray"))
        c = v.mean(axis=0)
        ax.text(c[0], c[1], r.kind, fontsize=7, ha="center", va="center")
    if trail:
        ax.plot(log.array("com_x")[: k + 1], log.array("com_y")[: k + 1], "k-", lw=0.8, label="CoM")
    ax.plot(log.columns["dcm_x"][k], log.columns["dcm_y"][k], "g*", ms=10, label="DCM")
    ax.plot(log.columns["zmp_x"][k], log.columns["zmp_y"][k], "b.", ms=6, label="ZMP")
    ax.set_aspect("equal")
    return it


def top_view(run: CosimRun, t: float, path: Path) -> Path:
    plt, Polygon, Rectangle = _mpl()
    k = min(int(round(t / run.params.sampling_time)), len(run.log) - 1)
    fig, (ax, axf) = plt.subplots(1, 2, figsize=(12, 4.8), gridspec_kw={"width_ratios": [1.6, 1]})
    it = _draw_scene(ax, run, k, Polygon, Rectangle)
    cx = run.log.columns["com_x"][k]
    ax.set_xlim(cx - 0.6, cx + 0.8)
    ax.set_ylim(-0.5, 0.5)
    ax.set_title(f"{run.scenario.name} ({_label(run)}), t = {k * run.params.sampling_time:.2f} s")
    ax.legend(loc="lower right", fontsize=7)
    # feasibility regions F^k(K_nu) in the DCM plane
    for r, fk in zip(it.regions, it.region_feasibility):
        axf.add_patch(Polygon(fk.vertices, closed=True, alpha=0.2, color=COLOURS.get(r.priority, "tab:gray")))
        axf.add_patch(Polygon(fk.vertices, closed=True, fill=False, color="k", lw=0.6))
        b = fk.bounds
        axf.text(b[1], b[3], f"F({r.kind})", fontsize=7, ha="right", va="top")
    if not it.regions:
        fk = it.fk(None)
        axf.add_patch(Polygon(fk.vertices, closed=True, alpha=0.2, color="tab:gray"))
    axf.plot(*it.dcm, "g*", ms=12)
    allv = np.vstack([fk.vertices for fk in it.region_feasibility] + [it.dcm[None, :]]) if it.regions else it.dcm[None, :]
    lo, hi = allv.min(axis=0), allv.max(axis=0)
    pad = 0.2 * max(hi - lo) + 0.01
    axf.set_xlim(lo[0] - pad, hi[0] + pad)
    axf.set_ylim(lo[1] - pad, hi[1] + pad)
    axf.set_aspect("equal")
    axf.set_title("feasibility regions F^k and the DCM")
    axf.set_xlabel("x_u [m]")
    axf.set_ylabel("y_u [m]")
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path


def com_zmp(runs: Sequence[CosimRun], path: Path) -> Path:
    plt, _, _ = _mpl()
    fig, axes = plt.subplots(2, len(runs), figsize=(6.5 * len(runs), 6), squeeze=False, sharex=True)
    for col, run in enumerate(runs):
        t = run.log.array("t")
        centres = zmp_box_centres(run)
        for row, (a, d) in enumerate((("x", run.params.footprint_x), ("y", run.params.footprint_y))):
            ax = axes[row, col]
            ax.fill_between(t, centres[:, row] - d / 2, centres[:, row] + d / 2, color="tab:blue", alpha=0.15,
                            label="ZMP bounds")
            ax.plot(t, run.log.array(f"zmp_{a}"), "b-", lw=0.7, label="ZMP (measured)")
            ax.plot(t, run.log.array(f"zmp_ref_{a}"), "c--", lw=0.7, label="ZMP (reference)")
            ax.plot(t, run.log.array(f"com_{a}"), "k-", lw=1.2, label="CoM")
            for p in run.scenario.pushes:
                ax.axvspan(p.time, p.time + p.duration, color="tab:red", alpha=0.3)
            ax.set_ylabel(f"{a} [m]")
            if row == 0:
                ax.set_title(f"{run.scenario.name} ({_label(run)})" + (" - fell" if run.fell else ""))
            if row == 1:
                ax.set_xlabel("t [s]")
        axes[0, col].legend(loc="upper left", fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path


def animation(run: CosimRun, path: Path, frame_dt: float = 0.1) -> Path:
    plt, Polygon, Rectangle = _mpl()
    from matplotlib.animation import FuncAnimation, PillowWriter

    n = len(run.log)
    step = max(1, int(round(frame_dt / run.params.sampling_time)))
    frames = list(range(0, n, step))
    fig, ax = plt.subplots(figsize=(8, 4))

    def draw(k: int):
        ax.clear()
        _draw_scene(ax, run, k, Polygon, Rectangle)
        cx = run.log.columns["com_x"][k]
        ax.set_xlim(cx - 0.6, cx + 0.8)
        ax.set_ylim(-0.45, 0.45)
        ax.set_title(f"{run.scenario.name} ({_label(run)})  t = {k * run.params.sampling_time:.1f} s")
        return []

    anim = FuncAnimation(fig, draw, frames=frames, blit=False)
    anim.save(str(path), writer=PillowWriter(fps=int(round(1 / frame_dt))), dpi=60)
    plt.close(fig)
    return path


def all_plots(run: CosimRun, out_dir: Path, gif: bool = True) -> list[Path]:
    out = [top_view(run, t, out_dir / f"top_view_{t:.2f}.png") for t in default_instants(run)]
    out.append(com_zmp([run], out_dir / "com_zmp.png"))
    if gif:
        out.append(animation(run, out_dir / "top_view.gif"))
    return out
