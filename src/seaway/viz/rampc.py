"""Figures of the contingency RAMPC (chapter 6, figure 6.2) and of its tube check.

Drawn from a RAMPC run's per-step extras and logs:

- ``rampc_tubes.png`` (figure 6.2): at three instants (2 s before the fault, at its
  isolation and 8 s later, or spread over the run), a window around the ASV with the
  other ships in it, the primary plan and the three contingency plans, each with its
  tube as circles of radius eps_o delta_k around every other planned position;
- ``rampc_tube_check.png``: per plan, the one-step tube ratio ||e||_P / delta_1 of
  :func:`seaway.planning.rampc.validation.tube_checks` (above 1 is a violated
  guarantee), the tube sizes delta_N, and the primary plan's parameter box
  theta_bar +- eta against the true theta.

:func:`plot_rampc` writes both and does nothing for other controllers, so the CLI can
call it unconditionally.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.collections import PatchCollection
from matplotlib.figure import Figure
from matplotlib.patches import Circle

from seaway.vessel.model import THRUSTER_NAMES

if TYPE_CHECKING:
    from seaway.sim.loop import RunResult

DPI = 120
PLAN_COLORS = {"primary": "tab:blue", "left": "tab:red", "right": "tab:green",
               "bow": "tab:purple"}


def _instants(result: RunResult) -> list[int]:
    """Three row indices: 2 s before the fault, at its isolation and 8 s later (or spread
    evenly without a fault)."""
    n = len(result.t)
    rows = [k for k, e in enumerate(result.extras) if "tube_radius" in e]
    if not rows:
        return []
    if result.faults:
        tf = min(f.time_s for f in result.faults)
        k_f = int(np.searchsorted(result.t, tf))
        iso = [k for k in range(k_f, n) if result.isolated_as[k]]
        per_s = 1.0 / result.config.dt_s
        k_i = iso[0] if iso else min(n - 1, k_f + int(2 * per_s))
        picks = [max(0, k_f - int(2 * per_s)), k_i, min(n - 1, k_i + int(8 * per_s))]
    else:
        picks = [int(n * q) for q in (0.2, 0.45, 0.7)]
    return [min(rows, key=lambda r: abs(r - k)) for k in picks]


def _tube(ax: Any, xy: np.ndarray, radius: np.ndarray, color: str, label: str) -> None:
    """A plan (plot coordinates: east, north) and its tube circles at every other stage."""
    ax.plot(xy[:, 0], xy[:, 1], color=color, lw=1.2, label=label)
    circles = [Circle((a, b), r) for (a, b), r in zip(xy[::2], radius[::2], strict=True)]
    ax.add_collection(PatchCollection(circles, facecolor=color, edgecolor=color,
                                      alpha=0.12, lw=0.5))


def plot_tubes(result: RunResult, out: Path) -> Path | None:
    """Figure 6.2: the plans and their tubes at three instants (module docstring)."""
    ks = _instants(result)
    if not ks:
        return None
    fig = Figure(figsize=(5.0 * len(ks), 5.2))
    for j, k in enumerate(ks):
        ax = fig.add_subplot(1, len(ks), j + 1)
        e = result.extras[k]
        # NED: x north (up), y east (right)
        swapped = np.asarray(e["plan_xy"])[:, ::-1]
        _tube(ax, swapped, np.asarray(e["tube_radius"]), PLAN_COLORS["primary"], "primary")
        for name in THRUSTER_NAMES:
            xy = np.asarray(e["contingency_xy"][name])[:, ::-1]
            _tube(ax, xy, np.asarray(e["contingency_tube_radius"][name]), PLAN_COLORS[name],
                  f"contingency: {name} lost")
        ax.plot(result.x[: k + 1, 1], result.x[: k + 1, 0], color="k", lw=1.0, label="ASV")
        for name, rec in result.ships.items():
            ax.plot(rec[: k + 1, 1], rec[: k + 1, 0], color="0.5", lw=1.0)
            ax.plot(rec[k, 1], rec[k, 0], "s", color="0.3", ms=5)
            ax.annotate(name, (rec[k, 1], rec[k, 0]), fontsize=8)
        ax.plot(result.x[k, 1], result.x[k, 0], "o", color="k", ms=4)
        # the window: every plan and its tube, plus 2 m (the ships only where they fall in)
        pts = [np.asarray(e["plan_xy"])] + [np.asarray(v) for v in
                                             e["contingency_xy"].values()]
        allp = np.vstack(pts)
        rmax = float(max(np.max(e["tube_radius"]),
                         *[np.max(v) for v in e["contingency_tube_radius"].values()]))
        lo, hi = allp.min(axis=0) - rmax - 2.0, allp.max(axis=0) + rmax + 2.0
        c, half = 0.5 * (lo + hi), 0.5 * float(np.max(hi - lo))
        ax.set_xlim(c[1] - half, c[1] + half)
        ax.set_ylim(c[0] - half, c[0] + half)
        ax.set_aspect("equal")
        theta = result.theta[k]
        ax.set_title(f"t = {result.t[k]:.2f} s, true \u03b8 = ({theta[0]:.2f}, "
                     f"{theta[1]:.2f}, {theta[2]:.2f})", fontsize=9)
        ax.set_xlabel("y (east) [m]")
        ax.set_ylabel("x (north) [m]")
        ax.grid(True, alpha=0.3)
        if j == 0:
            ax.legend(fontsize=7, loc="best")
    fig.tight_layout()
    path = out / "rampc_tubes.png"
    FigureCanvasAgg(fig).print_png(str(path))
    return path


def plot_tube_check(result: RunResult, designs: Any, out: Path) -> Path | None:
    """The one-step tube ratios, the tube sizes and the primary plan's box over time."""
    from seaway.planning.rampc.validation import tube_checks

    logs = result.logs
    if "delta_N" not in logs:
        return None
    checks = tube_checks(result, designs)
    t = result.t
    fig = Figure(figsize=(9.0, 9.0))
    ax1, ax2, ax3 = (fig.add_subplot(3, 1, i + 1) for i in range(3))
    for plan, c in checks.items():
        ax1.plot(t, c.ratio, ".", ms=2.5, color=PLAN_COLORS[plan],
                 label=f"{plan}: {c.steps} steps, {len(c.violations)} above 1, "
                       f"max {c.max_ratio:.2f}")
    ax1.axhline(1.0, color="k", lw=0.8)
    ax1.set_ylabel("||x - x\u0304\u2081||_P / \u03b4\u2081")
    ax1.legend(fontsize=7)
    ax2.plot(t, logs["delta_N"], color=PLAN_COLORS["primary"], label="primary")
    for name in THRUSTER_NAMES:
        key = f"delta_N_{name}"
        if key in logs:
            ax2.plot(t, logs[key], color=PLAN_COLORS[name], label=f"{name} lost")
    ax2.set_ylabel("\u03b4_N (P units)")
    ax2.legend(fontsize=7)
    for i, name in enumerate(THRUSTER_NAMES):
        tb, eta = logs.get(f"theta_bar_{i}"), logs.get(f"eta_{i}")
        col = PLAN_COLORS[name]
        if tb is not None and eta is not None:
            ax3.fill_between(t, tb - eta, tb + eta, color=col, alpha=0.2)
        ax3.plot(t, result.theta[:, i], color=col, lw=1.2, label=f"\u03b8_{name[0]} true")
    ax3.set_ylabel("\u03b8 and the primary plan's box")
    ax3.set_xlabel("t [s]")
    ax3.legend(fontsize=7)
    for ax in (ax1, ax2, ax3):
        ax.grid(True, alpha=0.3)
        for f in result.faults:
            ax.axvline(f.time_s, color="r", ls="--", lw=0.8)
    fig.tight_layout()
    path = out / "rampc_tube_check.png"
    FigureCanvasAgg(fig).print_png(str(path))
    return path


def plot_rampc(controller: Any, result: RunResult, out: Path) -> list[Path]:
    """Both figures for a RAMPC run; [] for any other controller."""
    from seaway.planning.rampc.planner import RAMPCPlanner

    if not isinstance(controller, RAMPCPlanner) or not controller.built:
        return []
    paths = [plot_tubes(result, out), plot_tube_check(result, controller.designs, out)]
    return [p for p in paths if p is not None]


__all__ = ["plot_rampc", "plot_tubes", "plot_tube_check"]
