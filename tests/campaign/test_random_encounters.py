import math

import numpy as np
import pytest

from seaway.colregs.encounter import RoleSettings, encounter, terms
from seaway.scenarios.loader import validate_mapping
from seaway.scenarios.random_encounters import (
    SITUATIONS,
    RandomEncounterSettings,
    generate,
    random_encounter,
)
from seaway.traffic.vessels import cpa
from seaway.types import ObstacleState


def _ob(o: dict) -> ObstacleState:
    return ObstacleState(o["name"], o["start"]["x"], o["start"]["y"],
                         math.radians(o["start"]["psi_deg"]), o["speed"], o["length"],
                         o["width"])


def test_same_seed_same_mapping_and_seeds_differ():
    st = RandomEncounterSettings(fault_probability=0.5, rule18_share=0.2)
    assert generate(42, st).mapping == generate(42, st).mapping
    assert generate(42, st).mapping != generate(43, st).mapping
    assert random_encounter(5, ships=[2, 4]) == random_encounter(5, ships=[2, 4])


def test_generated_scenarios_validate_and_respect_the_options():
    st = RandomEncounterSettings(ships=(1, 6), fault_probability=0.3, rule18_share=0.1)
    counts = set()
    for seed in range(40):
        g = generate(seed, st)
        sc = validate_mapping(g.mapping, f"seed {seed}")
        assert sc.seed == seed and 1 <= len(sc.obstacles) <= 6
        counts.add(len(sc.obstacles))
        for o, plan in zip(g.mapping["obstacles"], g.ships, strict=True):
            lo, hi = {"overtaking": st.overtaking_speed_mps,
                      "overtaken": st.overtaken_speed_mps}.get(plan.situation, st.speed_mps)
            assert lo <= o["speed"] <= hi
            assert plan.complying == (o["behaviour"]["type"] != "non_compliant")
        for f in g.mapping["faults"]:
            assert f["thruster"] in ("left", "right", "bow")
            assert 0.0 <= f["effectiveness"] <= 0.5 and 10.0 <= f["time"] <= 60.0
    assert len(counts) >= 4


def test_ships_are_on_collision_or_near_collision_courses():
    """Moving straight, each ship's CPA with the ASV's undisturbed transit is the drawn
    miss distance (<= miss_max_m) at the drawn meeting time."""
    st = RandomEncounterSettings(miss_max_m=1.0)
    ego_v = np.array([st.reference_speed, 0.0])
    for seed in range(30):
        g = generate(seed, st)
        for o, plan in zip(g.mapping["obstacles"], g.ships, strict=True):
            ob = _ob(o)
            t, d = cpa(np.zeros(2), ego_v, ob.position, ob.velocity)
            assert d == pytest.approx(abs(plan.miss_m), abs=0.01)
            assert t == pytest.approx(plan.meet_time_s, abs=0.05)
            assert d <= 1.0 + 0.01


def test_situations_match_the_role_fsm_sectors():
    """The drawn situation is the one the FSM's terms (3.22) see at the start."""
    cfg = RoleSettings()
    x0 = np.array([0.0, 0.0, 0.0, 1.0, 0.0, 0.0])
    seen = set()
    for seed in range(60):
        g = generate(seed, RandomEncounterSettings())
        for o, plan in zip(g.mapping["obstacles"], g.ships, strict=True):
            ob = _ob(o)
            tm = terms(encounter(x0, ob), 0.64, ob.radius, cfg)
            seen.add(plan.situation)
            want = {"head_on": tm.hdn, "crossing_starboard": tm.str,
                    "crossing_port": not (tm.hdn or tm.str or tm.brn),
                    "overtaking": tm.brn and tm.ovr,
                    "overtaken": tm.brn and not tm.ovr}[plan.situation]
            assert want, (seed, plan)
            assert tm.rsk            # risk of collision from the start
    assert seen == set(SITUATIONS)


def test_behaviours_follow_the_duties():
    st = RandomEncounterSettings(non_compliant_share=0.0, rule18_share=0.0)
    for seed in range(40):
        for o, plan in zip(generate(seed, st).mapping["obstacles"], generate(seed, st).ships,
                           strict=True):
            want = {"head_on": "give_way", "crossing_port": "give_way",
                    "crossing_starboard": "constant_velocity",
                    "overtaking": "constant_velocity", "overtaken": "waypoints"}
            assert o["behaviour"]["type"] == want[plan.situation]


def test_non_compliant_share_and_rule18_statuses():
    st = RandomEncounterSettings(non_compliant_share=0.1, rule18_share=0.2)
    ships = [p for s in range(300) for p in generate(s, st).ships]
    nc = np.mean([not p.complying for p in ships])
    r18 = np.mean([p.status != "power_driven" for p in ships])
    assert 0.07 < nc < 0.13 and 0.16 < r18 < 0.24
    assert all(p.behaviour == "constant_velocity" for p in ships
               if p.status != "power_driven" and p.complying)


def test_faults_always_and_never():
    assert all(generate(s, RandomEncounterSettings(fault_probability=1.0)).mapping["faults"]
               for s in range(10))
    assert not any(generate(s, RandomEncounterSettings()).mapping["faults"] for s in range(10))


@pytest.mark.parametrize("opts, msg", [
    ({"shipz": 3}, "unknown random-encounter option"),
    ({"ships": [0, 2]}, "ships"),
    ({"situations": ["crossing"]}, "situations"),
    ({"speed_mps": [1.2, 0.9]}, "speed_mps"),
    ({"non_compliant_share": 1.5}, "non_compliant_share"),
    ({"overtaken_speed_mps": [0.9, 1.0]}, "faster than the ASV"),
])
def test_bad_options_are_errors(opts, msg):
    with pytest.raises(ValueError, match=msg):
        RandomEncounterSettings.from_mapping(opts)
