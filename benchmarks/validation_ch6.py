"""Chapter 6 validation campaign: a thruster fails during an encounter; three planners
on the same runs; writes docs/validation-ch6.md (``make validation-ch6``).

    .venv/bin/python benchmarks/validation_ch6.py [--per-case K] [--jobs 2] [--out DIR]

Runs: three encounters (head-on, give-way crossing from starboard, the six-ship run)
x three thrusters (left, right, bow) x effectiveness {0, 0.2} x K fault times spread over
the encounter (default K = 6: 108 runs per planner), each with a set-membership
diagnoser, the disturbance and noise of ``BOUND`` and ``NOISE``, and seed = run index.
Planners, on the same runs:

- (a) ``mpcc``: the chapter-3 MPCC (RTI), planning on the healthy model;
- (b) ``mpcc_adapted``: the same with the model adapted to the set-membership estimate
  (``adapt_to_estimate``: the primary plan only);
- (c) ``rampc``: the contingency RAMPC of chapter 6 (one primary and three contingency
  plans, horizon ``RAMPC_HORIZON``).

The results are a seaway campaign (Parquet, resumable: a second call only runs what is
missing) in ``--out``; the Markdown page is regenerated from them every time.
"""

from __future__ import annotations

import argparse
import copy
import json
import math
import platform
import sys
import time
from pathlib import Path

import numpy as np
import yaml

ROOT = Path(__file__).resolve().parents[1]
#: a fiftieth of section 5.8's bounds (x, y, psi, u, v, r per sample): with chapter 5's own
#: bounds the tube outgrows the force limits within a few steps (docs/rampc.md)
BOUND = [0.0004, 0.0006, 0.00006, 0.0004, 0.0006, 0.0002]
NOISE = [0.0002, 0.0002, 0.00002, 0.00014, 0.0001, 0.00024]
RAMPC_HORIZON = 16
#: base scenario, duration (s; None: the base's own, long enough to reach the goal) and the
#: window of fault times (s): from the other ship's entry into the encounter radius to
#: shortly before the closest approach
ENCOUNTERS = {
    "head_on": ("head_on.yaml", None, (18.0, 28.0)),
    "starboard_crossing": ("starboard_crossing.yaml", None, (14.0, 26.0)),
    "six_ship_encounter": ("six_ship_encounter.yaml", None, (20.0, 60.0)),
}
THRUSTERS = ("left", "right", "bow")
EFFECTIVENESS = (0.0, 0.2)
PLANNERS = {
    "mpcc": {"type": "mpcc", "backend": "rti", "adapt_to_estimate": False},
    "mpcc_adapted": {"type": "mpcc", "backend": "rti", "adapt_to_estimate": True},
    "rampc": {"type": "rampc", "backend": "rti", "horizon": RAMPC_HORIZON,
              "fault_force_N": 2.0},
}


def scenario_files(folder: Path, per_case: int, encounters: tuple[str, ...] = tuple(ENCOUNTERS)
                   ) -> list[Path]:
    """Write the runs' scenario files (one per encounter x thruster x effectiveness x time)."""
    folder.mkdir(parents=True, exist_ok=True)
    files = []
    index = 0
    for enc, (base, duration, (t0, t1)) in ENCOUNTERS.items():
        if enc not in encounters:
            index += len(THRUSTERS) * len(EFFECTIVENESS) * per_case
            continue
        doc0 = yaml.safe_load((ROOT / "scenarios" / base).read_text(encoding="utf-8"))
        times = np.linspace(t0, t1, per_case) if per_case > 1 else [0.5 * (t0 + t1)]
        for thr in THRUSTERS:
            for eff in EFFECTIVENESS:
                for tf in times:
                    index += 1
                    doc = copy.deepcopy(doc0)
                    name = f"{enc}_{thr}_{int(round(eff * 100)):02d}_t{tf:05.1f}"
                    doc.update(name=name.replace(".", "_"), seed=index,
                               description=f"{enc}: {thr} thruster at {eff} from {tf:.1f} s")
                    if duration is not None:
                        doc["duration"] = duration
                    doc["faults"] = [{"thruster": thr, "effectiveness": float(eff),
                                      "time": round(float(tf), 2)}]
                    doc["environment"] = {
                        "disturbance": {"distribution": "uniform", "enters": "state",
                                        "bound": BOUND},
                        "noise": {"distribution": "uniform", "bound": NOISE}}
                    doc["diagnosis"] = {"type": "set_membership", "phi": 1}
                    path = folder / f"{doc['name']}.yaml"
                    path.write_text(yaml.safe_dump(doc, sort_keys=False), encoding="utf-8")
                    files.append(path)
    return files


