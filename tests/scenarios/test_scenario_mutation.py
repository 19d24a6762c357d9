"""Property test: a randomly mutated shipped scenario either validates or is rejected with a
one-line ``ScenarioError`` that starts with the file name -- never any other exception.

Mutations: delete a key or list element at a random depth, replace a leaf or subtree with
a random value, insert an unknown key, or duplicate a list element. Numbers stay either
moderate (|v| <= 1e4) or extreme (1e14 and up, inf, nan, ...): values around 1e6-1e12 in a
path are legal but make the path tables gigabytes to terabytes large, which would only test
the machine (1e14 m asks for more memory than a 64-bit address space holds, so numpy refuses
at once, whatever the overcommit policy).
"""

from __future__ import annotations

import copy
import math
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pytest
import yaml
from hypothesis import HealthCheck, event, example, given, note, settings
from hypothesis import strategies as st

from seaway.scenarios import schema
from seaway.scenarios.loader import (
    ScenarioError,
    build_run,
    dump_scenario,
    load_scenario,
    validate_mapping,
)

SCENARIOS = Path(__file__).resolve().parents[2] / "scenarios"
BASE: dict[str, dict[str, Any]] = {
    p.stem: yaml.safe_load(p.read_text(encoding="utf-8")) for p in sorted(SCENARIOS.glob("*.yaml"))
}
KINDS = ("delete", "replace", "insert", "duplicate")

# every field name of the schema: an inserted key must not be one of them
KNOWN_KEYS = frozenset(
    name
    for obj in vars(schema).values()
    if isinstance(obj, type) and issubclass(obj, schema.BaseModel) and obj is not schema.BaseModel
    for name in obj.model_fields
)


class BuildRunRejected(UserWarning):
    """build_run refused a scenario that validate_mapping accepted."""


# ---------------------------------------------------------------- random values

EXTREME_FLOATS = (math.nan, math.inf, -math.inf, 0.0, -0.0, -1.0, 1e-9, 5e-324, -5e-324,
                  1e14, -1e14, 1e20, 1e100, 1e300, -1e300, 1.7976931348623157e308,
                  -1.7976931348623157e308)
EXTREME_INTS = (0, -1, 2**63, -(2**63), 2**64, 10**14, -(10**14), 10**30)
WORDS = ("", " ", "waypoints", "sinusoid", "los", "none", "give_way", "constant_velocity",
         "non_compliant", "state", "force", "uniform", "truncated_gaussian", "left", "right",
         "bow", "fishing", "sailing", "power_driven", "cybership2", "OV1", "null", "true",
         "1e3", "0x10", "-", "a\nb", "x" * 300)

floats = st.one_of(st.sampled_from(EXTREME_FLOATS),
                   st.floats(min_value=-1e4, max_value=1e4, allow_nan=False))
ints = st.one_of(st.sampled_from(EXTREME_INTS), st.integers(min_value=-10_000, max_value=10_000))
strings = st.one_of(st.sampled_from(WORDS), st.text(max_size=12))
leaves = st.one_of(st.none(), st.booleans(), ints, floats, strings)
values = st.recursive(
    leaves,
    lambda inner: st.one_of(st.lists(inner, max_size=6),
                            st.dictionaries(st.one_of(st.sampled_from(sorted(KNOWN_KEYS)),
                                                      st.text(max_size=8)),
                                            inner, max_size=4)),
    max_leaves=12,
)


def similar(node: Any) -> st.SearchStrategy[Any]:
    """Values of the same kind as ``node`` (a number for a number, ...)."""
    if isinstance(node, bool):
        return st.one_of(st.booleans(), leaves)
    if isinstance(node, int | float):
        return st.one_of(floats, ints)
    if isinstance(node, str):
        return strings
    if isinstance(node, list):
        inner = similar(node[0]) if node else leaves
        return st.lists(inner, max_size=8)
    return values


new_keys = st.one_of(st.sampled_from(("colour", "los", "none", "waypoints", "sinusoid",
                                      "speed_kn", "Name", "a\nb", "")),
                     st.text(max_size=10)).filter(lambda k: k not in KNOWN_KEYS)


# ---------------------------------------------------------------- mutations

Loc = tuple[str | int, ...]


@dataclass(frozen=True)
class Mutation:
    """One edit of one shipped scenario; ``apply`` returns the edited copy."""

    scenario: str
    kind: str            # one of KINDS
    loc: Loc             # delete/replace: the node; insert: the mapping; duplicate: the element
    key: Any = None      # insert: the new key; duplicate: where the copy goes in the list
    value: Any = None    # replace/insert: the new value

    def apply(self) -> Any:
        doc = copy.deepcopy(BASE[self.scenario])
        if self.kind == "replace" and not self.loc:
            return copy.deepcopy(self.value)
        parent_loc = self.loc if self.kind == "insert" else self.loc[:-1]
        parent = doc
        for part in parent_loc:
            parent = parent[part]
        if self.kind == "delete":
            del parent[self.loc[-1]]
        elif self.kind == "replace":
            parent[self.loc[-1]] = copy.deepcopy(self.value)
        elif self.kind == "insert":
            parent[self.key] = copy.deepcopy(self.value)
        else:
            parent.insert(self.key, copy.deepcopy(parent[self.loc[-1]]))
        return doc

    def __str__(self) -> str:
        where = "".join(f"[{p}]" if isinstance(p, int) else f".{p}" for p in self.loc) or "."
        extra = {"delete": "", "replace": f" = {self.value!r}",
                 "insert": f" [{self.key!r}] = {self.value!r}",
                 "duplicate": f" (copy inserted at index {self.key})"}[self.kind]
        return f"{self.scenario}: {self.kind} {where}{extra}"


