"""The primary plan's box (6.19): the diagnoser's FPS box intersected with (6.4)."""

import numpy as np

from seaway.planning.rampc.planner import fps_box


def _flags(lo, hi):
    names = ("left", "right", "bow")
    return {**{f"fps_lo_{n}": v for n, v in zip(names, lo, strict=True)},
            **{f"fps_hi_{n}": v for n, v in zip(names, hi, strict=True)}}


def test_no_diagnoser_flags_give_none():
    assert fps_box({}) is None


def test_a_box_that_keeps_the_healthy_point_is_not_tightened():
    # every single fault is still possible: (6.4) adds nothing to the box
    tb, eta = fps_box(_flags((0.99, 0.99, 0.0), (1.0, 1.0, 1.0)))
    np.testing.assert_allclose(tb, (0.995, 0.995, 0.5))
    np.testing.assert_allclose(eta, (0.005, 0.005, 0.5))


def test_a_known_faulty_thruster_makes_the_unexcited_bow_healthy():
    # left in [0, 0.012], right in [0.99, 1]: sum theta >= 2 gives bow >= 2 - 0.012 - 1
    tb, eta = fps_box(_flags((0.0, 0.99, 0.0), (0.012, 1.0, 1.0)))
    np.testing.assert_allclose(tb, (0.006, 0.995, 0.994))
    np.testing.assert_allclose(eta, (0.006, 0.005, 0.006))


def test_a_box_outside_the_fault_set_is_kept():
    # two thrusters at most 40 % effective: no single fault explains it, keep the box
    tb, eta = fps_box(_flags((0.0, 0.0, 0.9), (0.4, 0.4, 1.0)))
    np.testing.assert_allclose(tb, (0.2, 0.2, 0.95))
    np.testing.assert_allclose(eta, (0.2, 0.2, 0.05))


def test_an_isolated_fault_is_single_the_others_healthy():
    # right lost at 52 s in the six-ship run: the FPS box [0, 1] x [0, 0.434] x [0.776, 1]
    # gives left in [0.566, 1] by (6.4) alone; isolated as right, left and bow are healthy
    flags = _flags((0.0, 0.0, 0.776), (1.0, 0.434, 1.0))
    tb, eta = fps_box(flags)
    np.testing.assert_allclose(tb, (0.783, 0.217, 0.888))
    np.testing.assert_allclose(eta, (0.217, 0.217, 0.112))
    tb, eta = fps_box(flags, "right")
    np.testing.assert_allclose(tb, (1.0, 0.217, 1.0))
    np.testing.assert_allclose(eta, (0.0, 0.217, 0.0))


def test_an_isolation_the_box_contradicts_keeps_the_box():
    # the box excludes a healthy left thruster: not a single right fault, keep (6.4)'s box
    flags = _flags((0.5, 0.0, 0.9), (0.8, 0.4, 1.0))
    np.testing.assert_allclose(fps_box(flags, "right")[0], fps_box(flags)[0])