def campaign_spec(files: list[Path]) -> dict:
    return {"name": "validation_ch6",
            "description": "Chapter 6: a thruster fails during an encounter; (a) MPCC, "
                           "(b) MPCC adapted to the estimate, (c) contingency RAMPC.",
            "scenarios": [{"name": "fault_encounters", "files": [str(f) for f in files]}],
            "planners": [{"name": k, "planner": v} for k, v in PLANNERS.items()],
            "diagnosers": [{"name": "set_membership", "diagnosis": None}]}


def _num(v) -> float | None:
    try:
        f = float(v)
    except (TypeError, ValueError):
        return None
    return f if math.isfinite(f) else None


def _pct(vals: list[float | None], q: float) -> str:
    v = [x for x in vals if x is not None]
    return f"{np.percentile(v, q):.2f}" if v else "–"


def table(rows: list[dict]) -> tuple[list[str], dict]:
    """The comparison table (Markdown lines) and its numbers per planner."""
    by: dict[str, list[dict]] = {}
    for r in rows:
        by.setdefault(r["planner_name"], []).append(r)
    head = ("| planner | runs | errors | collisions | min clearance p5 / median (m) | "
            "runs passing every COLREG check | failed or relaxed solves (steps) | "
            "true state outside a rule half-space / the velocity region (steps) | "
            "tube violations (steps, any plan) | cross-track mean (m) | goal reached | "
            "time to goal median (s) | solve median / p95 (ms) |")
    lines = [head, "|" + "---|" * 13]
    stats = {}
    for name in PLANNERS:
        rs = by.get(name, [])
        ok = [r for r in rs if not r.get("error")]
        clear = [_num(r.get("score.min_hull_clearance_m")) for r in ok]
        coll = sum(bool(r.get("collided")) for r in ok)
        comp = sum(r.get("score.compliance_passed") is True for r in ok)
        tube_steps = 0
        tube_viol = 0
        viol_steps = 0
        hs_out = region_out = 0
        # runs stored before the closed-loop constraint checks existed have no such field
        unchecked = sum(_num(r.get("constraint_checks.steps")) is None for r in ok)
        for r in ok:
            hs_out += int(_num(r.get("constraint_checks.halfspace_violations")) or 0)
            region_out += int(_num(r.get("constraint_checks.region_violations")) or 0)
            for plan in ("primary", "left", "right", "bow"):
                tube_steps += int(_num(r.get(f"tube_checks.{plan}.steps")) or 0)
                tube_viol += int(_num(r.get(f"tube_checks.{plan}.violations")) or 0)
            viol_steps += int(_num(r.get("solver_failures")) or 0)
        goal = sum(r.get("reached_goal") is True for r in ok)
        tgoal = [_num(r.get("goal_time")) for r in ok]
        xte = [_num(r.get("cross_track_error.mean")) for r in ok]
        sm = [_num(r.get("solve_time_ms.median")) for r in ok]
        sp = [_num(r.get("solve_time_ms.p95")) for r in ok]
        tube = f"{tube_viol} of {tube_steps}" if name == "rampc" else "n/a"
        lines.append(
            f"| ({'abc'[list(PLANNERS).index(name)]}) {name} | {len(rs)} | "
            f"{len(rs) - len(ok)} | {coll} | {_pct(clear, 5)} / {_pct(clear, 50)} | "
            f"{comp} | {viol_steps} | "
            f"{f'{hs_out} / {region_out}' if not unchecked else f'– ({unchecked} unchecked)'}"
            f" | {tube} | {_pct(xte, 50)} | "
            f"{goal} | "
            f"{_pct(tgoal, 50)} | {_pct(sm, 50)} / {_pct(sp, 95)} |")
        stats[name] = {"runs": len(rs), "errors": len(rs) - len(ok), "collisions": coll,
                       "tube_violations": tube_viol, "tube_steps": tube_steps,
                       "halfspace_violations": hs_out, "region_violations": region_out}
    return lines, stats


