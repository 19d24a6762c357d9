"""Set-membership diagnosis benchmark (chapter 5): the issue's measured bars.

    .venv/bin/python benchmarks/setmembership.py [--seeds 50] [--quick]   # bench/setmembership.json

1. per-update time for p = 3 and phi = 0, 1, 2 (replaying the measurements of one
   closed-loop run of straight_fault_right through each configuration);
2. widths of the enclosure of f (natural, centred, their intersection) and of the
   splitting error (online interval vs the sampled global bound), median over a run;
3. the healthy sinusoid over many seeds: does our FPS ever empty, does it always hold
   theta = (1, 1, 1), and how often does the noise-ignoring prior art empty;
4. the straight-path fault case (theta_r = 0.2 at 20 s, MPCC planner, dt = 0.25 s)
   with phi = 1 and phi = 0, seeds 1..--fault-seeds: detection and isolation times,
   the final estimate, whether the FPS keeps the true value after the
   re-initialization, and how much the regularized and unregularized estimates vary;
   once as shipped (the planner keeps the healthy model, adapt_to_estimate: false)
   and once with the planner planning on the diagnoser's estimate.

    .venv/bin/python benchmarks/setmembership.py --fault-only --fault-seeds 5
"""

from __future__ import annotations

import argparse
import json
import platform
import time
from pathlib import Path

import numpy as np

from seaway.diagnosis.setmembership.diagnoser import SetMembershipDiagnoser, SetMembershipSettings
from seaway.scenarios.loader import build_run, load_scenario
from seaway.sim.faults import theta_at
from seaway.sim.loop import simulate
from seaway.sim.records import summarize

ROOT = Path(__file__).resolve().parents[1]


def _scenario(name: str, **update):
    sc = load_scenario(ROOT / "scenarios" / f"{name}.yaml")
    return sc.model_copy(update=update) if update else sc


def _adapting(sc, adapt: bool):
    """The scenario with the planner planning on the diagnoser's estimate or not
    (``adapt_to_estimate``; the shipped chapter-5 case does not, as chapter 5 diagnoses
    passively: an MPCC planning on a low theta_r estimate starves that thruster of
    excitation, docs/diagnosis.md)."""
    return sc.model_copy(update={"planner": sc.planner.model_copy(
        update={"adapt_to_estimate": adapt})})


def _closed_loop(sc, compare=None, keep_vertices=False):
    r = build_run(sc)
    env = sc.environment
    dg = SetMembershipDiagnoser(r.model, sc.dt, env.disturbance.bound, env.noise.bound,
                                SetMembershipSettings(phi=sc.diagnosis.phi),
                                plant_substeps=env.plant_substeps, compare=compare,
                                truth=lambda t: theta_at(r.config.faults, t),
                                keep_vertices=keep_vertices)
    res = simulate(sc.name, r.plant, r.x0, r.path, r.ships, r.controller, r.config, dg)
    return r, dg, res


def bench_timing(duration: float) -> dict:
    sc = _scenario("straight_fault_right", duration=duration)
    r, _, res = _closed_loop(sc)
    env = sc.environment
    out = {}
    for phi in (0, 1, 2):
        dg = SetMembershipDiagnoser(r.model, sc.dt, env.disturbance.bound, env.noise.bound,
                                    SetMembershipSettings(phi=phi),
                                    plant_substeps=env.plant_substeps, keep_vertices=False)
        for k in range(1, len(res.t)):
            dg.update(res.t[k], res.u[k - 1], res.y[k - 1], res.y[k])
        ms = np.array(dg.main.update_ms)
        out[f"phi{phi}"] = {"median_ms": round(float(np.median(ms)), 3),
                            "p95_ms": round(float(np.percentile(ms, 95)), 3),
                            "max_ms": round(float(ms.max()), 3),
                            "directions": int(len(dg.main.fdi.E)),
                            "median_facets": float(np.median(
                                [rec.n_facets for rec in dg.records])),
                            "median_vertices": float(np.median(
                                [rec.n_vertices for rec in dg.records]))}
        print(f"phi = {phi}: |E| = {len(dg.main.fdi.E):5d}, update median "
              f"{out[f'phi{phi}']['median_ms']:.2f} ms, p95 {out[f'phi{phi}']['p95_ms']:.2f} ms")
    return out


