"""The HPIPM tree-QP binding against CVXPY on a random tree QP with active constraints."""

import cvxpy as cp
import numpy as np
import pytest

from seaway.planning.hpipm_tree import TreeQP, library

pytestmark = pytest.mark.skipif(library() is None, reason="no C compiler for the binding")

MD, N, NX0, NU0, NG0, NX, NG = 3, 4, 2, 2, 1, 3, 2
NUB = (2, 1, 2)                       # inputs per branch (padded to 2 in the data)


def _spd(rng, n):
    M = rng.normal(size=(n, n))
    return M @ M.T + n * np.eye(n)


def _data(rng):
    nu = max(NUB)
    d = dict(
        Q0=_spd(rng, NX0), S0=0.1 * rng.normal(size=(NU0, NX0)), R0=_spd(rng, NU0),
        q0=rng.normal(size=NX0), r0=rng.normal(size=NU0), x0=rng.normal(size=NX0),
        lbu0=-np.ones(NU0), ubu0=np.ones(NU0), D0=rng.normal(size=(NG0, NU0)),
        lg0=np.full(NG0, -0.1), ug0=np.full(NG0, 0.1),
        A0=rng.normal(size=(MD, NX, NX0)), B0=rng.normal(size=(MD, NX, NU0)),
        b0=rng.normal(size=(MD, NX)),
        Q=np.array([[_spd(rng, NX) for _ in range(N)] for _ in range(MD)]),
        S=0.1 * rng.normal(size=(MD, N, nu, NX)),
        R=np.array([[_spd(rng, nu) for _ in range(N)] for _ in range(MD)]),
        q=rng.normal(size=(MD, N, NX)), r=rng.normal(size=(MD, N, nu)),
        lbx=np.full((MD, N, 1), -2.0), ubx=np.full((MD, N, 1), 2.0),
        lbu=-np.ones((MD, N, nu)), ubu=np.full((MD, N, nu), 0.5),
        C=rng.normal(size=(MD, N, NG, NX)), D=rng.normal(size=(MD, N, NG, nu)),
        lg=np.full((MD, N, NG), -1e8), ug=np.full((MD, N, NG), 3.0),
        A=0.3 * rng.normal(size=(MD, N - 1, NX, NX)), B=rng.normal(size=(MD, N - 1, NX, nu)),
        b=rng.normal(size=(MD, N - 1, NX)))
    return d


def _reference(d):
    """The same QP in CVXPY, branch b using the leading NUB[b] inputs."""
    def blk(Q, S, R):
        return np.block([[R, S], [S.T, Q]])

    u0 = cp.Variable(NU0)
    X = [[cp.Variable(NX) for _ in range(N)] for _ in range(MD)]
    U = [[cp.Variable(NUB[b]) for _ in range(N - 1)] for b in range(MD)]
    x0 = d["x0"]
    obj = 0.5 * cp.quad_form(cp.hstack([u0, x0]), blk(d["Q0"], d["S0"], d["R0"])) \
        + d["r0"] @ u0 + d["q0"] @ x0
    cons = [u0 >= d["lbu0"], u0 <= d["ubu0"], d["D0"] @ u0 <= d["ug0"],
            d["D0"] @ u0 >= d["lg0"]]
    for b in range(MD):
        n = NUB[b]
        cons += [X[b][0] == d["A0"][b] @ x0 + d["B0"][b] @ u0 + d["b0"][b]]
        for k in range(N):
            x = X[b][k]
            cons += [x[2] >= -2.0, x[2] <= 2.0]
            if k < N - 1:
                u = U[b][k]
                H = blk(d["Q"][b, k], d["S"][b, k][:n], d["R"][b, k][:n, :n])
                obj += 0.5 * cp.quad_form(cp.hstack([u, x]), H) + d["q"][b, k] @ x \
                    + d["r"][b, k][:n] @ u
                cons += [u >= d["lbu"][b, k][:n], u <= d["ubu"][b, k][:n],
                         d["C"][b, k] @ x + d["D"][b, k][:, :n] @ u <= d["ug"][b, k]]
                cons += [X[b][k + 1] == d["A"][b, k] @ x + d["B"][b, k][:, :n] @ u
                         + d["b"][b, k]]
            else:
                obj += 0.5 * cp.quad_form(x, d["Q"][b, k]) + d["q"][b, k] @ x
                cons += [d["C"][b, k] @ x <= d["ug"][b, k]]
    cp.Problem(cp.Minimize(obj), cons).solve()
    return u0.value, X, U


