"""Planner benchmark: closed-loop solve times per number of ships and backend, and the
closed-loop outcomes of both backends on the five chapter-3 scenarios.

    .venv/bin/python benchmarks/planner.py [--quick]     # writes bench/planner.json
    .venv/bin/python benchmarks/planner.py --tables      # its tables as Markdown

Per-step times are the backend's solve time (linearization + QP for RTI, the whole
NLP for IPOPT) and the whole controller step (roles, constraints, solve), both over
closed-loop runs, never isolated solves.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import time
from pathlib import Path

import numpy as np
import yaml

from seaway.scenarios.loader import build_run, validate_mapping
from seaway.sim.loop import simulate
from seaway.sim.records import summarize

ROOT = Path(__file__).resolve().parents[1]
CH3 = ("head_on", "overtaking", "starboard_crossing", "port_crossing_noncompliant",
       "six_ship_encounter")


MEET_SPACING_S = 4.0


def crowd_scenario(n_ships: int, backend: str, duration: float, seed: int = 0) -> dict:
    """n ships from both sides (20-110 degrees off the bow), each on a collision course
    with the ASV's undisturbed track, meeting it every MEET_SPACING_S seconds from
    t = 20 s on: with rho_enc = 21 m several are inside the encounter radius at once."""
    rng = np.random.default_rng(seed)
    ships = []
    for i in range(n_ships):
        t_meet = 20.0 + MEET_SPACING_S * i
        meet = np.array([t_meet, 0.0])                 # the ASV's position at t_meet
        side = 1.0 if i % 2 == 0 else -1.0
        bearing = side * rng.uniform(math.radians(20), math.radians(110))
        speed = float(rng.uniform(0.9, 1.2))
        start = meet + speed * t_meet * np.array([math.cos(bearing), math.sin(bearing)])
        psi = math.degrees(math.atan2(*(meet - start)[::-1]))
        ships.append({"name": f"S{i}", "start": {"x": float(start[0]), "y": float(start[1]),
                                               "psi_deg": psi},
                      "speed": speed, "behaviour": {"type": "constant_velocity"}})
    return {
        "name": f"crowd_{n_ships}", "duration": duration, "dt": 0.25, "seed": seed,
        "ego": {"start": {"x": 0.0, "y": 0.0, "psi_deg": 0.0, "speed": 1.0},
                "path": {"type": "waypoints", "points": [[0.0, 0.0], [200.0, 0.0]]},
                "reference_speed": 1.0},
        "obstacles": ships, "faults": [], "environment": {},
        "planner": {"type": "mpcc", "backend": backend, "max_ships": max(10, n_ships)},
        "diagnosis": {"type": "none"}, "stop_at_goal": False,
    }


def _run(raw: dict):
    sc = validate_mapping(raw, f"<{raw['name']}>")
    r = build_run(sc)
    t0 = time.perf_counter()
    res = simulate(sc.name, r.plant, r.x0, r.path, r.ships, r.controller, r.config)
    return res, time.perf_counter() - t0


def _stats(ms: np.ndarray) -> dict:
    return {"median": round(float(np.median(ms)), 3), "p95": round(float(np.percentile(ms, 95)), 3),
            "p99": round(float(np.percentile(ms, 99)), 3), "max": round(float(np.max(ms)), 3)}


def cpu_model() -> str:
    """The processor's model name (/proc/cpuinfo), or what platform knows."""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


def speed_probe_ms() -> float:
    """Milliseconds for a fixed pure-Python loop (10-11 ms on an idle 2.6 GHz Xeon),
    the median of three: the virtual machines we run on change speed by up to 2.5x
    from one second to the next (the guest sees no steal time), so each timed run
    records the probe taken just before it."""
    times = []
    for _ in range(3):
        t0 = time.perf_counter()
        acc = 0.0
        for i in range(200_000):
            acc += i * 0.5
        times.append((time.perf_counter() - t0) * 1e3)
    return round(float(np.median(times)), 2)


