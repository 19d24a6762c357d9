"""The offline tube design (Algorithm 6): LMIs, constants and the tube it promises."""

import numpy as np
import pytest

from seaway.planning.rampc import design as tube
from seaway.planning.rampc.forces import force_box, thruster_force_bound
from seaway.planning.rampc.linearization import frame_error, frame_rotation
from seaway.planning.rampc.lmis import contraction_factors


@pytest.fixture(scope="module")
def em(model, design):
    from seaway.planning.rampc.linearization import error_model

    return error_model(model, design.settings.dt_s, design.settings.substeps)


def test_lmis_hold_at_every_grid_point(design, model, em):
    assert design.lmi_min_eig >= -1e-7
    assert design.grid_contraction <= design.rho * (1 + 1e-6)
    assert design.validation_contraction <= design.rho * (1 + 1e-3)
    # recomputed here from the grid itself, not read from the design
    g = tube.grid(model, design.settings, design.settings.grid_points, design.settings.seed)
    A, B = tube.jacobian_samples(em, g, np.array(design.settings.theta_vertices))
    from seaway.planning.rampc.lmis import contraction_factors

    assert contraction_factors(design.P, design.K, A, B).max() <= design.rho * (1 + 1e-6)
    assert np.all(np.linalg.eigvalsh(design.P) > 0)


def test_tightening_constants_bound_every_row(design):
    rng = np.random.default_rng(0)
    Lc = np.linalg.cholesky(design.P)
    z = rng.normal(size=(5000, 6))
    z /= np.linalg.norm(z, axis=1)[:, None]
    e = z @ np.linalg.inv(Lc)                     # ||e||_P = 1
    ek = np.hstack([e, e @ design.K.T])
    worst = np.abs(ek @ design.L_s.T).max(axis=0)
    assert np.all(worst <= design.eps_s * (1 + 1e-9))
    assert np.all(worst >= 0.9 * design.eps_s)     # and they are not loose
    pos = np.abs(e[:, :2] @ np.array([np.cos(0.7), np.sin(0.7)]))
    assert pos.max() <= design.eps_o * (1 + 1e-9)
    assert np.abs(e[:, 2]).max() <= design.eps_psi * (1 + 1e-9)


def test_disturbance_and_noise_norms(design):
    rng = np.random.default_rng(1)
    d = rng.uniform(-1, 1, (4000, 6)) * design.d_box
    T = frame_rotation(rng.uniform(-np.pi, np.pi, 4000))
    dd = np.einsum("nij,nj->ni", T, d)
    assert np.sqrt(np.einsum("ni,ij,nj->n", dd, design.P, dd)).max() <= design.d_bar
    n = rng.uniform(-1, 1, (4000, 6)) * np.array(design.settings.noise)
    nn = np.einsum("nij,nj->ni", T, n)
    assert np.sqrt(np.einsum("ni,ij,nj->n", nn, design.P, nn)).max() <= design.n_bar
    assert design.d_bar > 0.9 * np.sqrt(design.d_box @ design.P @ design.d_box) * 0.5


