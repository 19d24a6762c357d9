"""Contingency RAMPC benchmark: closed-loop solve times of problem (6.7) per number of
ships and backend, with a thruster lost mid-run and the set-membership diagnosis on.

    .venv/bin/python benchmarks/rampc.py [--quick] [--backend rti]   # bench/rampc.json

The ships are those of the chapter-3 crowd benchmark (benchmarks/planner.py), the
disturbance and noise those of the chapter-6 campaign (benchmarks/validation_ch6.py),
horizon N = 16 at dk = 0.25 s; the left azimuth fails at 30 s. Times are the backend's
solve time per step over the whole closed-loop run, never isolated solves.
"""

from __future__ import annotations

import argparse
import json
import platform
import sys
import time
from pathlib import Path

import numpy as np

from seaway.scenarios.loader import build_run, validate_mapping
from seaway.sim.loop import simulate

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "benchmarks"))

from planner import MEET_SPACING_S, _stats, crowd_scenario  # noqa: E402
from validation_ch6 import BOUND, NOISE, RAMPC_HORIZON  # noqa: E402

#: the chapter-6 bar: median at n_o = 4 for the real-time backend (issue 6)
BAR_MS = 25.0


def rampc_scenario(n_ships: int, backend: str, duration: float) -> dict:
    raw = crowd_scenario(n_ships, "rti", duration)
    raw["name"] = f"rampc_crowd_{n_ships}"
    raw["planner"] = {"type": "rampc", "backend": backend, "horizon": RAMPC_HORIZON,
                      "fault_force_N": 2.0, "max_ships": max(4, n_ships)}
    raw["environment"] = {
        "disturbance": {"distribution": "uniform", "enters": "state", "bound": BOUND},
        "noise": {"distribution": "uniform", "bound": NOISE}}
    raw["faults"] = [{"thruster": "left", "effectiveness": 0.0, "time": 30.0}]
    raw["diagnosis"] = {"type": "set_membership", "phi": 1}
    return raw


def run(n_ships: int, backend: str, duration: float) -> dict:
    from seaway.planning.rampc.validation import tube_checks

    sc = validate_mapping(rampc_scenario(n_ships, backend, duration), "<rampc bench>")
    r = build_run(sc)
    r.controller.prob                                  # noqa: B018 (designs, problem)
    t0 = time.perf_counter()
    res = simulate(sc.name, r.plant, r.x0, r.path, r.ships, r.controller, r.config,
                   r.diagnoser)
    wall = time.perf_counter() - t0
    checks = tube_checks(res, r.controller.designs)
    return {"n_o": n_ships, "backend": backend, "steps": len(res.t),
            "solve_ms": _stats(res.logs["solve_ms"]),
            "iterations_median": float(np.median(res.logs["iterations"])),
            "failures": int(sum(s not in ("ok", "relaxed") for s in res.status)),
            "relaxed": int(sum(s == "relaxed" for s in res.status)),
            "collided": bool(res.collisions), "wall_s": round(wall, 2),
            "tube_violations": int(sum(len(c.violations) for c in checks.values())),
            "tube_steps": int(sum(c.steps for c in checks.values()))}


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true", help="n_o = 0 and 4 only, shorter runs")
    ap.add_argument("--backend", choices=("rti", "ipopt"), action="append",
                    help="backends to time (default: rti; ipopt takes about 1 s per step)")
    ap.add_argument("--out", default=str(ROOT / "bench" / "rampc.json"))
    args = ap.parse_args(argv)
    backends = tuple(args.backend or ("rti",))
    counts = (0, 4) if args.quick else (0, 1, 2, 4)
    duration = 40.0 if args.quick else 50.0
    print(f"# contingency RAMPC benchmark on {platform.machine()} "
          f"({platform.processor() or 'cpu'}), N = {RAMPC_HORIZON}, dk = 0.25 s, "
          "left azimuth lost at 30 s")
    rows = []
    for n in counts:
        for b in backends:
            row = run(n, b, duration + MEET_SPACING_S * n)
            rows.append(row)
            s = row["solve_ms"]
            print(f"n_o={n:2d} {b:5s} solve median {s['median']:8.2f} p95 {s['p95']:8.2f} "
                  f"p99 {s['p99']:8.2f} max {s['max']:8.2f} ms | failed {row['failures']:3d} "
                  f"relaxed {row['relaxed']:3d} "
                  f"of {row['steps']} | tube violations {row['tube_violations']} of "
                  f"{row['tube_steps']} | collided {row['collided']}", flush=True)
    by = {(r["n_o"], r["backend"]): r for r in rows}
    if (4, "rti") in by:
        med = by[(4, "rti")]["solve_ms"]["median"]
        print(f"RTI median at n_o = 4: {med:.2f} ms (bar {BAR_MS:.0f} ms): "
              f"{'met' if med <= BAR_MS else 'NOT met'}")
    out = {"machine": platform.machine(), "python": platform.python_version(),
           "horizon": RAMPC_HORIZON, "dk_s": 0.25, "bar_ms": BAR_MS, "timing": rows}
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    Path(args.out).write_text(json.dumps(out, indent=1) + "\n")
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
