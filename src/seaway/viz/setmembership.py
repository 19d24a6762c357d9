"""Figures of the set-membership diagnoser (chapter 5, figures 5.8-5.12).

Drawn from a :class:`~seaway.diagnosis.setmembership.diagnoser.SetMembershipDiagnoser`'s
per-step records (and the run result, for the true theta and the fault times):

- ``sm_bounds.png`` (figures 5.9, 5.12): per parameter, the FPS projection of each
  configuration as a shaded band, the regularized and unregularized estimates, the
  true value, the fault (red dashed) and each configuration's detections;
- ``sm_fps.png`` (figures 5.8, 5.11): FPS snapshots at six equidistant times (or
  around the fault), in 3-D and in the three 2-D projections.

:func:`plot_diagnosis` writes both and ``setmembership.csv`` (the records), and does
nothing for other diagnosers, so the CLI can call it unconditionally.
"""

from __future__ import annotations

import csv
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from seaway.vessel.model import THRUSTER_NAMES

if TYPE_CHECKING:
    from seaway.sim.loop import RunResult

DPI = 120
COLORS = ("tab:cyan", "tab:pink", "tab:orange", "tab:green", "tab:purple")
SYMBOLS = ("\u03b8_l", "\u03b8_r", "\u03b8_b")


def _engines(diagnoser: Any) -> list[Any]:
    return list(getattr(diagnoser, "engines", []))


def _label(name: str) -> str:
    return {"main": "proposed", "baseline": "noise ignored (prior art)"}.get(name, name)