def bench_widths(duration: float) -> dict:
    sc = _scenario("sinusoid_healthy", duration=duration)
    r, dg, res = _closed_loop(sc)
    slabs = dg.main.slabs
    nb = slabs.n_bar
    w = {"natural": [], "centered": [], "tight": [], "residual_interval": []}
    for k in range(1, len(res.t), 5):
        y = res.y[k - 1]
        for kind in ("natural", "centered", "tight"):
            lo, hi = slabs.f_box(y, kind)
            w[kind].append(hi - lo)
        lo, hi = slabs.r_box(y, res.u[k - 1])
        w["residual_interval"].append(hi - lo)
    out = {k: np.round(np.median(v, axis=0), 6).tolist() for k, v in w.items()}
    out["input_box"] = np.round(2 * nb, 6).tolist()
    out["residual_sampled_global"] = np.round(2 * dg.model_error(1, "sampled"), 6).tolist()
    for k, v in out.items():
        print(f"width {k:24s} {v}")
    return out


def bench_healthy(seeds: int) -> dict:
    rows = []
    for seed in range(seeds):
        sc = _scenario("sinusoid_healthy", seed=seed)
        _, dg, _ = _closed_loop(sc, compare={"baseline": {"ignore_noise": True}})
        main, base = dg.engines
        rows.append({
            "seed": seed,
            "empties": len(main.fdi.episode.detections),
            "truth_always_in_fps": bool(all(rec.truth_in_fps for rec in main.fdi.records)),
            "baseline_empties": len(base.fdi.episode.detections),
            "final_lower": np.round(main.fdi.records[-1].lower, 3).tolist()})
        print(f"healthy seed {seed:3d}: ours empties {rows[-1]['empties']}, truth inside "
              f"{rows[-1]['truth_always_in_fps']}, baseline empties {rows[-1]['baseline_empties']}")
    return {"seeds": seeds,
            "false_alarm_seeds": sum(r["empties"] > 0 for r in rows),
            "truth_excluded_seeds": sum(not r["truth_always_in_fps"] for r in rows),
            "baseline_seeds_with_emptying": sum(r["baseline_empties"] > 0 for r in rows),
            "baseline_empties_median": float(np.median([r["baseline_empties"] for r in rows])),
            "runs": rows}


def _variation(est: np.ndarray) -> float | None:
    """RMS of the step-to-step change (rows = steps; the norm over columns if 2-D)."""
    if len(est) <= 2:
        return None
    d = np.diff(np.asarray(est, dtype=float), axis=0)
    return float(np.sqrt(np.mean(np.sum(d.reshape(len(d), -1) ** 2, axis=1))))