def _by_run(rows: list[dict]) -> dict[str, dict[str, dict]]:
    by: dict[str, dict[str, dict]] = {}
    for r in rows:
        by.setdefault(r["scenario"], {})[r["planner_name"]] = r
    return by


def _clear(r: dict | None) -> float | None:
    return None if r is None or r.get("error") else _num(r.get("score.min_hull_clearance_m"))


def _cell(r: dict | None) -> str:
    c = _clear(r)
    if r is None or r.get("error"):
        return "error" if r is not None else "–"
    return ("collided, " if r.get("collided") else "") + ("–" if c is None else f"{c:.2f}")


def pairs(rows: list[dict]) -> list[str]:
    """Runs where (a) collides or loses clearance, and what (c) did on the same run."""
    out = []
    for sc, d in sorted(_by_run(rows).items()):
        a, c = d.get("mpcc"), d.get("rampc")
        if a is None or c is None or a.get("error"):
            continue
        ca = _clear(a)
        if a.get("collided") or (ca is not None and ca < 0.5):
            out.append(f"| {sc} | {'yes' if a.get('collided') else 'no'} | "
                       f"{'–' if ca is None else f'{ca:.2f}'} | "
                       f"{'error' if c.get('error') else ('yes' if c.get('collided') else 'no')}"
                       f" | {'–' if _clear(c) is None else f'{_clear(c):.2f}'} |")
    return out


def closest(rows: list[dict], k: int = 10) -> tuple[list[str], dict]:
    """The k runs in which (a) came closest to another ship, with (b) and (c) on the same
    runs, and over all runs how often (c) kept at least (a)'s clearance."""
    trip = []
    for sc, d in _by_run(rows).items():
        a, b, c = (d.get(n) for n in ("mpcc", "mpcc_adapted", "rampc"))
        if _clear(a) is not None and _clear(c) is not None:
            trip.append((_clear(a), sc, a, b, c))
    trip.sort(key=lambda t: (t[0], t[1]))
    lines = [f"| {sc} | {_cell(a)} | {_cell(b)} | {_cell(c)} |" for _, sc, a, b, c in trip[:k]]
    worse = [t for t in trip if _clear(t[4]) < _clear(t[2])]
    stats = {"runs_compared": len(trip),
             "c_at_least_a": len(trip) - len(worse),
             "c_below_a_by_max_m": round(max((_clear(t[2]) - _clear(t[4]) for t in worse),
                                             default=0.0), 3),
             "closest_k_c_at_least_a": sum(_clear(t[4]) >= _clear(t[2]) for t in trip[:k])}
    return lines, stats


def clearance_plot(rows: list[dict], path: Path) -> bool:
    """Per run, (b)'s and (c)'s hull clearance against (a)'s on the same run."""
    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        return False
    by = _by_run(rows)
    fig, ax = plt.subplots(figsize=(5.5, 5.0))
    hi = 0.0
    for name, label, marker, color in (("mpcc_adapted", "(b) adapted MPCC", "x", "C0"),
                                       ("rampc", "(c) contingency RAMPC", "o", "C3")):
        xy = [(_clear(d.get("mpcc")), _clear(d.get(name))) for d in by.values()]
        xy = np.array([p for p in xy if p[0] is not None and p[1] is not None])
        if len(xy):
            if marker == "o":
                ax.scatter(xy[:, 0], xy[:, 1], s=22, marker=marker, label=label,
                           facecolors="none", edgecolors=color)
            else:
                ax.scatter(xy[:, 0], xy[:, 1], s=18, marker=marker, label=label, c=color)
            hi = max(hi, float(xy.max()))
    hi = hi * 1.05 or 1.0
    ax.plot([0, hi], [0, hi], "k--", lw=0.8, label="same as (a)")
    ax.set_xlim(0, hi)
    ax.set_ylim(0, hi)
    ax.set_xlabel("(a) MPCC: min hull clearance (m)")
    ax.set_ylabel("same run: min hull clearance (m)")
    ax.set_title("Clearance per run, same seeds and faults")
    ax.legend(loc="lower right")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return True