def bounds_figure(diagnoser: Any, result: RunResult | None = None) -> Figure:
    """Per-parameter FPS bounds over time with both estimates (figures 5.9, 5.12)."""
    fig = Figure(figsize=(9.0, 7.5), layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(3, 1, sharex=True)
    for j, eng in enumerate(_engines(diagnoser)):
        recs = eng.fdi.records
        if not recs:
            continue
        t = np.array([r.t for r in recs])
        lo = np.array([r.lower for r in recs])
        hi = np.array([r.upper for r in recs])
        est = np.array([r.estimate for r in recs])
        unreg = np.array([r.estimate_unreg for r in recs])
        c = COLORS[j % len(COLORS)]
        for i, ax in enumerate(axes):
            ax.fill_between(t, lo[:, i], hi[:, i], color=c, alpha=0.22, lw=0,
                            label=f"FPS, {_label(eng.name)}")
            ax.plot(t, est[:, i], color=c, lw=1.4, label=f"estimate, {_label(eng.name)}")
            if j == 0:
                ax.plot(t, unreg[:, i], color="tab:pink" if c != "tab:pink" else "tab:red",
                        lw=0.9, alpha=0.9, label="unregularized estimate (\u039b = 0)")
            for k, td in enumerate(eng.fdi.episode.detections[:20]):
                ax.axvline(td, color=c, ls="--", lw=1.0,
                           label=f"detection, {_label(eng.name)}" if k == 0 else None)
    if result is not None:
        for i, ax in enumerate(axes):
            ax.plot(result.t, result.theta[:, i], color="k", ls=":", lw=1.2, label="true")
            for k, f in enumerate(sorted(result.faults, key=lambda f: f.time_s)):
                ax.axvline(f.time_s, color="red", ls="--", lw=1.2,
                           label="fault" if k == 0 else None)
    for i, ax in enumerate(axes):
        ax.set_ylabel(f"{SYMBOLS[i]} ({THRUSTER_NAMES[i]})")
        ax.set_ylim(-0.05, 1.05)
        ax.grid(alpha=0.3)
    axes[-1].set_xlabel("t [s]")
    handles, labels = axes[0].get_legend_handles_labels()
    uniq = dict(zip(labels, handles, strict=False))
    fig.legend(list(uniq.values()), list(uniq.keys()), loc="outside lower center", ncol=3,
               fontsize="small")
    fig.suptitle("Set-membership diagnosis: feasible set projections and estimates")
    return fig


def _snapshot_rows(n: int, t: np.ndarray, faults: list[float], count: int = 6) -> list[int]:
    if faults:           # around the first fault: before, then every second after it
        k0 = int(np.searchsorted(t, faults[0]))
        rows = [max(k0 - 1, 0)] + [k0 + int(round(s / max(t[1] - t[0], 1e-9)))
                                   for s in (0.5, 1.0, 2.0, 5.0, 20.0)]
        return sorted({min(r, n - 1) for r in rows})
    return sorted({int(round(v)) for v in np.linspace(0, n - 1, count)})


def _hull_faces(V: np.ndarray) -> list[np.ndarray]:
    from scipy.spatial import ConvexHull, QhullError

    try:
        h = ConvexHull(V)
    except (QhullError, ValueError):
        return []
    return [V[s] for s in h.simplices]


def fps_figure(diagnoser: Any, result: RunResult | None = None) -> Figure:
    """FPS snapshots in 3-D and in 2-D projections (figures 5.8, 5.11)."""
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection
    from scipy.spatial import ConvexHull, QhullError

    engines = [e for e in _engines(diagnoser) if e.fdi.records
               and e.fdi.records[0].vertices is not None]
    if not engines:
        raise ValueError("the diagnoser kept no vertices")
    recs0 = engines[0].fdi.records
    t = np.array([r.t for r in recs0])
    faults = sorted(f.time_s for f in result.faults) if result is not None else []
    rows = _snapshot_rows(len(recs0), t, faults)
    fig = Figure(figsize=(3.0 * len(rows), 9.0), layout="constrained")
    FigureCanvasAgg(fig)
    pairs = ((0, 1), (0, 2), (1, 2))
    for c, k in enumerate(rows):
        ax3 = fig.add_subplot(4, len(rows), c + 1, projection="3d")
        for j, eng in enumerate(engines):
            V = eng.fdi.records[k].vertices
            col = COLORS[j % len(COLORS)]
            faces = _hull_faces(V) if V is not None and len(V) >= 4 else []
            if faces:
                ax3.add_collection3d(Poly3DCollection(faces, facecolor=col, alpha=0.25,
                                                      edgecolor=col, lw=0.3))
            elif V is not None and len(V):
                ax3.scatter(V[:, 0], V[:, 1], V[:, 2], color=col, s=4)
        if result is not None:
            th = result.theta[min(k + 1, len(result.theta) - 1)]
            ax3.scatter(*th, color="k", marker="x", s=20)
        ax3.set(xlim=(0, 1), ylim=(0, 1), zlim=(0, 1), xlabel=SYMBOLS[0], ylabel=SYMBOLS[1],
                zlabel=SYMBOLS[2])
        ax3.set_title(f"t = {recs0[k].t:.1f} s", fontsize="small")
        ax3.tick_params(labelsize=6)
        for r_, (a, b) in enumerate(pairs):
            ax = fig.add_subplot(4, len(rows), (r_ + 1) * len(rows) + c + 1)
            for j, eng in enumerate(engines):
                V = eng.fdi.records[k].vertices
                col = COLORS[j % len(COLORS)]
                if V is None or len(V) == 0:
                    continue
                P = V[:, [a, b]]
                try:
                    h = ConvexHull(P)
                    ax.fill(P[h.vertices, 0], P[h.vertices, 1], color=col, alpha=0.3,
                            label=_label(eng.name))
                except (QhullError, ValueError):
                    ax.plot(P[:, 0], P[:, 1], color=col, label=_label(eng.name))
            if result is not None:
                th = result.theta[min(k + 1, len(result.theta) - 1)]
                ax.plot(th[a], th[b], "kx", ms=5)
            ax.set(xlim=(-0.02, 1.02), ylim=(-0.02, 1.02))
            ax.set_xlabel(SYMBOLS[a], fontsize="small")
            ax.set_ylabel(SYMBOLS[b], fontsize="small")
            ax.tick_params(labelsize=6)
            ax.set_aspect("equal")
            if c == 0 and r_ == 0:
                ax.legend(fontsize="x-small", loc="lower left")
    fig.suptitle("Feasible parameter set snapshots (x: true \u03b8)")
    return fig


def write_records(diagnoser: Any, path: Path) -> None:
    """``setmembership.csv``: one row per update and configuration."""
    cols = ["config", "t", "empty", *(f"lo_{n}" for n in THRUSTER_NAMES),
            *(f"hi_{n}" for n in THRUSTER_NAMES), *(f"est_{n}" for n in THRUSTER_NAMES),
            *(f"est_unreg_{n}" for n in THRUSTER_NAMES), "n_vertices", "depth", "update_ms"]
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh, lineterminator="\n")
        w.writerow(cols)
        for eng in _engines(diagnoser):
            for r, ms in zip(eng.fdi.records, eng.update_ms, strict=False):
                w.writerow([eng.name, f"{r.t:.9g}", int(r.empty),
                            *(f"{v:.9g}" for v in (*r.lower, *r.upper, *r.estimate,
                                                    *r.estimate_unreg)),
                            r.n_vertices, f"{r.depth:.9g}", f"{ms:.4g}"])


def plot_diagnosis(diagnoser: Any, result: RunResult, out: Path) -> list[Path]:
    """Write the set-membership figures and records; [] for other diagnosers."""
    if not _engines(diagnoser) or not diagnoser.records:
        return []
    out = Path(out)
    written = [out / "setmembership.csv"]
    write_records(diagnoser, written[0])
    fig = bounds_figure(diagnoser, result)
    fig.savefig(out / "sm_bounds.png", dpi=DPI)
    written.append(out / "sm_bounds.png")
    try:
        fig = fps_figure(diagnoser, result)
        fig.savefig(out / "sm_fps.png", dpi=DPI)
        written.append(out / "sm_fps.png")
    except ValueError:
        pass
    return written