def per_step_minimum(results: list) -> dict | None:
    """Statistics of each step's fastest solve over repeated runs of one scenario, or
    None unless there are two runs or more doing the same work (the same iterations at
    every step: the planner is deterministic). On a virtual machine whose speed changes
    from one second to the next, a step's minimum over runs is the time its work takes
    at the machine's own speed, as ``timeit`` takes the minimum of its repeats; the
    per-run statistics beside it keep the slowdowns in."""
    if len(results) < 2:
        return None
    its = [np.asarray(r.logs["iterations"]) for r in results]
    if any(len(i) != len(its[0]) or not np.array_equal(i, its[0]) for i in its[1:]):
        return None
    return _stats(np.min(np.vstack([np.asarray(r.logs["solve_ms"]) for r in results]),
                         axis=0))


def _median_stats(runs: list[dict]) -> dict:
    return {k: round(float(np.median([r[k] for r in runs])), 3) for k in runs[0]}


def timing(backends: tuple[str, ...], counts: tuple[int, ...], duration: float,
           repeats: dict[str, int] | None = None) -> list[dict]:
    """Closed-loop crowd runs per ship count and backend. A backend run ``repeats[b]``
    times (the runs are deterministic: the same steps, iterations and plans) reports the
    median over its runs of each statistic, and every run's in ``solve_ms_runs``: a
    single run's p99 is its 4th-slowest of 320 steps and moves with the machine's load."""
    repeats = repeats or {}
    rows = []
    for n in counts:
        for b in backends:
            runs = []
            probes = []
            for _ in range(repeats.get(b, 1)):
                probes.append(speed_probe_ms())
                res, wall = _run(crowd_scenario(n, b, duration + MEET_SPACING_S * n))
                runs.append((res, wall))
            res, wall = runs[0]
            solve_runs = [_stats(r.logs["solve_ms"]) | {"probe_ms": pr}
                          for (r, _), pr in zip(runs, probes, strict=True)]
            per_step = per_step_minimum([r for r, _ in runs])
            step_runs = [_stats(r.solve_ms) for r, _ in runs]
            rows.append({"n_o": n, "backend": b, "steps": len(res.t), "runs": len(runs),
                         "constrained_mean": round(float(np.mean(res.logs["n_constrained"])), 2),
                         "constrained_max": int(np.max(res.logs["n_constrained"])),
                         "iterations": np.bincount(np.asarray(res.logs["iterations"],
                                                              dtype=int)).tolist(),
                         "solve_ms": _median_stats(solve_runs), "solve_ms_runs": solve_runs,
                         "step_ms": _median_stats(step_runs),
                         "solve_ms_step_min": per_step,
                         "failures": int(sum(s != "ok" for s in res.status)),
                         "collided": bool(res.collisions), "wall_s": round(wall, 2)})
            p99s = ", ".join(f"{r['p99']:.2f} ({r['probe_ms']:.0f})" for r in solve_runs)
            if per_step:
                p99s += f"; per-step minimum over runs: p99 {per_step['p99']:.2f}"
            print(f"n_o={n:2d} {b:5s} solve median {rows[-1]['solve_ms']['median']:7.2f} "
                  f"p99 {rows[-1]['solve_ms']['p99']:7.2f} ms (runs, probe ms: {p99s}) | step "
                  f"median "
                  f"{rows[-1]['step_ms']['median']:7.2f} ms | constrained mean "
                  f"{rows[-1]['constrained_mean']:5.2f} max {rows[-1]['constrained_max']:2d} | "
                  f"failures {rows[-1]['failures']}", flush=True)
    return rows