def bench_fault(seeds: list[int], adapt: bool = False) -> dict:
    """The fault case per seed: detection (phi = 1 and phi = 0), isolation, the final
    estimate, whether the FPS holds the true theta after the re-initialization, and the
    step-to-step variation of the regularized and unregularized estimates of theta_r
    (and of the whole theta) after it (whole run, and the first 10 s where the data are
    still sparse). "After it" starts at the detecting step t_D: the estimate there is
    the first one after the re-initialization (a window of one sample), so the change
    to the next one is the first post-re-initialization step and is counted."""
    rows = []
    for seed in seeds:
        sc = _adapting(_scenario("straight_fault_right", seed=seed), adapt)
        fault = sc.faults[0]
        truth = fault.effectiveness
        r, dg, res = _closed_loop(sc, compare={"phi0": {"phi": 0}})
        s = summarize(res)
        row: dict = {"seed": seed, "fault_time": fault.time, "collided": s["collided"]}
        for eng in dg.engines:
            ep = eng.fdi.episode
            recs = eng.fdi.records
            t = np.array([rec.t for rec in recs])
            after = t >= (ep.detected_at if ep.detected_at is not None else np.inf)
            first = after & (t <= (ep.detected_at or 0.0) + 10.0)
            est_all = np.array([rec.estimate for rec in recs])
            unreg_all = np.array([rec.estimate_unreg for rec in recs])
            est, unreg = est_all[:, 1], unreg_all[:, 1]
            truth_in = [rec.truth_in_fps for rec, a in zip(recs, after, strict=True) if a]
            row[eng.name] = {
                "detected_at": ep.detected_at,
                "delay_s": None if ep.detected_at is None else
                round(ep.detected_at - fault.time, 6),
                "false_alarms": sum(d < fault.time for d in ep.detections),
                "isolated_as": None if ep.isolated_index is None else
                ("left", "right", "bow")[ep.isolated_index],
                "isolated_at": ep.isolated_at,
                "final_estimate": np.round(recs[-1].estimate, 4).tolist(),
                "final_estimate_unreg": np.round(recs[-1].estimate_unreg, 4).tolist(),
                "final_error_r": round(abs(float(est[-1]) - truth), 4),
                "final_bounds_r": [round(float(recs[-1].lower[1]), 4),
                                   round(float(recs[-1].upper[1]), 4)],
                "truth_in_fps_after_reinit": bool(all(truth_in)) if truth_in else None,
                "step_change_rms_reg": _variation(est[after]),
                "step_change_rms_unreg": _variation(unreg[after]),
                "first10s_rms_reg": _variation(est[first]),
                "first10s_rms_unreg": _variation(unreg[first]),
                "step_change_rms_theta_reg": _variation(est_all[after]),
                "step_change_rms_theta_unreg": _variation(unreg_all[after]),
                "median_update_ms": float(np.median(eng.update_ms))}
        rows.append(row)
        m = row["main"]
        print(f"fault seed {seed} ({'adaptive' if adapt else 'passive'} planner): detected "
              f"{m['detected_at']} (phi0 {row['phi0']['detected_at']}), isolated "
              f"{m['isolated_as']} at {m['isolated_at']}, est_r {m['final_estimate'][1]}, "
              f"bounds_r {m['final_bounds_r']}, truth in FPS {m['truth_in_fps_after_reinit']}, "
              f"variation reg/unreg {m['step_change_rms_reg']:.4f}/"
              f"{m['step_change_rms_unreg']:.4f}, first 10 s {m['first10s_rms_reg']:.4f}/"
              f"{m['first10s_rms_unreg']:.4f}, whole theta "
              f"{m['step_change_rms_theta_reg']:.4f}/{m['step_change_rms_theta_unreg']:.4f}"
              if m["detected_at"] is not None else
              f"fault seed {seed}: not detected")
    return {"adapt_to_estimate": adapt, "runs": rows}


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--seeds", type=int, default=50, help="healthy-case seeds")
    ap.add_argument("--fault-seeds", type=int, default=5)
    ap.add_argument("--quick", action="store_true", help="a few seeds, short runs")
    ap.add_argument("--out", default=str(ROOT / "bench" / "setmembership.json"))
    ap.add_argument("--fault-only", action="store_true",
                    help="only the fault case, adaptive and passive planner (no file)")
    args = ap.parse_args(argv)
    if args.fault_only:
        seeds = list(range(1, args.fault_seeds + 1))
        print(json.dumps({"passive": bench_fault(seeds),
                          "adaptive": bench_fault(seeds, adapt=True)}, indent=1))
        return
    seeds = 3 if args.quick else args.seeds
    t0 = time.perf_counter()
    print("## set-membership diagnosis (chapter 5)")
    result = {"machine": f"{platform.machine()} {platform.processor()}",
              "python": platform.python_version(),
              "timing": bench_timing(30.0 if args.quick else 60.0),
              "widths": bench_widths(20.0),
              "healthy": bench_healthy(seeds),
              "fault": bench_fault(list(range(1, 2 if args.quick else args.fault_seeds + 1))),
              "fault_adaptive_planner": bench_fault(
                  list(range(1, 2 if args.quick else args.fault_seeds + 1)), adapt=True)}
    result["wall_s"] = round(time.perf_counter() - t0, 1)
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(result, indent=2) + "\n")
    print(f"wrote {out} ({result['wall_s']} s)")


if __name__ == "__main__":
    main()
