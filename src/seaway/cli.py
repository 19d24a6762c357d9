"""The ``seaway`` command.

    seaway run SCENARIO.yaml --out DIR [--animate] [--no-plots]
    seaway validate SCENARIO.yaml [...]
    seaway campaign SPEC.yaml --out DIR [--jobs N] [--scheduler ADDRESS]
    seaway report DIR
    seaway design [--grid N] [--disturbance d1,...,d6] [--force] [--out FILE]

Exit codes: 0 for a completed run (a collision is a result, not an error),
2 for bad input, with one line on stderr naming the file and the field.
"""

from __future__ import annotations

import argparse
import logging
import sys
from pathlib import Path

from seaway import __version__
from seaway.scenarios.loader import ScenarioError, build_run, load_scenario

log = logging.getLogger("seaway")


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="seaway", description="COLREGs-compliant, fault-tolerant "
                                "motion planning for autonomous surface vessels.")
    p.add_argument("--version", action="version", version=f"seaway {__version__}")
    sub = p.add_subparsers(dest="command", required=True)
    r = sub.add_parser("run", help="run one closed-loop scenario")
    r.add_argument("scenario", help="scenario YAML file")
    r.add_argument("--out", required=True, help="output folder (created if missing)")
    r.add_argument("--animate", action="store_true", help="also write an animation")
    r.add_argument("--animation-format", choices=("gif", "mp4"), default="gif")
    r.add_argument("--no-plots", action="store_true", help="write only summary and trajectory")
    r.add_argument("--seed", type=int, default=None, help="override the scenario's seed")
    r.add_argument("--planner", choices=("los", "mpcc"), default=None,
                   help="override the scenario's planner (with its default settings)")
    r.add_argument("--backend", choices=("ipopt", "rti"), default=None,
                   help="override the MPCC backend")
    r.add_argument("--quiet", action="store_true", help="no progress bar, no report line")
    v = sub.add_parser("validate", help="check scenario files without running them")
    v.add_argument("scenarios", nargs="+")
    c = sub.add_parser("campaign", help="run a campaign spec (scenario sets x planners x "
                       "diagnosers x seeds) into Parquet results")
    c.add_argument("spec", help="campaign spec YAML file (docs/campaigns.md)")
    c.add_argument("--out", required=True, help="results folder (created; reused to resume)")
    c.add_argument("--jobs", type=int, default=None,
                   help="local worker processes (default: CPU count; 1 runs in this process)")
    c.add_argument("--scheduler", default=None,
                   help="run on a Dask distributed scheduler at this address instead")
    c.add_argument("--retry-errors", action="store_true",
                   help="also rerun runs whose earlier attempt recorded an error")
    c.add_argument("--quiet", action="store_true", help="no progress bar")
    rp = sub.add_parser("report", help="write a Markdown and HTML report of campaign results")
    rp.add_argument("folder", help="results folder written by `seaway campaign`")
    d = sub.add_parser("design", help="offline tube design of the contingency RAMPC "
                       "(chapter 6, Algorithm 6), cached")
    d.add_argument("--vessel", default="cybership2", help="vessel parameter set")
    d.add_argument("--dt", type=float, default=0.25, help="sampling period, s")
    d.add_argument("--grid", type=int, default=40, help="Latin-hypercube grid points")
    d.add_argument("--disturbance", default=None,
                   help="six per-sample disturbance bounds x,y,psi,u,v,r (default: chapter 5)")
    d.add_argument("--noise", default=None, help="six noise bounds (default: chapter 5)")
    d.add_argument("--force", action="store_true", help="recompute even if cached")
    d.add_argument("--out", default=None, help="also write the design JSON here")
    d.add_argument("--quiet", action="store_true", help="no progress bar")
    return p


def _bounds(text: str | None, name: str) -> tuple[float, ...] | None:
    if text is None:
        return None
    try:
        vals = tuple(float(v) for v in text.split(","))
    except ValueError:
        raise ScenarioError("<command line>", name, f"--{name} needs six numbers, "
                            f"comma-separated, not {text!r}") from None
    if len(vals) != 6 or min(vals) < 0:
        raise ScenarioError("<command line>", name, f"--{name} needs six non-negative "
                            f"numbers (x, y, psi, u, v, r), not {text!r}")
    return vals


