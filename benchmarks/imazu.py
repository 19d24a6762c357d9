"""The 22 Imazu problems with a planner: collisions and compliance per problem.

    .venv/bin/python benchmarks/imazu.py [--planner rti|ipopt|los] [--jobs 2]
                                        # writes bench/imazu_<planner>.json
"""

from __future__ import annotations

import argparse
import json
import platform
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _one(args: tuple[int, str]) -> dict:
    from seaway.scenarios.imazu import imazu_problem
    from seaway.scenarios.loader import build_run, validate_mapping
    from seaway.sim.loop import simulate
    from seaway.sim.records import summarize

    case, planner = args
    spec = {"type": "los"} if planner == "los" else {"type": "mpcc", "backend": planner}
    sc = validate_mapping(imazu_problem(case, planner=spec), f"imazu_{case:02d}")
    r = build_run(sc)
    t0 = time.perf_counter()
    res = simulate(sc.name, r.plant, r.x0, r.path, r.ships, r.controller, r.config)
    s = summarize(res)
    failing = [f"{ship} {key}" for ship, v in s["compliance"]["ships"].items()
               for key, c in v["checks"].items() if c["passed"] is False]
    return {"case": case, "planner": planner, "collided": s["collided"],
            "collisions": s["collisions"], "reached_goal": s["reached_goal"],
            "roles": s["roles"], "compliance_passed": s["compliance"]["passed"],
            "failing_checks": failing, "solver_failures": s.get("solver_failures"),
            "min_clearance": s["min_clearance"], "cross_track_mean": s["cross_track_error"]["mean"],
            "wall_s": round(time.perf_counter() - t0, 2)}


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--planner", default="rti", choices=("rti", "ipopt", "los"))
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--out", default=None)
    args = ap.parse_args(argv)
    from seaway.scenarios.imazu import IMAZU_CASES

    with ProcessPoolExecutor(args.jobs) as pool:
        rows = list(pool.map(_one, [(c, args.planner) for c in IMAZU_CASES]))
    print(f"# Imazu problems, planner {args.planner}, on {platform.machine()}")
    print(f"{'case':>4s} {'collided':>8s} {'rules':>5s}  failing checks")
    for r in rows:
        print(f"{r['case']:4d} {'YES' if r['collided'] else 'no':>8s} "
              f"{'pass' if r['compliance_passed'] else 'FAIL':>5s}  "
              f"{'; '.join(r['failing_checks']) or '-'}")
    n_coll = sum(r["collided"] for r in rows)
    n_pass = sum(r["compliance_passed"] for r in rows)
    print(f"{len(rows)} problems: {n_coll} with a collision, {n_pass} passing every check")
    out = Path(args.out or ROOT / "bench" / f"imazu_{args.planner}.json")
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps({"machine": platform.machine(), "python": platform.python_version(),
                               "planner": args.planner, "rows": rows}, indent=1) + "\n")
    print("wrote", out)


if __name__ == "__main__":
    main()