def test_tree_qp_matches_cvxpy():
    d = _data(np.random.default_rng(0))
    qp = TreeQP(MD, N, NX0, NU0, NG0, NX, NUB, NG, [2], mode="robust", iter_max=100,
                tol=1e-10)
    qp.solve(**d)
    u0, X, U = _reference(d)
    assert np.abs(qp.u0 - u0).max() < 1e-5
    active = [np.any(np.abs(qp.u[b, k, :NUB[b]] - 0.5) < 1e-6)
              for b in range(MD) for k in range(N - 1)]
    assert sum(active) >= 2                                   # input bounds are active
    for b in range(MD):
        for k in range(N):
            np.testing.assert_allclose(qp.x[b, k], X[b][k].value, atol=1e-5)
        for k in range(N - 1):
            np.testing.assert_allclose(qp.u[b, k, :NUB[b]], U[b][k].value, atol=1e-5)


def test_rows_per_branch_use_the_leading_rows_only():
    """A branch with fewer rows ignores the data's padded rows below them: the solution is
    the reference's with those rows removed, and differs from keeping them."""
    d = _data(np.random.default_rng(0))
    d["ug"][1, :, 1] = -3.0                    # branch 1's second row: binding if read
    full = TreeQP(MD, N, NX0, NU0, NG0, NX, NUB, NG, [2], mode="robust", iter_max=100,
                  tol=1e-10)
    full.solve(**d)
    fewer = TreeQP(MD, N, NX0, NU0, NG0, NX, NUB, (NG, NG - 1, NG), [2], mode="robust",
                   iter_max=100, tol=1e-10)
    fewer.solve(**d)
    ref = {**d, "ug": d["ug"].copy()}
    ref["ug"][1, :, 1] = 1e8
    u0, X, U = _reference(ref)
    assert np.abs(fewer.u0 - u0).max() < 1e-5
    for b in range(MD):
        for k in range(N):
            np.testing.assert_allclose(fewer.x[b, k], X[b][k].value, atol=1e-5)
    assert np.abs(full.x[1] - fewer.x[1]).max() > 1e-3
    with pytest.raises(ValueError, match="one entry per branch"):
        TreeQP(MD, N, NX0, NU0, NG0, NX, NUB, (NG, NG), [2])


def test_tree_nodes_are_breadth_first():
    qp = TreeQP(MD, N, NX0, NU0, NG0, NX, NUB, NG, [2])
    assert [qp.node(b, k) for k in range(1, N + 1) for b in range(MD)] == list(
        range(1, MD * N + 1))


def test_data_of_the_wrong_size_is_refused_before_it_reaches_c():
    # a QP built for more rows than the data holds once read past the arrays (a crash)
    d = _data(np.random.default_rng(0))
    qp = TreeQP(MD, N, NX0, NU0, NG0, NX, NUB, NG + 2, [2])
    with pytest.raises(ValueError, match="C has shape"):
        qp.solve(**d)


def test_solves_leave_no_cyclic_garbage():
    """Buffers go to C by address: no reference cycle per solve (ndarray.ctypes.data_as
    makes one, and their garbage sets off long garbage-collector passes)."""
    import gc

    d = _data(np.random.default_rng(0))
    qp = TreeQP(MD, N, NX0, NU0, NG0, NX, NUB, NG, [2], mode="robust", iter_max=100,
                tol=1e-10)
    qp.solve(**d)
    gc.collect()
    gc.disable()
    try:
        for _ in range(5):
            qp.solve(**d)
        assert gc.collect() == 0
    finally:
        gc.enable()