def _design(args: argparse.Namespace) -> int:
    import json

    from seaway.planning.rampc.design import DesignSettings, design_path, load_or_design
    from seaway.vessel.model import VesselModel
    from seaway.vessel.params import load_vessel

    kw: dict = {"dt_s": args.dt, "grid_points": args.grid}
    for name in ("disturbance", "noise"):
        v = _bounds(getattr(args, name), name)
        if v is not None:
            kw[name] = v
    try:
        settings = DesignSettings(**kw)
        model = VesselModel(load_vessel(args.vessel))
    except (ValueError, FileNotFoundError) as exc:
        raise ScenarioError("<command line>", "design", str(exc)) from None
    d = load_or_design(model, settings, force=args.force, progress=not args.quiet)
    force_rows = [i for i, n in enumerate(d.row_names) if n.startswith("force")]
    print(f"rho {d.rho:.4f} (smallest feasible {d.rho_min:.4f}); contraction on the grid "
          f"{d.grid_contraction:.4f}, on {settings.validation_points} fresh samples "
          f"{d.validation_contraction:.4f}")
    print(f"d_bar {d.d_bar:.3f}, n_bar {d.n_bar:.3f}, c_B {d.c_B:.3f}, L_B {d.L_B:.3f}, "
          f"max ||G||_P {d.G_max:.3f}, delta_bar {d.delta_bar:.3f}")
    print(f"eps_o {d.eps_o:.4f} m, eps_psi {d.eps_psi:.4f} rad, eps_s (per unit range) "
          f"velocities {d.eps_s[:6].max():.4f}, forces {d.eps_s[force_rows].max():.4f}")
    print(f"worst force-row tightening after N = {settings.horizon} steps of disturbance: "
          f"{d.merit:.2f} of its range")
    print(f"design: {design_path(model, settings)}")
    if args.out:
        Path(args.out).write_text(json.dumps(d.to_json(), indent=1))
        print(f"wrote {args.out}")
    return 0


def _run(args: argparse.Namespace) -> int:
    sc = load_scenario(args.scenario)
    overrides: dict = {}
    if args.seed is not None:
        if args.seed < 0:
            raise ScenarioError(args.scenario, "seed", "--seed must be non-negative")
        overrides["seed"] = args.seed
    if args.planner is not None and args.planner != sc.planner.type:
        overrides["planner"] = {"type": args.planner}
    if args.backend is not None:
        planner = overrides.get("planner") or sc.planner.model_dump(mode="json")
        if planner["type"] != "mpcc":
            raise ScenarioError(args.scenario, "planner", "--backend needs the mpcc planner")
        overrides["planner"] = {**planner, "backend": args.backend}
    if overrides:
        from seaway.scenarios.loader import validate_mapping

        sc = validate_mapping({**sc.model_dump(mode="json"), **overrides}, args.scenario,
                              base_dir=Path(args.scenario).parent)
    try:
        run = build_run(sc, base_dir=Path(args.scenario).parent)
    except ValueError as exc:       # anything the schema could not see
        raise ScenarioError(args.scenario, "", " ".join(str(exc).split())) from None
    out = Path(args.out)
    if out.exists() and not out.is_dir():
        raise ScenarioError(args.scenario, "", f"--out {out} exists and is not a folder")

    from seaway.sim.loop import simulate
    from seaway.sim.records import summarize, write_summary, write_trajectory

    progress = not args.quiet and sys.stderr.isatty()
    result = simulate(sc.name, run.plant, run.x0, run.path, run.ships, run.controller,
                      run.config, run.diagnoser, progress=progress)
    out.mkdir(parents=True, exist_ok=True)
    summary = summarize(result, scenario_file=str(args.scenario))
    from seaway.planning.rampc.validation import constraint_entry, summary_entry

    if (tubes := summary_entry(run.controller, result)) is not None:   # chapter 6
        summary["tube_checks"] = tubes
    summary["constraint_checks"] = constraint_entry(run.controller, result)
    write_summary(summary, out / "summary.json")
    write_trajectory(result, out / "trajectory.csv")
    written = ["summary.json", "trajectory.csv"]
    if not args.no_plots:
        from seaway.viz.plots import plot_run

        written += [p.name for p in plot_run(result, out)]
        from seaway.viz import active_fdi, rampc, setmembership

        for mod in (active_fdi, setmembership):        # each: [] for other diagnosers
            written += [p.name for p in mod.plot_diagnosis(run.diagnoser, result, out)]
        written += [p.name for p in rampc.plot_rampc(run.controller, result, out)]
    if args.animate:
        from seaway.viz.animate import animate_run

        written.append(animate_run(result, out / f"animation.{args.animation_format}").name)
    if not args.quiet:
        coll = "collision" if summary["collided"] else "no collision"
        goal = "goal reached" if summary["reached_goal"] else "goal not reached"
        print(f"{sc.name}: {summary['simulated_s']:.1f} s simulated in "
              f"{summary['wall_time_s']:.2f} s, {coll}, {goal}; wrote {', '.join(written)} "
              f"to {out}")
    return 0


