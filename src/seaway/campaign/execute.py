"""One campaign run, executed where a worker picks it up (process pool or Dask).

``execute_run`` never raises for a failure inside the run: the failure becomes the
row's ``error`` (and ``traceback``), so a campaign goes on.
"""

from __future__ import annotations

import json
import time
import traceback
from pathlib import Path
from typing import Any

from seaway import __version__
from seaway.campaign.scoring import score_run, transit_scores
from seaway.planning.rampc.validation import constraint_entry, summary_entry
from seaway.scenarios.loader import build_run, validate_mapping
from seaway.sim.loop import simulate
from seaway.sim.records import summarize

# labels copied from the run into its rows
LABELS = ("key", "index", "campaign", "set", "set_kind", "source", "generator_seed",
          "imazu_case", "planner_name", "diagnoser_name", "planner_spec", "diagnosis_spec",
          "seed", "scenario", "scenario_hash")


def flatten(d: dict[str, Any], prefix: str = "") -> dict[str, Any]:
    """Nested dictionaries to dotted keys; lists become JSON text."""
    out: dict[str, Any] = {}
    for k, v in d.items():
        key = f"{prefix}{k}"
        if isinstance(v, dict):
            out.update(flatten(v, key + "."))
        elif isinstance(v, list | tuple):
            out[key] = json.dumps(v)
        else:
            out[key] = v
    return out


def labels(run: dict[str, Any]) -> dict[str, Any]:
    return {k: run.get(k) for k in LABELS}


def error_result(run: dict[str, Any], error: str, tb: str = "") -> dict[str, Any]:
    """The result of a run that did not produce a summary."""
    row = {**labels(run), "error": error, "traceback": tb, "seaway_version": __version__,
           "spec_entry": json.dumps(run["mapping"], sort_keys=True)}
    return {"run": row, "ships": []}


def execute_run(run: dict[str, Any]) -> dict[str, Any]:
    """Build, simulate, summarize and score one run: {"run": row, "ships": [rows]}."""
    t0 = time.perf_counter()
    try:
        base = run.get("base_dir")
        sc = validate_mapping(run["mapping"], run.get("label", "<run>"), base_dir=base)
        built = build_run(sc, base_dir=Path(base) if base else None)
        result = simulate(sc.name, built.plant, built.x0, built.path, built.ships,
                          built.controller, built.config, built.diagnoser)
        summary = summarize(result, scenario_file=run.get("source"))
        if (tubes := summary_entry(built.controller, result)) is not None:   # chapter 6
            summary["tube_checks"] = tubes
        summary["constraint_checks"] = constraint_entry(built.controller, result)
        scores, ships = score_run(result, summary, run.get("ship_plans"))
        scores.update(transit_scores(summary, float(built.path.length),
                                     sc.ego.reference_speed, sc.ego.goal_radius))
    except Exception as exc:   # noqa: BLE001 -- a failed run is a result of the campaign
        out = error_result(run, f"{type(exc).__name__}: {' '.join(str(exc).split())}",
                           traceback.format_exc(limit=8))
        out["run"]["worker_wall_s"] = round(time.perf_counter() - t0, 3)
        return out
    lab = labels(run)
    row = {**lab, **flatten(summary), **{f"score.{k}": v for k, v in scores.items()},
           "seaway_version": __version__, "error": None, "traceback": None,
           "spec_entry": json.dumps(run["mapping"], sort_keys=True),
           "worker_wall_s": round(time.perf_counter() - t0, 3)}
    ship_rows = [{"key": run["key"], "set": run["set"], "planner_name": run["planner_name"],
                  "diagnoser_name": run["diagnoser_name"], "scenario": sc.name,
                  "imazu_case": run.get("imazu_case"), "n_ships": scores["n_ships"], **s}
                 for s in ships]
    return {"run": row, "ships": ship_rows}
