"""The chapter-6 page's per-run comparison (benchmarks/validation_ch6.py)."""

import pytest


@pytest.fixture(scope="module")
def vch6(benchmark_module):
    return benchmark_module("validation_ch6")


def _rows(clear: dict[str, tuple[float, float, float]]) -> list[dict]:
    rows = []
    for run, values in clear.items():
        for planner, c in zip(("mpcc", "mpcc_adapted", "rampc"), values, strict=True):
            rows.append({"scenario": run, "planner_name": planner, "collided": c < 0,
                         "score.min_hull_clearance_m": c})
    return rows


def test_closest_ranks_by_the_mpcc_clearance_and_counts_where_rampc_keeps_it(vch6):
    rows = _rows({"r1": (0.9, 0.8, 1.0), "r2": (0.6, 0.7, 0.55), "r3": (0.7, 0.5, 0.9)})
    lines, stats = vch6.closest(rows, k=2)
    assert [ln.split("|")[1].strip() for ln in lines] == ["r2", "r3"]
    assert stats["runs_compared"] == 3
    assert stats["c_at_least_a"] == 2                      # r1 and r3; r2 5 cm closer
    assert stats["c_below_a_by_max_m"] == pytest.approx(0.05)
    assert stats["closest_k_c_at_least_a"] == 1            # of r2, r3 only r3


def test_pairs_lists_only_runs_where_mpcc_collides_or_passes_within_half_a_metre(vch6):
    rows = _rows({"ok": (0.9, 0.9, 0.9), "near": (0.4, 0.6, 0.8), "hit": (-0.1, 0.2, 0.7)})
    listed = [ln.split("|")[1].strip() for ln in vch6.pairs(rows)]
    assert listed == ["hit", "near"]


def test_clearance_plot_is_written(vch6, tmp_path):
    rows = _rows({"r1": (0.9, 0.8, 1.0), "r2": (0.6, 0.7, 0.55)})
    assert vch6.clearance_plot(rows, tmp_path / "c.png")
    assert (tmp_path / "c.png").stat().st_size > 1000