def outcomes(backends: tuple[str, ...]) -> list[dict]:
    rows = []
    for name in CH3:
        raw = yaml.safe_load((ROOT / "scenarios" / f"{name}.yaml").read_text())
        for b in backends:
            raw["planner"] = {**raw["planner"], "backend": b}
            res, wall = _run(raw)
            s = summarize(res)
            row = {"scenario": name, "backend": b, "collided": s["collided"],
                   "min_clearance": s["min_clearance"], "roles": s["roles"],
                   "cross_track_mean": s["cross_track_error"]["mean"],
                   "cross_track_max": s["cross_track_error"]["max"],
                   "goal_time": s["goal_time"], "failures": s["solver_failures"],
                   "solve_ms": _stats(res.logs["solve_ms"]), "wall_s": round(wall, 2)}
            try:
                from seaway.colregs.compliance import check_run, summary_dict

                row["compliance"] = summary_dict(check_run(res))
            except ImportError:
                row["compliance"] = None
            rows.append(row)
            print(f"{name:28s} {b:5s} collided {s['collided']!s:5s} min clearance "
                  f"{min(s['min_clearance'].values()):6.3f} m  cross-track mean "
                  f"{s['cross_track_error']['mean']:.3f} m  solve median "
                  f"{row['solve_ms']['median']:.2f} ms", flush=True)
    return rows


def _failing(row: dict) -> str:
    comp = row.get("compliance") or {"ships": {}}
    bad = [f"{ship} {key}" for ship, v in comp["ships"].items()
           for key, c in v["checks"].items() if c["passed"] is False]
    return "; ".join(bad) or "–"


CHECK_LABELS = {"head_on_starboard": "starboard", "head_on_no_port": "no-port",
                "head_on_port_to_port": "port-to-port", "crossing_astern": "astern",
                "overtaking_passing_distance": "passing",
                "emergency_no_port_turn": "EM no-port", "stand_on_course": "SO course",
                "stand_on_speed": "SO speed", "rule_8b_apparent": "8.b"}


def verdicts(path: str, backend: str = "rti") -> str:
    """The per-ship verdict table of docs/colregs.md from a bench/planner.json."""
    d = json.loads(Path(path).read_text())
    lines = ["| scenario | ship | situation | hull clearance (m) | checks | verdict |",
             "|---|---|---|---|---|---|"]
    for o in d["outcomes"]:
        if o["backend"] != backend or not o.get("compliance"):
            continue
        for ship, v in o["compliance"]["ships"].items():
            checks = v["checks"]
            shown = [f"{label} {checks[k]['value']:.2f} {'✓' if checks[k]['passed'] else '✗'}"
                     for k, label in CHECK_LABELS.items()
                     if k in checks and checks[k]["passed"] is not None]
            hull = checks["clearance"]["value"]
            lines.append(f"| {o['scenario']} | {ship} | {v['situation']} | {hull:.2f} | "
                         f"{'; '.join(shown) or '–'} | {'pass' if v['passed'] else 'FAIL'} |")
    return "\n".join(lines)


