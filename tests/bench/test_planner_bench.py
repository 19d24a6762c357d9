"""The planner benchmark's statistics (benchmarks/planner.py)."""

from types import SimpleNamespace

import numpy as np
import pytest


@pytest.fixture(scope="module")
def bench(benchmark_module):
    return benchmark_module("planner")


def _run(ms, its):
    return SimpleNamespace(logs={"solve_ms": np.asarray(ms, float), "iterations": its})


def test_per_step_minimum_takes_each_steps_fastest_run(bench):
    a = _run([1.0, 9.0, 2.0, 30.0], [1, 4, 1, 4])
    b = _run([3.0, 8.0, 1.5, 10.0], [1, 4, 1, 4])
    st = bench.per_step_minimum([a, b])
    assert st["max"] == 10.0                       # step 4: 30 ms in one run, 10 in the other
    assert st["median"] == pytest.approx(np.median([1.0, 8.0, 1.5, 10.0]))


def test_per_step_minimum_needs_runs_doing_the_same_work(bench):
    a = _run([1.0, 2.0], [1, 2])
    assert bench.per_step_minimum([a]) is None
    assert bench.per_step_minimum([a, _run([1.0, 2.0], [1, 3])]) is None
    assert bench.per_step_minimum([a, _run([1.0], [1])]) is None
