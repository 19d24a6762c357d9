"""Algorithm 3: predefined directions, counts derived by hand."""

import numpy as np
import pytest

from seaway.diagnosis.setmembership.directions import direction_count, predefined_directions


def test_phi0_is_the_box():
    E = predefined_directions(3, 0)
    assert {tuple(r) for r in E} == {tuple(r) for r in np.vstack([np.eye(3), -np.eye(3)])}


def test_counts_p3():
    # phi = 1: 6 faces, 12 edges (pairs of non-opposite axes), 8 corners (one of each axis)
    assert [direction_count(3, phi) for phi in (0, 1, 2)] == [6, 26, 1778]


def test_counts_p2_are_the_regular_polygons():
    assert [direction_count(2, phi) for phi in (0, 1, 2)] == [4, 8, 16]
    angles = np.sort(np.mod(np.degrees(np.arctan2(*predefined_directions(2, 2).T[::-1])), 360))
    assert np.allclose(np.diff(angles), 22.5)


def test_unit_and_unique():
    E = predefined_directions(3, 1)
    assert np.allclose(np.linalg.norm(E, axis=1), 1.0)
    assert len(np.unique(np.round(E, 9), axis=0)) == len(E)
    assert np.any(np.all(np.isclose(E, 1 / np.sqrt(3)), axis=1))          # a corner


def test_bad_arguments():
    with pytest.raises(ValueError):
        predefined_directions(0, 1)
    with pytest.raises(ValueError):
        predefined_directions(3, -1)