def tables(path: str) -> str:
    """The two Markdown tables of docs/planner.md from a bench/planner.json."""
    d = json.loads(Path(path).read_text())
    by = {(r["n_o"], r["backend"]): r for r in d["timing"]}
    lines = ["| n_o | RTI solve median / p99 (ms) | RTI p99 per run (ms) | RTI per-step minimum "
             "over runs: median / p99 (ms) | RTI step median (ms) "
             "| IPOPT solve median / p99 (ms) | RTI relaxed or failed steps | IPOPT failed "
             "steps | collision RTI / IPOPT |", "|---|---|---|---|---|---|---|---|---|"]
    for n in sorted({k[0] for k in by}):
        r, i = by.get((n, "rti")), by.get((n, "ipopt"))
        if r is None or i is None:
            continue
        yn = ("yes" if r["collided"] else "no") + " / " + ("yes" if i["collided"] else "no")
        runs = r.get("solve_ms_runs") or [r["solve_ms"]]
        p99s = sorted(x["p99"] for x in runs)
        spread = f"{p99s[0]:.1f}–{p99s[-1]:.1f}" if len(p99s) > 1 else f"{p99s[0]:.1f}"
        mn = r.get("solve_ms_step_min")
        mn = f"{mn['median']:.2f} / {mn['p99']:.2f}" if mn else "–"
        lines.append(f"| {n} | {r['solve_ms']['median']:.2f} / {r['solve_ms']['p99']:.2f} | "
                     f"{spread} | {mn} | {r['step_ms']['median']:.2f} | "
                     f"{i['solve_ms']['median']:.1f} / "
                     f"{i['solve_ms']['p99']:.0f} | {r['failures']} | {i['failures']} | {yn} |")
    lines += ["", "| scenario | backend | collided | min clearance (m) | hull clearance (m) "
              "| cross-track mean (m) | relaxed / failed steps | solve median (ms) | failing "
              "compliance checks |", "|---|---|---|---|---|---|---|---|---|"]
    for o in d["outcomes"]:
        hull = min((v["checks"]["clearance"]["value"] for v in
                    (o.get("compliance") or {"ships": {}})["ships"].values()), default=None)
        lines.append(f"| {o['scenario']} | {o['backend']} | {'yes' if o['collided'] else 'no'} "
                     f"| {min(o['min_clearance'].values()):.3f} | "
                     f"{'–' if hull is None else f'{hull:.2f}'} | {o['cross_track_mean']:.3f} | "
                     f"{o['failures']} | {o['solve_ms']['median']:.1f} | {_failing(o)} |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true", help="fewer ship counts, shorter runs")
    ap.add_argument("--out", default=str(ROOT / "bench" / "planner.json"))
    ap.add_argument("--tables", action="store_true", help="print the tables of --out and stop")
    ap.add_argument("--outcomes-only", action="store_true",
                    help="rerun the five scenarios only, keeping the timing of --out")
    ap.add_argument("--repeats", type=int, default=5,
                    help="runs of each RTI crowd (medians over them are reported)")
    ap.add_argument("--backend", choices=("rti", "ipopt"), default=None,
                    help="rerun one backend only, keeping the other's rows of --out")
    args = ap.parse_args(argv)
    if args.tables:
        print(tables(args.out))
        print()
        print(verdicts(args.out))
        return
    if args.outcomes_only:
        old = json.loads(Path(args.out).read_text())
        old["outcomes"] = outcomes(("rti", "ipopt"))
        Path(args.out).write_text(json.dumps(old, indent=1) + "\n")
        print(f"wrote {args.out}")
        return
    backends = (args.backend,) if args.backend else ("rti", "ipopt")
    counts = (0, 1, 2, 10) if args.quick else (0, 1, 2, 4, 6, 10, 20)
    duration = 30.0 if args.quick else 40.0
    print(f"# planner benchmark on {platform.machine()} ({cpu_model()}, {os.cpu_count()} "
          f"cores), N = 41, dk = 0.25 s")
    t = timing(backends, counts, duration, {"rti": args.repeats})
    o = [] if args.quick else outcomes(backends)
    if args.backend and Path(args.out).is_file():       # keep the other backend's rows
        old = json.loads(Path(args.out).read_text())
        t = [r for r in old["timing"] if r["backend"] != args.backend] + t
        o = [r for r in old["outcomes"] if r["backend"] != args.backend] + o
        order = {name: i for i, name in enumerate(CH3)}
        t.sort(key=lambda r: (r["n_o"], r["backend"] != "rti"))
        o.sort(key=lambda r: (order[r["scenario"]], r["backend"] != "rti"))
    by = {(r["n_o"], r["backend"]): r for r in t}
    ratio = None
    if (20, "rti") in by and (1, "rti") in by:
        ratio = by[(20, "rti")]["solve_ms"]["median"] / by[(1, "rti")]["solve_ms"]["median"]
        print(f"RTI median n_o=20 / n_o=1: {ratio:.2f}")
    out = {"machine": platform.machine(), "cpu": cpu_model(), "cores": os.cpu_count(),
           "python": platform.python_version(),
           "horizon": 41, "dk_s": 0.25, "timing": t, "outcomes": o,
           "rti_median_ratio_20_over_1": ratio}
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    Path(args.out).write_text(json.dumps(out, indent=1) + "\n")
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
