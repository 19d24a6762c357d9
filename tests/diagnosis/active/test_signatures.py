"""Fault Jacobian (4.20), signature matrices (tables 4.1, 4.2) and nulling angles (4.21)."""

import math

import numpy as np
import pytest

from seaway.diagnosis.active.signatures import fault_jacobian, nulling_angle, signatures

TABLE_4_1 = np.array([[1, 1, 0],      # E_u: l, r, b
                      [1, 1, 1],      # E_v
                      [1, 1, 1]])     # E_r
TABLE_4_2A = np.array([[1, 1, 0], [0, 1, 1], [1, 1, 1]])     # F_l^R: left pinned
TABLE_4_2B = np.array([[1, 1, 0], [1, 0, 1], [1, 1, 1]])     # F_r^R: right pinned


def test_signature_matrix_is_table_4_1(model):
    sig = signatures(model)
    np.testing.assert_array_equal(sig.F, TABLE_4_1)
    # rows x, y, psi are insensitive (4.20), so the FSMX keeps u, v, r only
    np.testing.assert_array_equal(sig.full[:3], np.zeros((3, 3)))
    np.testing.assert_array_equal(sig.full[3:], TABLE_4_1)
    # the two stern azimuths look alike: that is why isolation must be active
    np.testing.assert_array_equal(sig.F[:, 0], sig.F[:, 1])


def test_reconfigured_signatures_are_table_4_2(model):
    sig = signatures(model)
    np.testing.assert_array_equal(sig.reconfigured["left"], TABLE_4_2A)
    np.testing.assert_array_equal(sig.reconfigured["right"], TABLE_4_2B)
    # after reconfiguration the three columns are distinct
    cols = {tuple(c) for c in sig.reconfigured["right"].T}
    assert len(cols) == 3


def test_jacobian_is_the_input_map_derived_from_the_model(model):
    """d/dtheta of the continuous dynamics, by finite differences of f_cont."""
    J = fault_jacobian(model)
    rng = np.random.default_rng(3)
    x = np.array([1.0, 2.0, 0.3, 0.8, 0.05, -0.1])
    for _ in range(5):
        u = rng.uniform([-4, -4, -2, -1.5, -1.5], [8, 8, 2, 1.5, 1.5])
        fd = np.column_stack([
            (model.xdot(x, u, np.ones(3) + 1e-6 * e) - model.xdot(x, u, np.ones(3))) / 1e-6
            for e in np.eye(3)])
        np.testing.assert_allclose(np.asarray(J(u)), fd, atol=1e-6)


def test_nulling_angle_by_hand(model):
    """g~_vr = tau_r [Minv_vv sin a + Minv_vr (-w cos a - l sin a)] = 0 (4.21), with
    Minv of the 2x2 block [[m - Y_vdot, m x_g - Y_rdot], [m x_g - N_vdot, I_z - N_rdot]]:
    tan a = -M23 w / (M33 + M23 l) = -(1.0948 * 0.078) / (2.76 + 1.0948 * 0.499)."""
    p = model.params
    m23 = p.m_kg * p.xg_m - p.Y_rdot            # 23.8 * 0.046 = 1.0948
    m33 = p.Iz_kgm2 - p.N_rdot                  # 1.76 + 1 = 2.76
    assert m23 == pytest.approx(1.0948) and m33 == pytest.approx(2.76)
    hand = -math.atan(m23 * p.w_lr_m / (m33 + m23 * p.l_lr_m))
    assert hand == pytest.approx(-0.025822, abs=1e-6)
    assert nulling_angle(model, "right") == pytest.approx(hand, abs=1e-12)
    assert nulling_angle(model, "left") == pytest.approx(-hand, abs=1e-12)   # mirror image
    with pytest.raises(ValueError):
        nulling_angle(model, "bow")


@pytest.mark.parametrize("tau_r", [-4.0, 0.7, 4.0, 8.0])
def test_nulling_angle_removes_the_right_thruster_from_sway_only(model, tau_r):
    """At alpha_r^0 the right azimuth's sway acceleration vanishes for any thrust (checked on
    the full dynamics, not the Jacobian), while its surge and yaw effects remain."""
    a0 = signatures(model).nulling_angle["right"]
    x = np.array([0.0, 0.0, 0.2, 1.0, 0.03, 0.05])
    u = np.array([3.0, tau_r, 0.5, 0.2, a0])
    healthy = model.xdot(x, u)
    lost = model.xdot(x, u, np.array([1.0, 0.0, 1.0]))     # right thruster gone
    diff = healthy - lost                                   # the right thruster's share
    assert abs(diff[4]) < 1e-12 * abs(tau_r)                # sway: nulled
    assert abs(diff[3]) > 0.01 * abs(tau_r)                 # surge: tau_r cos a0 / M11
    assert abs(diff[5]) > 0.01 * abs(tau_r)                 # yaw: still there
    assert np.all(diff[:3] == 0)
    # a degree off the nulling angle the sway effect is back
    u_off = u.copy()
    u_off[4] = a0 + math.radians(1.0)
    d_off = model.xdot(x, u_off) - model.xdot(x, u_off, np.array([1.0, 0.0, 1.0]))
    assert abs(d_off[4]) > 1e-4 * abs(tau_r)
