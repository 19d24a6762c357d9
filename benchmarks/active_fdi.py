"""Active FDI benchmark (chapter 4): the fault matrix and a healthy campaign.

    .venv/bin/python benchmarks/active_fdi.py [--quick] [--jobs 2]   # bench/active_fdi.json

Fault matrix: each thruster (left, right, bow) x effectiveness (0, 0.2, 0.5) x two fault
times, on the section 4.4 scenario (scenarios/active_fdi_crossing.yaml: the ASV gives
way in a starboard crossing, force disturbance and chapter-5 noise on). Reported per
case: detection and isolation delays after the fault, the verdict, collision and
compliance. Healthy campaign: the same scenario without a fault over many seeds
(noise and disturbance drawn from their bounds' distributions): false alarms and the
healthy inequality (4.16), max_k |eps_i| / eps_bar_i per run (< 1 holds it).
"""

from __future__ import annotations

import argparse
import json
import platform
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np
import yaml

ROOT = Path(__file__).resolve().parents[1]
SCENARIO = ROOT / "scenarios" / "active_fdi_crossing.yaml"
STATES = ("x", "y", "psi", "u", "v", "r")


def _one(case: dict) -> dict:
    from seaway.scenarios.loader import build_run, validate_mapping
    from seaway.sim.loop import simulate
    from seaway.sim.records import summarize

    raw = yaml.safe_load(SCENARIO.read_text())
    raw["seed"] = case["seed"]
    raw["faults"] = ([] if case["thruster"] is None else
                     [{"thruster": case["thruster"], "effectiveness": case["effectiveness"],
                       "time": case["time"]}])
    sc = validate_mapping(raw, str(SCENARIO), base_dir=SCENARIO.parent)
    run = build_run(sc, base_dir=SCENARIO.parent)
    t0 = time.perf_counter()
    res = simulate(sc.name, run.plant, run.x0, run.path, run.ships, run.controller,
                   run.config, run.diagnoser)
    wall = time.perf_counter() - t0
    s = summarize(res)
    ratio = max(float(np.nanmax(res.logs[f"diag_eps_{n}"] / res.logs[f"diag_epsbar_{n}"]))
                for n in STATES)
    out = {**case, "collided": s["collided"], "compliance": s["compliance"]["passed"],
           "false_alarms": s["false_alarms"], "wall_s": round(wall, 2),
           "max_residual_over_threshold": round(ratio, 4)}
    if s["faults"]:
        f = s["faults"][0]
        det, iso = f["detected_at"], f["isolated_at"]
        out |= {"detected_after_s": None if det is None else round(det - case["time"], 3),
                "isolated_as": f["isolated_as"],
                "isolated_after_s": None if iso is None else round(iso - case["time"], 3)}
    return out


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true", help="right fault only, 8 healthy seeds")
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--out", default=str(ROOT / "bench" / "active_fdi.json"))
    args = ap.parse_args(argv)
    thrusters = ("right",) if args.quick else ("left", "right", "bow")
    faults = [{"thruster": th, "effectiveness": eta, "time": tf, "seed": 1}
              for th in thrusters for eta in (0.0, 0.2, 0.5) for tf in (7.0, 12.0)]
    healthy = [{"thruster": None, "effectiveness": None, "time": None, "seed": s}
               for s in range(8 if args.quick else 50)]
    print(f"# active FDI benchmark on {platform.machine()}, {len(faults)} fault cases, "
          f"{len(healthy)} healthy runs, {args.jobs} processes")
    with ProcessPoolExecutor(args.jobs) as pool:
        rows = list(pool.map(_one, faults + healthy))
    frows, hrows = rows[:len(faults)], rows[len(faults):]
    print(f"{'thruster':8s} {'eta':>4s} {'t_f':>5s} {'detect +s':>9s} {'isolated':>9s} "
          f"{'isolate +s':>10s} {'ok':>3s} {'collided':>8s} {'rules':>5s}")
    for r in frows:
        ok = r.get("isolated_as") == r["thruster"]
        det = "-" if r.get("detected_after_s") is None else f"{r['detected_after_s']:.2f}"
        iso = "-" if r.get("isolated_after_s") is None else f"{r['isolated_after_s']:.2f}"
        print(f"{r['thruster']:8s} {r['effectiveness']:4.1f} {r['time']:5.1f} {det:>9s} "
              f"{r.get('isolated_as') or '-':>9s} {iso:>10s} {'yes' if ok else 'NO':>3s} "
              f"{'yes' if r['collided'] else 'no':>8s} {'pass' if r['compliance'] else 'FAIL':>5s}")
    detected = [r for r in frows if r.get("detected_after_s") is not None]
    wrong = [r for r in detected if r.get("isolated_as") != r["thruster"]]
    fa = sum(r["false_alarms"] for r in hrows)
    worst = max(r["max_residual_over_threshold"] for r in hrows)
    print(f"detected {len(detected)}/{len(frows)}; detected but not isolated to the failed "
          f"thruster: {len(wrong)}")
    print(f"healthy runs: {len(hrows)}, false alarms {fa}, largest |eps|/eps_bar {worst:.3f}")
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    Path(args.out).write_text(json.dumps({
        "machine": f"{platform.machine()} {platform.processor() or 'cpu'}",
        "python": platform.python_version(), "scenario": str(SCENARIO.relative_to(ROOT)),
        "faults": frows, "healthy": hrows,
        "summary": {"detected": len(detected), "cases": len(frows),
                    "misisolated": len(wrong), "healthy_runs": len(hrows),
                    "false_alarms": fa, "max_residual_over_threshold": worst}}, indent=1))
    print("wrote", args.out)


if __name__ == "__main__":
    main()
