import json

import pyarrow.parquet as pq
import pytest
import yaml

import seaway.campaign.execute as execute_mod
import seaway.campaign.runner as runner_mod
from seaway.campaign import parse_spec, run_campaign
from seaway.campaign.store import ResultStore, is_timing
from seaway.cli import main


class Interrupted(BaseException):
    """Stands in for Ctrl-C (pytest treats a real KeyboardInterrupt as its own)."""


def _rows(out):
    return pq.read_table(out / "runs.parquet").to_pylist()


def test_rows_hold_the_flattened_summary_spec_and_version(tmp_path, spec_factory):
    spec = parse_spec(spec_factory(count=3))
    res = run_campaign(spec, tmp_path, jobs=1)
    assert (res.total, res.executed, res.skipped, res.errors) == (3, 3, 0, 0)
    rows = _rows(tmp_path)
    assert len(rows) == 3 and [r["index"] for r in rows] == [0, 1, 2]
    r = rows[0]
    for col in ("key", "scenario_hash", "seed", "seaway_version", "planner_name",
                "spec_entry", "collided", "min_distance.OV1", "cross_track_error.max",
                "solve_time_ms.p95", "compliance.passed", "score.time_lost_s",
                "score.n_ships", "score.transit_time_s"):
        assert col in r, col
    assert r["error"] is None and r["seaway_version"] == "0.1.0"
    assert json.loads(r["spec_entry"])["planner"] == {"type": "los"}
    ships = pq.read_table(tmp_path / "ships.parquet").to_pylist()
    assert len(ships) == sum(x["score.n_ships"] for x in rows)
    assert {s["key"] for s in ships} == {x["key"] for x in rows}
    # the LOS baseline does not avoid: a collision is scored with its cause
    hit = [s for s in ships if s["collided"]]
    assert hit and all(s["collision_cause"] == "no_avoidance" for s in hit)
    assert all(s["clearance"] is False for s in hit)


def test_resume_runs_only_what_is_missing(tmp_path, spec_factory, monkeypatch):
    spec = parse_spec(spec_factory(count=5))
    calls = []
    real = execute_mod.execute_run

    def counting(run):
        calls.append(run["key"])
        if len(calls) == 3:
            raise Interrupted                 # the campaign is interrupted mid-way
        return real(run)

    monkeypatch.setattr(runner_mod, "execute_run", counting)
    with pytest.raises(Interrupted):
        run_campaign(spec, tmp_path, jobs=1, flush_every=1)
    first = [r["key"] for r in _rows(tmp_path)]
    assert first == calls[:2]                      # finished runs were kept
    calls.clear()

    def recording(run):
        calls.append(run["key"])
        return real(run)

    monkeypatch.setattr(runner_mod, "execute_run", recording)
    res = run_campaign(spec, tmp_path, jobs=1)
    assert res.skipped == 2 and res.executed == 3
    assert not set(calls) & set(first)             # nothing finished was rerun
    assert len(_rows(tmp_path)) == 5
    calls.clear()
    res = run_campaign(spec, tmp_path, jobs=1)
    assert (res.executed, res.skipped) == (0, 5) and calls == []
    assert not list((tmp_path / "parts").glob("*.parquet"))


def test_a_failing_run_is_recorded_and_the_campaign_goes_on(tmp_path, spec_factory,
                                                            monkeypatch):
    spec = parse_spec(spec_factory(count=3))
    real = execute_mod.simulate

    def flaky(name, *a, **k):
        if name == "random_8":
            raise RuntimeError("solver exploded\nsecond line")
        return real(name, *a, **k)

    monkeypatch.setattr(execute_mod, "simulate", flaky)
    res = run_campaign(spec, tmp_path, jobs=1)
    assert (res.executed, res.errors) == (3, 1)
    rows = {r["scenario"]: r for r in _rows(tmp_path)}
    assert rows["random_8"]["error"] == "RuntimeError: solver exploded second line"
    assert "Traceback" in rows["random_8"]["traceback"]
    assert rows["random_7"]["error"] is None and rows["random_9"]["error"] is None
    # errors count as done unless retried
    monkeypatch.setattr(execute_mod, "simulate", real)
    assert run_campaign(spec, tmp_path, jobs=1).executed == 0
    res = run_campaign(spec, tmp_path, jobs=1, retry_errors=True)
    assert res.executed == 1 and res.errors == 0
    rows = {r["scenario"]: r for r in _rows(tmp_path)}
    assert len(rows) == 3 and rows["random_8"]["error"] is None
    ships = pq.read_table(tmp_path / "ships.parquet").to_pylist()
    assert {s["scenario"] for s in ships} == {"random_7", "random_8", "random_9"}


