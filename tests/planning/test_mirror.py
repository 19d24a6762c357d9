"""Eigenvalue mirroring of the RTI stage Hessians (seaway.planning.mirror)."""

from __future__ import annotations

import numpy as np
import pytest

from seaway.planning.mirror import Mirror, coupled_groups, library, mirror_eigh

GROUPS = [[0, 1, 6], [2, 3, 4, 5, 7, 8, 9, 10, 11]]      # the MPCC stage Hessian's


def _blocks(rng, nblk=41, n=12, groups=None):
    H = rng.normal(size=(nblk, n, n))
    H = H + np.swapaxes(H, 1, 2)
    if groups:
        mask = np.zeros((n, n), dtype=bool)
        for g in groups:
            mask[np.ix_(g, g)] = True
        H[:, ~mask] = 0.0
    return H


def test_mirroring_by_hand():
    """diag(2, -3) rotated by 30 degrees mirrors to the same rotation of diag(2, 3);
    a zero eigenvalue is lifted to eps."""
    c, s = np.cos(np.pi / 6), np.sin(np.pi / 6)
    R = np.array([[c, -s], [s, c]])
    H = (R @ np.diag([2.0, -3.0]) @ R.T)[None]
    expect = R @ np.diag([2.0, 3.0]) @ R.T
    for use_c in (True, False):
        m = Mirror(1, 2, 1e-4, use_c=use_c)
        np.testing.assert_allclose(m(H)[0], expect, atol=1e-12)
        np.testing.assert_allclose(m(np.zeros((1, 2, 2)))[0], 1e-4 * np.eye(2), atol=1e-15)


@pytest.mark.parametrize("groups", [None, GROUPS])
def test_matches_numpy_eigh(groups):
    rng = np.random.default_rng(3)
    H = _blocks(rng, groups=groups)
    m = Mirror(41, 12, 1e-4, groups)
    if m.lib is None:
        pytest.skip("no C compiler")
    for _ in range(3):
        np.testing.assert_allclose(m(H), mirror_eigh(H, 1e-4), atol=1e-10)
        H = H + 1e-3 * _blocks(rng, groups=groups)


def test_matches_numpy_eigh_on_degenerate_blocks():
    """Repeated, zero and tiny eigenvalues, a diagonal and a rank-one block (the cases
    where the tridiagonal reduction meets zero columns and QL splits at once)."""
    rng = np.random.default_rng(7)
    Q, _ = np.linalg.qr(rng.normal(size=(9, 9)))
    blocks = [Q @ np.diag([-2.0, -2.0, 0.0, 0.0, 1e-9, 3.0, 3.0, 3.0, -1e-6]) @ Q.T,
              np.diag([4.0, -1.0, 0.0, 2.0, -3.0, 0.0, 1.0, 1e-5, -1e-5]),
              np.outer(Q[:, 0], Q[:, 0]) * -5.0, np.zeros((9, 9))]
    H = np.stack([0.5 * (b + b.T) for b in blocks])
    m = Mirror(len(H), 9, 1e-4)
    if m.lib is None:
        pytest.skip("no C compiler")
    np.testing.assert_allclose(m(H), mirror_eigh(H, 1e-4), atol=1e-12)


def test_groups_above_eps_pass_unchanged_without_sweeps():
    """A group whose eigenvalues all exceed eps is its own mirror image: returned as it
    is (no QL iteration); one eigenvalue at eps / 2 is lifted to eps."""
    rng = np.random.default_rng(5)
    m = Mirror(2, 3, 1e-4)
    if m.lib is None:
        pytest.skip("no C compiler")
    Q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    pd = Q @ np.diag([1e-4 * 1.01, 1.0, 7.0]) @ Q.T
    pd = 0.5 * (pd + pd.T)                      # exactly symmetric
    low = Q @ np.diag([0.5e-4, 1.0, 7.0]) @ Q.T
    out = m(np.stack([pd, pd]))
    np.testing.assert_array_equal(out, np.stack([pd, pd]))
    assert m.sweeps == 0
    out = m(np.stack([pd, low]))
    np.testing.assert_array_equal(out[0], pd)
    np.testing.assert_allclose(out[1], Q @ np.diag([1e-4, 1.0, 7.0]) @ Q.T, atol=1e-12)
    assert m.sweeps > 0
    H = _blocks(rng, groups=GROUPS)
    H[::2] += 20.0 * np.eye(12)                 # every other block positive definite
    big = Mirror(41, 12, 1e-4, GROUPS)
    for _ in range(3):
        np.testing.assert_allclose(big(H), mirror_eigh(H, 1e-4), atol=1e-10)
        H = H + 1e-3 * _blocks(rng, groups=GROUPS)


def test_result_is_positive_definite_and_symmetric():
    rng = np.random.default_rng(4)
    H = _blocks(rng, groups=GROUPS)
    H[:, 0, 1] += 0.5                     # asymmetric input: its symmetric part is used
    out = Mirror(41, 12, 1e-4, GROUPS)(H)
    np.testing.assert_allclose(out, np.swapaxes(out, 1, 2), atol=1e-14)
    assert np.linalg.eigvalsh(out).min() >= 1e-4 * (1 - 1e-8)


def test_non_finite_block_raises():
    m = Mirror(2, 3, 1e-4)
    H = np.zeros((2, 3, 3))
    H[1, 2, 2] = np.nan
    with pytest.raises(np.linalg.LinAlgError):
        m(H)


def test_groups_must_partition():
    with pytest.raises(ValueError, match="partition"):
        Mirror(1, 3, 1e-4, [[0, 1], [1, 2]])


def test_coupled_groups_are_the_connected_components():
    P = np.eye(6, dtype=bool)
    P[0, 4] = P[4, 0] = True
    P[4, 5] = P[5, 4] = True
    assert coupled_groups(P) == [[0, 4, 5], [1], [2], [3]]


def test_library_compiles_where_a_compiler_is():
    import shutil

    if shutil.which("cc") or shutil.which("gcc"):
        assert library() is not None
