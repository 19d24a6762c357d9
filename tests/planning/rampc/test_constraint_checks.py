"""The untightened constraints on the true trajectory (validation.constraint_checks)."""

from types import SimpleNamespace

import numpy as np
import pytest

from seaway.planning.rampc.validation import constraint_checks


def _run(x, extras):
    return SimpleNamespace(t=np.arange(len(x)) * 0.25, x=np.asarray(x, float), extras=extras)


def test_true_pose_outside_the_first_stage_half_space_and_velocity_bounds_are_counted():
    x = [[0, 0, 0, 1.0, 0, 0],
         [1.0, 0, 0, 1.0, 0, 0],          # half-space of step 0: x <= 1.5, holds
         [2.0, 0.5, 0, 1.4, 0, -0.35]]    # of step 1: y <= 0.3, 0.2 m out; u 0.1 over 1.3
    extras = [{"halfspaces": {"OV1": np.array([[1.0, 0.0, 1.5], [1.0, 0.0, -9.0]])}},
              {"halfspaces": {"OV1": np.array([[0.0, 1.0, 0.3]]),
                              "OV2": np.array([[-1.0, 0.0, 0.0]])}},
              {}]
    c = constraint_checks(_run(x, extras))
    assert c.steps == 2
    assert c.halfspace_violations == 1                  # only stage 1 counts (row 0)
    assert c.halfspace_max_m == pytest.approx(0.2)
    assert c.region_violations == 1                     # u 1.4 > 1.3 and r -0.35 < -0.3
    assert c.region_max == pytest.approx(0.1)


def test_a_run_inside_every_constraint_has_no_violations():
    x = [[0, 0, 0, 0.5, 0.1, 0.1], [0.1, 0, 0, 0.6, -0.1, 0.0]]
    c = constraint_checks(_run(x, [{"halfspaces": {"OV1": np.array([[1.0, 0, 0.2]])}}, {}]))
    assert (c.halfspace_violations, c.region_violations) == (0, 0)
    assert c.as_dict()["halfspace_max_m"] == 0.0