def write_page(rows: list[dict], out_md: Path, meta: dict) -> None:
    lines, stats = table(rows)
    pair_rows = pairs(rows)
    md = ["# Chapter 6 validation: a thruster fails during an encounter", "",
          "Generated by `make validation-ch6` (`benchmarks/validation_ch6.py`) from the "
          f"campaign results in `{meta['out']}`; do not edit by hand. Machine: "
          f"{meta['machine']}, Python {meta['python']}; "
          + (f"wall time {meta['wall_s']:.0f} s with --jobs {meta['jobs']}"
             if not meta.get("report_only") else "page rewritten from the stored results")
          + f"; {len(rows)} runs stored." + (f" {meta['note']}" if meta.get("note") else ""),
          "",
          "Runs: " + ", ".join(meta["encounters"]) + f" x thruster {{{', '.join(THRUSTERS)}}} x "
          f"effectiveness {{{', '.join(str(e) for e in EFFECTIVENESS)}}} x "
          f"{meta['per_case']} fault times spread over each encounter, a set-membership "
          "diagnoser (chapter 5), disturbance bound "
          f"{BOUND} and noise bound {NOISE} per sample (a fiftieth of section 5.8's; "
          "[rampc.md](rampc.md) says why), the same seeds for all three planners. "
          f"(c) plans over {RAMPC_HORIZON} steps (4 s) on the real-time backend "
          "(`backend: rti`), (a) and (b) over 41 (chapter 3's RTI backend). Simulated "
          "durations in the stored runs (s): "
          + ", ".join(f"{d:g}" for d in sorted({float(r["simulated_s"]) for r in rows
                                                if r.get("simulated_s") is not None}))
          + ".", "",
          *(["**Incomplete:** " + ", ".join(f"{k} {v['runs']}" for k, v in stats.items())
             + f" of {meta['expected']} runs per planner are stored; the comparison is not "
             "yet on the same runs for all three.", ""]
            if any(v["runs"] != meta["expected"] for v in stats.values()) else []),
          *lines, "",
          "*tube violations*: steps at which the true next state left a plan's one-step "
          "tube while the true parameters were in that plan's box "
          "(`seaway.planning.rampc.validation.tube_checks`), summed over the four plans; "
          "*failed or relaxed solves*: steps whose solve did not return a plan that "
          "satisfies every (for (c): tightened) constraint; a relaxed step applies the "
          "least-violation plan, a failed one the shifted previous plan: for (c) a relaxed "
          "plan is one that violates a tightened constraint; "
          "*true state outside*: steps at which the true pose at t + 1 left a rule "
          "half-space the planner imposed on its first stage at t (untightened), or the "
          "true surge, sway or yaw rate left the velocity bounds of Z (6.5) "
          "(`seaway.planning.rampc.validation.constraint_checks`; the same constraints for "
          "all three planners). Clearance is hull to hull.", ""]
    if pair_rows:
        md += ["Runs where (a) collides or passes closer than 0.5 m, and (c) on the same "
               "run:", "", "| run | (a) collided | (a) clearance (m) | (c) collided | "
               "(c) clearance (m) |", "|---|---|---|---|---|", *pair_rows, ""]
    else:
        md += ["(a) neither collided nor passed closer than 0.5 m in any run.", ""]
    near, near_stats = closest(rows)
    if near:
        md += [f"The {len(near)} runs in which (a) came closest to another ship, and (b) and "
               "(c) on the same runs (min hull clearance, m). Over all "
               f"{near_stats['runs_compared']} runs, (c) kept at least (a)'s clearance in "
               f"{near_stats['c_at_least_a']} (in {near_stats['closest_k_c_at_least_a']} of "
               f"these {len(near)}); where it passed closer, by at most "
               f"{near_stats['c_below_a_by_max_m']:.2f} m.", "",
               "| run | (a) mpcc | (b) mpcc_adapted | (c) rampc |", "|---|---|---|---|",
               *near, ""]
        stats["closest"] = near_stats
    if meta.get("figure_clearance"):
        md += [f"![clearance per run]({meta['figure_clearance']})", ""]
    fig = meta.get("figure")
    if fig:
        md += ["Primary and contingency plans with their tubes (like figure 6.2), from "
               f"`scenarios/head_on_fault_rampc.yaml` ({meta.get('showcase_note', 'as shipped')}):"
               f" ![tubes]({fig})", "",
               f"![tube check]({meta['figure_check']})", ""]
    if meta.get("showcase"):
        md += ["The shipped scenario's summary: `" + json.dumps(meta["showcase"]) + "`", ""]
    md += ["Raw numbers: " + json.dumps(stats), ""]
    out_md.write_text("\n".join(md), encoding="utf-8")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--per-case", type=int, default=6, help="fault times per case")
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--out", default=str(ROOT / "out" / "validation_ch6"))
    ap.add_argument("--doc", default=str(ROOT / "docs" / "validation-ch6.md"))
    ap.add_argument("--report-only", action="store_true",
                    help="write the page from the results already in --out (no runs)")
    ap.add_argument("--showcase-from", default="",
                    help="figures from this finished `seaway run` of head_on_fault_rampc "
                         "instead of running it again")
    ap.add_argument("--note", default="",
                    help="a sentence for the page on how the stored results were made (e.g. "
                         "which planners' runs were rerun at which commit)")
    ap.add_argument("--showcase-note", default="as shipped",
                    help="how the --showcase-from run differs from the shipped file")
    ap.add_argument("--encounters", default=",".join(ENCOUNTERS),
                    help="comma-separated subset of " + ", ".join(ENCOUNTERS))
    args = ap.parse_args(argv)
    from seaway.campaign import run_campaign
    from seaway.campaign.store import ResultStore

    out = Path(args.out).resolve()
    encounters = tuple(e for e in args.encounters.split(",") if e)
    unknown = [e for e in encounters if e not in ENCOUNTERS]
    if unknown:
        ap.error(f"--encounters: unknown {unknown}; choose from {list(ENCOUNTERS)}")
    files = scenario_files(out / "scenarios", args.per_case, encounters)
    spec_path = out / "validation_ch6.yaml"
    spec_path.write_text(yaml.safe_dump(campaign_spec(files), sort_keys=False))
    t0 = time.perf_counter()
    if not args.report_only:
        run_campaign(spec_path, out, jobs=args.jobs, progress=sys.stderr.isatty())
    wall = time.perf_counter() - t0
    table_ = ResultStore(out).load()
    rows = table_.to_pylist() if table_ is not None else []
    meta = {"out": str(out.relative_to(ROOT)) if out.is_relative_to(ROOT) else str(out),
            "machine": f"{platform.machine()} ({platform.processor() or 'cpu'})",
            "python": platform.python_version(), "wall_s": wall, "jobs": args.jobs,
            "per_case": args.per_case, "encounters": encounters,
            "report_only": args.report_only,
            "expected": len(files)}
    # the shipped scenario, for the figures
    import shutil

    from seaway.cli import main as seaway

    show = Path(args.showcase_from) if args.showcase_from else out / "showcase"
    if not args.showcase_from:
        seaway(["run", str(ROOT / "scenarios" / "head_on_fault_rampc.yaml"), "--out",
                str(show), "--quiet"])
    img = Path(args.doc).parent / "img"
    img.mkdir(exist_ok=True)
    for name in ("rampc_tubes.png", "rampc_tube_check.png"):
        if (show / name).exists():
            shutil.copy(show / name, img / f"validation-ch6-{name}")
    meta["showcase_note"] = args.showcase_note
    meta["note"] = args.note
    meta["figure"] = "img/validation-ch6-rampc_tubes.png"
    meta["figure_check"] = "img/validation-ch6-rampc_tube_check.png"
    if clearance_plot(rows, img / "validation-ch6-clearance.png"):
        meta["figure_clearance"] = "img/validation-ch6-clearance.png"
    summary = json.loads((show / "summary.json").read_text())
    meta["showcase"] = {k: summary.get(k) for k in ("collided", "min_clearance", "goal_time",
                                                    "solver_failures", "tube_checks",
                                                    "faults", "solve_time_ms")}
    write_page(rows, Path(args.doc), meta)
    print(f"wrote {args.doc} ({len(rows)} runs)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