def _comparable(rows):
    return sorted(({k: v for k, v in r.items() if not is_timing(k)} for r in rows),
                  key=lambda r: (r["key"], r.get("ship", "")))


def test_in_process_pool_and_dask_local_cluster_give_the_same_rows(tmp_path, spec_factory):
    """The same spec gives the same Parquet rows (timings aside) in this process, on the
    local process pool and on a Dask LocalCluster; resuming through Dask reruns nothing."""
    spec = parse_spec(spec_factory(count=4))
    run_campaign(spec, tmp_path / "inproc", jobs=1)
    run_campaign(spec, tmp_path / "pool", jobs=2)
    distributed = pytest.importorskip(
        "distributed", reason="dask[distributed] is not installed (the `cluster` extra)")
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster:
        res = run_campaign(spec, tmp_path / "dask", scheduler=cluster.scheduler_address)
        assert (res.executed, res.errors) == (4, 0)
        again = run_campaign(spec, tmp_path / "dask", scheduler=cluster.scheduler_address)
        assert (again.executed, again.skipped) == (0, 4)
    for f in ("runs.parquet", "ships.parquet"):
        ref = _comparable(pq.read_table(tmp_path / "pool" / f).to_pylist())
        assert len(ref) >= 4
        for other in ("inproc", "dask"):
            assert _comparable(pq.read_table(tmp_path / other / f).to_pylist()) == ref, other


def test_cli_campaign_and_report(tmp_path, spec_factory, capsys):
    spec_file = tmp_path / "spec.yaml"
    spec_file.write_text(yaml.safe_dump(spec_factory(count=2)))
    out = tmp_path / "res"
    assert main(["campaign", str(spec_file), "--out", str(out), "--jobs", "1"]) == 0
    got = capsys.readouterr().out
    assert str(out / "runs.parquet") in got and "2 run now" in got
    assert main(["report", str(out)]) == 0
    got = capsys.readouterr().out
    assert (out / "report.md").exists() and (out / "report.html").exists()
    assert "los: 2 runs" in got and str(out / "report.md") in got
    bad = tmp_path / "bad.yaml"
    bad.write_text("name: b\nscenarios: [{name: a}]\n")
    assert main(["campaign", str(bad), "--out", str(tmp_path / "x")]) == 2
    assert capsys.readouterr().err.startswith(f"{bad}: scenarios[0]: ")
    assert not (tmp_path / "x").exists()
    assert main(["report", str(tmp_path / "nothing")]) == 2
    assert "no campaign results" in capsys.readouterr().err


def test_store_merges_parts_with_different_columns(tmp_path):
    st = ResultStore(tmp_path, flush_every=1)
    st.add({"run": {"key": "a", "index": 0, "x": 1, "y": None}, "ships": []})
    st.add({"run": {"key": "b", "index": 1, "x": 2.5, "z": "s"}, "ships": []})
    st.add({"run": {"key": "a", "index": 0, "x": 3, "y": 1.0}, "ships": []})
    st.compact()
    rows = _rows(tmp_path)
    assert [r["key"] for r in rows] == ["a", "b"]
    assert rows[0]["x"] == 3 and rows[0]["y"] == 1.0 and rows[1]["z"] == "s"