def _campaign(args: argparse.Namespace) -> int:
    import os

    from seaway.campaign import SpecError, run_campaign
    from seaway.campaign.runner import SchedulerError

    jobs = args.jobs if args.jobs is not None else (os.cpu_count() or 1)
    if jobs < 1:
        print(f"{args.spec}: --jobs must be at least 1", file=sys.stderr)
        return 2
    out = Path(args.out)
    if out.exists() and not out.is_dir():
        print(f"{args.spec}: --out {out} exists and is not a folder", file=sys.stderr)
        return 2
    try:
        res = run_campaign(args.spec, out, jobs=jobs, scheduler=args.scheduler,
                           progress=not args.quiet and sys.stderr.isatty(),
                           retry_errors=args.retry_errors)
    except SpecError as exc:
        print(str(exc), file=sys.stderr)
        return 2
    except SchedulerError as exc:
        print(f"{args.spec}: --scheduler: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        from seaway.campaign.store import ResultStore

        kept = len(ResultStore(out).done())
        print(f"interrupted: {kept} finished runs kept in {out}; run the same command to "
              "resume", file=sys.stderr)
        return 130
    print(f"{res.total} runs: {res.executed} run now, {res.skipped} already done, "
          f"{res.errors} with an error; {res.wall_s:.1f} s. Results in {res.runs_path} and "
          f"{res.ships_path}; `seaway report {out}` writes the report.")
    return 0


def _report(args: argparse.Namespace) -> int:
    from seaway.campaign.report import headline, load_results, write_report

    try:
        md, page = write_report(args.folder)
    except FileNotFoundError as exc:
        print(str(exc), file=sys.stderr)
        return 2
    print("\n".join(headline(*load_results(args.folder))))
    print(f"wrote {md} and {page} (figures in {md.parent / 'figures'})")
    return 0


def _validate(args: argparse.Namespace) -> int:
    bad = 0
    for f in args.scenarios:
        try:
            sc = load_scenario(f)
            n = len(sc.obstacles)
            print(f"{f}: ok ({sc.name}, {n} ship{'' if n == 1 else 's'}, {sc.duration:g} s)")
        except ScenarioError as exc:
            print(str(exc), file=sys.stderr)
            bad += 1
    return 2 if bad else 0


def main(argv: list[str] | None = None) -> int:
    logging.basicConfig(level=logging.WARNING, format="%(levelname)s %(name)s: %(message)s")
    args = _parser().parse_args(argv)
    try:
        if args.command == "run":
            return _run(args)
        if args.command == "design":
            return _design(args)
        if args.command in ("campaign", "report"):
            return _campaign(args) if args.command == "campaign" else _report(args)
        return _validate(args)
    except ScenarioError as exc:
        print(str(exc), file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
