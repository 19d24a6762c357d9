from pathlib import Path

import pytest

from seaway.campaign.spec import SpecError, expand, load_spec, parse_spec

SCEN = Path(__file__).resolve().parents[2] / "scenarios"
CAMPAIGNS = Path(__file__).resolve().parents[2] / "campaigns"


def _library(tmp_path):
    """Three scenario files in a folder of their own (the shipped library changes)."""
    base = (SCEN / "head_on.yaml").read_text()
    for name in ("head_on", "crossing_a", "crossing_b"):
        (tmp_path / f"{name}.yaml").write_text(base.replace("name: head_on", f"name: {name}"))
    (tmp_path / "other.yml").write_text(base)
    return tmp_path


def test_expansion_is_the_product_of_sets_planners_diagnosers_and_seeds(tmp_path):
    lib = _library(tmp_path)
    spec = parse_spec({
        "name": "p",
        "scenarios": [{"name": "lib", "files": [str(lib / "head_on.yaml"),
                                                str(lib / "*crossing*.yaml")]},
                      {"name": "rnd", "random": {"ships": [1, 2]}, "count": 3}],
        "planners": [{"name": "los", "planner": {"type": "los"}},
                     {"name": "mpcc", "planner": {"type": "mpcc", "backend": "rti"}}],
        "diagnosers": [{"name": "none", "diagnosis": {"type": "none"}}],
        "seeds": [1, 2],
        "overrides": {"duration": 20.0}})
    runs = expand(spec)
    assert len(runs) == (3 + 3) * 2 * 1 * 2
    assert len({r["key"] for r in runs}) == len(runs)
    assert [r["index"] for r in runs] == list(range(len(runs)))
    r0 = runs[0]
    assert r0["set"] == "lib" and r0["mapping"]["duration"] == 20.0
    assert r0["mapping"]["planner"] == {"type": "los"} and r0["seed"] == 1
    assert [r["scenario"] for r in runs if r["set"] == "lib"][::4] == [
        "head_on", "crossing_a", "crossing_b"]
    rnd = [r for r in runs if r["set"] == "rnd"]
    assert {r["generator_seed"] for r in rnd} == {0, 1, 2}
    assert all(r["ship_plans"] for r in rnd)
    # a planner does not change the scenario hash; a seed does not either
    by = {(r["scenario"], r["planner_name"], r["seed"]): r for r in runs}
    assert by[("head_on", "los", 1)]["scenario_hash"] == by[("head_on", "mpcc", 2)][
        "scenario_hash"]
    # the same spec gives the same keys
    assert [r["key"] for r in expand(spec)] == [r["key"] for r in runs]


def test_keep_the_scenarios_own_planner_and_seed():
    runs = expand(parse_spec({"name": "k", "scenarios": [
        {"name": "lib", "files": [str(SCEN / "head_on.yaml")]}]}))
    assert len(runs) == 1
    assert runs[0]["planner_name"] == "scenario" and runs[0]["seed"] == 1


def test_imazu_set_uses_the_imazu_api(fake_imazu):
    calls = fake_imazu
    spec = parse_spec({"name": "i", "scenarios": [
        {"name": "imazu", "imazu": {"cases": [1, 7, 22], "radius_m": 25.0}}],
        "planners": [{"name": "los", "planner": {"type": "los"}}]})
    runs = expand(spec)
    assert [r["imazu_case"] for r in runs] == [1, 7, 22]
    assert [r["scenario"] for r in runs] == ["imazu_01", "imazu_07", "imazu_22"]
    assert calls[0] == (1, 25.0, 1.0, {"type": "los"})
    all22 = expand(parse_spec({"name": "i", "scenarios": [{"name": "im", "imazu": {}}]}))
    assert [r["imazu_case"] for r in all22] == list(range(1, 23))


@pytest.mark.parametrize("raw, field, msg", [
    ({"name": "x", "scenarios": [{"name": "a"}]}, "scenarios[0]", "exactly one of"),
    ({"name": "x", "scenarios": [{"name": "a", "random": {}}]}, "scenarios[0]", "count"),
    ({"name": "x", "scenarios": [{"name": "a", "random": {"bogus": 1}, "count": 2}]},
     "scenarios[0]", "unknown random-encounter option"),
    ({"name": "x", "scenarios": [{"name": "a", "imazu": {"cases": [23]}}]},
     "scenarios[0].imazu.cases[0]", "less than or equal to 22"),
    ({"name": "x", "scenarios": [{"name": "a", "imazu": {}}], "planner": []},
     "planner", "unknown field"),
    ({"name": "x", "scenarios": [{"name": "a", "imazu": {}}, {"name": "a", "imazu": {}}]},
     "(top level)", "repeated: a"),
])
def test_bad_specs_name_the_field(raw, field, msg):
    with pytest.raises(SpecError) as err:
        parse_spec(raw, "s.yaml")
    assert err.value.field == field and msg in err.value.reason
    assert str(err.value).startswith("s.yaml: ")


def test_unusable_runs_fail_at_expansion(tmp_path):
    spec = parse_spec({"name": "x", "scenarios": [
        {"name": "f", "files": [str(tmp_path / "nothing*.yaml")]}]})
    with pytest.raises(SpecError, match="no file matches"):
        expand(spec, file="s.yaml")
    spec = parse_spec({"name": "x", "scenarios": [
        {"name": "f", "files": [str(SCEN / "head_on.yaml")]}],
        "planners": [{"name": "bad", "planner": {"type": "los", "lookahead_m": -1}}]})
    with pytest.raises(SpecError, match="planner.lookahead_m"):
        expand(spec, file="s.yaml")


def test_shipped_smoke_specs_expand(fake_imazu):
    specs = sorted(CAMPAIGNS.glob("smoke*.yaml"))
    assert specs
    for f in specs:
        runs = expand(load_spec(f), f.parent, str(f))
        assert 1 <= len(runs) <= 200


def test_file_globs_are_relative_to_the_spec_file(tmp_path):
    _library(tmp_path / "lib" if (tmp_path / "lib").mkdir() is None else tmp_path)
    f = tmp_path / "spec.yaml"
    f.write_text("name: rel\nscenarios:\n  - {name: lib, files: ['lib/*.yaml']}\n"
                 "planners:\n  - {name: los, planner: {type: los}}\n")
    runs = expand(load_spec(f), f.parent, str(f))
    assert sorted(r["scenario"] for r in runs) == ["crossing_a", "crossing_b", "head_on"]
    assert all(r["base_dir"] == str((tmp_path / "lib").resolve()) for r in runs)
