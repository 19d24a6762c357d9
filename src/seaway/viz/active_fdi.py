"""Figures of chapter 4's active FDI (figures 4.3-4.7), from a run and its diagnosis record.

The simulator does not keep ``Health.flags`` in :class:`~seaway.sim.loop.RunResult`
today, so these functions take the per-sample record of the diagnoser as well
(``ActiveDiagnoser.history`` and ``ActiveDiagnoser.events``). When the run's logs
carry the flags themselves (the loop copies ``Health.flags`` into ``result.logs`` as
``diag_eps_<i>``, ``diag_epsbar_<i>``, ``diag_D_<i>``), ``history`` may be omitted.

- :func:`arr_figure`: residual norm |eps_i|, threshold eps_bar_i and decision D_i per
  ARR (figures 4.4-4.6), with the fault, detection and isolation times;
- :func:`thrust_figure`: commanded and applied thrust (tau_j^F = theta_j tau_j) and the
  reconfigured azimuth with its requested alpha^0 (figure 4.7);
- :func:`trajectory_events_figure`: the chart of
  :func:`seaway.viz.plots.trajectory_figure` with the ego and the other ships drawn at
  the fault, detection and isolation times (figure 4.3).
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.patches import Polygon

from seaway.viz.plots import (
    DPI,
    EGO_COLOR,
    FAULT_COLOR,
    chart_xy,
    hull_xy,
    resolve_orientation,
    ship_color,
    trajectory_figure,
)

if TYPE_CHECKING:
    from seaway.sim.loop import RunResult

STATES = ("x", "y", "psi", "u", "v", "r")
UNITS = {"x": "m", "y": "m", "psi": "rad", "u": "m/s", "v": "m/s", "r": "rad/s"}
DETECT_COLOR = "tab:orange"
ISOLATE_COLOR = "tab:green"

__all__ = ["arr_figure", "diagnosis_series", "plot_diagnosis", "thrust_figure",
           "trajectory_events_figure"]


def _figure(size: tuple[float, float]) -> Figure:
    fig = Figure(figsize=size, layout="constrained")
    FigureCanvasAgg(fig)
    return fig


def diagnosis_series(result: RunResult, history: Mapping[str, Any] | None = None
                     ) -> dict[str, np.ndarray]:
    """t, |eps| (n x 6), eps_bar (n x 6), D (n x 6 latched), alpha_request (n,) from the
    diagnoser's history, or from ``result.logs`` when the flags were logged there."""
    if history is not None:
        t = np.asarray(history["t"], dtype=float)
        eps = np.abs(np.asarray(history["eps"], dtype=float))
        bar = np.asarray(history["epsbar"], dtype=float)
        viol = np.asarray(history["violated"], dtype=bool)
        D = np.maximum.accumulate(viol.astype(int), axis=0)
        req = np.asarray(history.get("alpha_request", np.full(len(t), np.nan)), dtype=float)
        return {"t": t, "eps": eps, "epsbar": bar, "D": D, "alpha_request": req}
    logs = {k[5:]: v for k, v in result.logs.items() if k.startswith("diag_")}  # the loop's
    if not all(f"eps_{s}" in logs for s in STATES):
        raise ValueError("no diagnosis record: pass the diagnoser's history (the run's logs "
                         "carry no diag_eps_<state> columns)")
    return {"t": np.asarray(result.t), "eps": np.column_stack([logs[f"eps_{s}"] for s in STATES]),
            "epsbar": np.column_stack([logs[f"epsbar_{s}"] for s in STATES]),
            "D": np.column_stack([logs[f"D_{s}"] for s in STATES]),
            "alpha_request": np.asarray(logs.get("alpha_request", np.full(len(result.t),
                                                                        np.nan)))}


def _event_times(result: RunResult, events: Mapping[str, Any] | None
                 ) -> list[tuple[str, float, str]]:
    out = [(f"fault {f.thruster} \u03b8={f.effectiveness:g}", f.time_s, FAULT_COLOR)
           for f in sorted(result.faults, key=lambda f: f.time_s)]
    ev = events or {}
    det = ev.get("detected_at")
    if det is None and result.detected.any():
        det = float(result.t[np.argmax(result.detected)])
    if det is not None:
        out.append((f"detected {det:.2f} s", float(det), DETECT_COLOR))
    iso_t = ev.get("isolated_at")
    iso = ev.get("isolated_as")
    if iso_t is None:
        rows = [k for k, s in enumerate(result.isolated_as) if s]
        if rows:
            iso_t, iso = float(result.t[rows[0]]), result.isolated_as[rows[0]]
    if iso_t is not None:
        out.append((f"isolated: {iso} {iso_t:.2f} s", float(iso_t), ISOLATE_COLOR))
    return out


def _mark(ax, marks: list[tuple[str, float, str]], label: bool) -> None:
    for name, t, color in marks:
        ax.axvline(t, color=color, ls="--", lw=1.0, label=name if label else None)