def _nodes(node: Any, loc: Loc = ()) -> list[tuple[Loc, Any]]:
    """Every node of a parsed YAML document with its location, the root first."""
    out = [(loc, node)]
    if isinstance(node, dict):
        for k, v in node.items():
            out += _nodes(v, (*loc, k))
    elif isinstance(node, list):
        for i, v in enumerate(node):
            out += _nodes(v, (*loc, i))
    return out


def _pick(draw: st.DrawFn, candidates: list[tuple[Loc, Any]]) -> tuple[Loc, Any]:
    """A random depth first, then a random node at that depth."""
    depths = sorted({len(loc) for loc, _ in candidates})
    depth = draw(st.sampled_from(depths))
    return draw(st.sampled_from([c for c in candidates if len(c[0]) == depth]))


@st.composite
def mutations(draw: st.DrawFn) -> Mutation:
    name = draw(st.sampled_from(sorted(BASE)))
    nodes = _nodes(BASE[name])
    kind = draw(st.sampled_from(KINDS))
    if kind == "delete":
        loc, _ = _pick(draw, [n for n in nodes if n[0]])
        return Mutation(name, kind, loc)
    if kind == "replace":
        loc, node = _pick(draw, nodes)
        return Mutation(name, kind, loc, value=draw(st.one_of(similar(node), values)))
    if kind == "insert":
        loc, node = _pick(draw, [n for n in nodes if isinstance(n[1], dict)])
        key = draw(new_keys.filter(lambda k: k not in node))
        return Mutation(name, kind, loc, key=key, value=draw(values))
    elements = [n for n in nodes if n[0] and isinstance(_parent(BASE[name], n[0]), list)]
    if not elements:        # cannot happen: every shipped scenario has a waypoint list
        return Mutation(name, "delete", ("seed",))
    loc, _ = _pick(draw, elements)
    size = len(_parent(BASE[name], loc))
    return Mutation(name, kind, loc, key=draw(st.integers(0, size)))


def _parent(doc: Any, loc: Loc) -> Any:
    node = doc
    for part in loc[:-1]:
        node = node[part]
    return node


# Minimal inputs that broke the property while this test was written (seaway 0.1.0, before
# the coordinate and path-length limits); they run first, every time, as regression tests.
KNOWN_FAILURES = (
    # an unknown key with a line break: "FILE: a\nb: unknown field" spans two lines
    Mutation("head_on", "insert", (), key="a\nb", value=None),
    # OverflowError from paths._line (a leg's length overflows to inf)
    Mutation("head_on", "replace", ("ego", "path", "points", 1, 0), value=1e300),
    # MemoryError from np.linspace in paths._line (1e15 samples of a 1e14 m leg)
    Mutation("head_on", "replace", ("ego", "path", "points", 1, 0), value=1e14),
    # IndexError from np.gradient in paths._tabulate (a 1e-9 m leg passes the repeat check,
    # then _tabulate drops it and is left with one sample)
    Mutation("head_on", "replace", ("ego", "path", "points", 1, 0), value=1e-9),
    # OverflowError from paths.sinusoid_path (the arc length overflows to inf)
    Mutation("sinusoid_healthy", "replace", ("ego", "path", "amplitude"), value=1e300),
    # OSError (ENAMETOOLONG) from Path.is_file in vessel.params.load_vessel
    Mutation("head_on", "replace", ("ego", "vessel"), value="x" * 300),
)


def _examples(test: Any) -> Any:
    for m in reversed(KNOWN_FAILURES):
        test = example(m=m)(test)
    return test


# ---------------------------------------------------------------- the property


@pytest.fixture(scope="module")
def workdir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return tmp_path_factory.mktemp("mutations")


def _check_error(exc: ScenarioError, file: str) -> None:
    msg = str(exc)
    assert "\n" not in msg and "\r" not in msg, f"multi-line message: {msg!r}"
    assert len(msg.splitlines()) == 1, f"multi-line message: {msg!r}"
    assert msg.startswith(f"{file}: "), f"message does not start with the file name: {msg!r}"


@pytest.mark.filterwarnings("ignore::RuntimeWarning")   # numpy overflow on extreme values
@settings(max_examples=200, deadline=None,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much])
@given(m=mutations())
@_examples
def test_mutated_scenario_validates_or_fails_cleanly(m: Mutation, workdir: Path) -> None:
    note(f"mutation: {m}")
    doc = m.apply()
    text = yaml.safe_dump(doc, sort_keys=False, allow_unicode=True)
    path = workdir / f"{m.scenario}.yaml"
    path.write_text(text, encoding="utf-8")
    file = str(path)
    event(f"mutation kind: {m.kind}")

    outcomes = []
    for how, call in (("load_scenario", lambda: load_scenario(path)),
                      ("validate_mapping", lambda: validate_mapping(doc, file))):
        try:
            sc = call()
        except ScenarioError as exc:
            _check_error(exc, file)
            outcomes.append(None)
            event(f"{how}: rejected")
            continue
        assert isinstance(sc, schema.Scenario)
        outcomes.append(sc)
        event(f"{how}: accepted")

    for sc in {id(s): s for s in outcomes if s is not None}.values():
        # an accepted scenario dumps and loads back to itself...
        assert validate_mapping(yaml.safe_load(dump_scenario(sc)), file) == sc
        # ...and builds a run
        try:
            build_run(sc)
        except (ScenarioError, ValueError) as exc:
            event("build_run: rejected a validated scenario")
            warnings.warn(f"build_run rejected a validated scenario ({m}): {exc!r}",
                          BuildRunRejected, stacklevel=1)