def test_tube_bounds_sampled_perturbed_trajectories(design, model, em):
    """Open loop: nominal x_bar under f_bar with theta_bar; true system with theta in
    theta_bar + eta B_inf, a disturbance in D and the plant's finer RK4, fed back by
    f = f_bar + K e. Then ||e_k||_P <= delta_k of (6.27) with w of (6.7e), through the
    input gains c_G (the contraction is certified at every theta of the fault set, so no
    L_B term)."""
    from seaway.planning.rampc.linearization import error_model

    plant = error_model(model, design.settings.dt_s, design.settings.plant_substeps)
    rng = np.random.default_rng(2)
    th_bar, eta = np.full(3, 0.9), 0.1
    Af, bf = force_box(model.params)
    t_bar = thruster_force_bound(model.params)
    N = 40
    for _ in range(12):
        x_bar = np.array([0.0, 0.0, rng.uniform(-np.pi, np.pi), 0.8, 0.0, 0.0])
        psi0 = x_bar[2]
        f0 = np.array([3.6, 0.0, 3.6, 0.0, 0.0]) + rng.uniform(-0.02, 0.02, 5)
        f_bar = f0.copy()
        assert np.all(Af @ f_bar <= bf)
        theta = th_bar + eta * rng.uniform(-1, 1, 3)
        x = x_bar.copy()
        delta = 0.0
        for _k in range(N):
            e = frame_error(x, x_bar)[0]
            assert np.sqrt(e @ design.P @ e) <= delta + 1e-9
            assert abs(x[5]) < design.settings.yaw_rate_max and abs(x[4]) < design.settings.sway_max
            f = f_bar + design.K @ e
            d = rng.uniform(-1, 1, 6) * np.array(design.settings.disturbance)
            x = np.asarray(plant.step(x, f, theta)).ravel() + d
            w = design.mixed_uncertainty(np.full(3, eta), f_bar, t_bar)
            delta = design.rho * delta + float(w)
            x_bar = np.asarray(em.step(x_bar, f_bar, th_bar)).ravel()
            # the hull is directionally unstable: the nominal inputs hold its heading
            hold = np.array([x_bar[0], x_bar[1], psi0, 0.8, 0.0, 0.0])
            f_bar = f0 + design.K @ frame_error(x_bar, hold)[0]
            assert np.all(Af @ f_bar <= bf)


def test_cached_design_round_trips(model, tmp_path, monkeypatch, design):
    monkeypatch.setenv("SEAWAY_CACHE", str(tmp_path))
    path = tube.design_path(model, design.settings)
    path.parent.mkdir(parents=True)
    import json

    path.write_text(json.dumps(design.to_json()))
    again = tube.load_or_design(model, design.settings)          # read, not recomputed
    np.testing.assert_array_equal(again.P, design.P)
    assert again.rho == design.rho and again.settings == design.settings
    assert again.row_names == design.row_names


def test_bad_settings_are_refused():
    with pytest.raises(ValueError, match="one bound per state"):
        tube.DesignSettings(disturbance=(0.1, 0.1))
    with pytest.raises(ValueError, match="positive extent"):
        tube.DesignSettings(surge=(1.0, 0.5))


def test_design_command_reports_and_refuses_bad_bounds(model, tmp_path, monkeypatch, design,
                                                       capsys):
    import json

    from seaway.cli import main

    assert main(["design", "--disturbance", "1,2,3"]) == 2
    assert "--disturbance needs six non-negative numbers" in capsys.readouterr().err
    # a cached design is read and summarized, and written where asked
    monkeypatch.setenv("SEAWAY_CACHE", str(tmp_path))
    s = tube.DesignSettings(grid_points=40)
    path = tube.design_path(model, s)
    path.parent.mkdir(parents=True)
    path.write_text(json.dumps({**design.to_json(), "settings": __import__(
        "dataclasses").asdict(s)}))
    out = tmp_path / "d.json"
    assert main(["design", "--quiet", "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert f"rho {design.rho:.4f}" in text and str(path) in text
    assert json.loads(out.read_text())["rho"] == design.rho


def test_fault_plan_designs_leave_their_thruster_idle(quiet_designs, model):
    """Thruster i's contingency design: K never commands thruster i, so its force rows are
    not tightened, and the contraction still holds at the healthy vertex and at its loss."""
    from seaway.planning.rampc.forces import FORCE_THRUSTER
    from seaway.planning.rampc.linearization import error_model

    idx = np.asarray(FORCE_THRUSTER)
    for i, name in enumerate(("left", "right", "bow")):
        d = quiet_designs[name]
        assert d.settings.idle_thruster == i
        np.testing.assert_allclose(d.K[idx == i], 0.0, atol=1e-9)
        own = [j for j, row in enumerate(d.L_s) if np.any(row[6:]) and
               not np.any(row[6:][idx != i])]
        assert own and np.all(d.eps_s[own] < 1e-6), (name, d.eps_s[own])
        em = error_model(model, d.settings.dt_s, d.settings.substeps)
        g = tube.grid(model, d.settings, 200, seed=99)
        A, B = tube.jacobian_samples(em, g, np.array(d.settings.theta_vertices))
        assert contraction_factors(d.P, d.K, A, B).max() <= d.rho * 1.05