def arr_figure(result: RunResult, history: Mapping[str, Any] | None = None,
               events: Mapping[str, Any] | None = None,
               arrs: tuple[str, ...] = ("u", "v", "r")) -> Figure:
    """Per ARR: |eps_i| and eps_bar_i (upper panel) and the decision D_i (4.24) (lower),
    as figures 4.4-4.6; vertical lines at fault, detection and isolation."""
    series = diagnosis_series(result, history)
    marks = _event_times(result, events)
    fig = _figure((8.0, 2.6 * len(arrs)))
    axes = fig.subplots(2 * len(arrs), 1, sharex=True,
                        gridspec_kw={"height_ratios": [3, 1] * len(arrs)})
    t = series["t"]
    for i, name in enumerate(arrs):
        j = STATES.index(name)
        ax, axd = axes[2 * i], axes[2 * i + 1]
        ax.plot(t, series["eps"][:, j], lw=1.0, color="tab:blue",
                label=f"|\u03b5_{name}| residual")
        ax.plot(t, series["epsbar"][:, j], lw=1.2, color="k",
                label=f"\u03b5\u0304_{name} threshold")
        ax.set_ylabel(f"{name} [{UNITS[name]}]")
        ax.grid(True, lw=0.4, alpha=0.5)
        _mark(ax, marks, label=(i == 0))
        ax.legend(loc="upper left", fontsize=7, ncol=2)
        axd.step(t, series["D"][:, j], where="post", color="tab:red", lw=1.2)
        axd.set_ylim(-0.15, 1.15)
        axd.set_yticks([0, 1])
        axd.set_ylabel(f"D_{name}")
        _mark(axd, marks, label=False)
    axes[-1].set_xlabel("time [s]")
    fig.suptitle(f"{result.name}: residuals, adaptive thresholds and decisions")
    return fig


def thrust_figure(result: RunResult, history: Mapping[str, Any] | None = None,
                  events: Mapping[str, Any] | None = None, azimuth: str = "right") -> Figure:
    """Commanded thrust (solid) and the thrust actually applied, theta_j tau_j (dashed),
    and the azimuth angles with the requested nulling angle (figure 4.7)."""
    marks = _event_times(result, events)
    fig = _figure((8.0, 6.0))
    ax_f, ax_a = fig.subplots(2, 1, sharex=True)
    t, u, th = result.t, result.u, result.theta
    colors = ("tab:purple", "tab:blue", "tab:brown")
    for j, name in enumerate(("l", "r", "b")):
        ax_f.plot(t, u[:, j], drawstyle="steps-post", lw=1.2, color=colors[j],
                  label=f"\u03c4_{name} commanded")
        if np.any(th[:, j] < 1):
            ax_f.plot(t, th[:, j] * u[:, j], drawstyle="steps-post", lw=1.2, ls="--",
                      color=colors[j], alpha=0.55,
                      label=f"\u03c4_{name}^F = \u03b8_{name} \u03c4_{name} applied")
    ax_f.set_ylabel("thrust [N]")
    k_az = 4 if azimuth == "right" else 3
    other = 3 if k_az == 4 else 4
    ax_a.plot(t, np.degrees(u[:, other]), drawstyle="steps-post", lw=1.0, color="0.5",
              label=f"\u03b1_{'l' if other == 3 else 'r'}")
    ax_a.plot(t, np.degrees(u[:, k_az]), drawstyle="steps-post", lw=1.4, color="tab:red",
              label=f"\u03b1_{azimuth[0]}")
    if history is not None:
        req = np.asarray(history.get("alpha_request", []), dtype=float)
        if req.size and np.isfinite(req).any():
            ax_a.plot(np.asarray(history["t"]), np.degrees(req), lw=2.5, alpha=0.35,
                      color="tab:red", label=f"requested \u03b1_{azimuth[0]}\u2070")
    ax_a.set_ylabel("azimuth [deg]")
    for ax in (ax_f, ax_a):
        _mark(ax, marks, label=(ax is ax_f))
        ax.grid(True, lw=0.4, alpha=0.5)
        ax.legend(loc="best", fontsize=7, ncol=2)
    ax_a.set_xlabel("time [s]")
    fig.suptitle(f"{result.name}: commanded and applied inputs")
    return fig


def trajectory_events_figure(result: RunResult, events: Mapping[str, Any] | None = None,
                             orientation: str = "auto") -> Figure:
    """The run's chart with the ego and every ship drawn at the initial time, the fault,
    detection and isolation times and the final time (figure 4.3), hulls to scale x3."""
    fig = trajectory_figure(result, outline_every_s=0.0, orientation=orientation)
    ax = fig.axes[0]
    orient = resolve_orientation(result, orientation)
    marks = [("start", float(result.t[0]), "0.3"), *_event_times(result, events),
             ("end", float(result.t[-1]), "0.3")]
    scale = 3.0
    for name, t, color in marks:
        k = min(int(np.searchsorted(result.t, t - 1e-9)), len(result.t) - 1)
        ax.add_patch(Polygon(hull_xy(result.x[k], result.ego_length, result.ego_width, scale,
                                     orient), closed=True, fc=color, ec=EGO_COLOR, lw=1.0,
                             alpha=0.6, zorder=6))
        h, v = chart_xy(result.x[k:k + 1, :2], orient)
        ax.annotate(name, (h[0], v[0]), xytext=(6, 6), textcoords="offset points",
                    fontsize=7, color=color, zorder=7)
        for ship, rec in result.ships.items():
            length, width = result.ship_dims[ship]
            ax.add_patch(Polygon(hull_xy(rec[k], length, width, scale, orient), closed=True,
                                 fc=color, ec=ship_color(result, ship), lw=1.0, alpha=0.5,
                                 zorder=6))
    return fig


def plot_diagnosis(diagnoser: Any, result: RunResult, out: Path) -> list[Path]:
    """Write the active-FDI figures (4.3-4.7) of a run; [] for other diagnosers."""
    from seaway.diagnosis.active import ActiveDiagnoser

    if not isinstance(diagnoser, ActiveDiagnoser) or len(diagnoser.history["t"]) == 0:
        return []
    out = Path(out)
    figs = {"fdi_residuals.png": arr_figure(result, diagnoser.history, diagnoser.events),
            "fdi_thrust.png": thrust_figure(result, diagnoser.history, diagnoser.events),
            "fdi_trajectory.png": trajectory_events_figure(result, diagnoser.events)}
    written = []
    for name, fig in figs.items():
        fig.savefig(out / name, dpi=DPI)
        written.append(out / name)
    return written
