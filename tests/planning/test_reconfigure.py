"""Active isolation's cost switch (4.22): the planner steers an azimuth to the angle a
diagnoser asks for (Health.reconfigure), and back when the request is withdrawn."""

import numpy as np
import pytest

from seaway.paths import waypoint_path
from seaway.planning.mpcc import MPCCPlanner, MPCCSettings
from seaway.planning.problem import ProblemSize
from seaway.sim.loop import SimConfig, simulate
from seaway.types import Health

TARGET = -0.025822          # alpha_r0 of CyberShip II (docs/diagnosis_active.md)


class _Requests:
    """A diagnoser that asks for alpha_r = TARGET between 2 s and 6 s."""

    def update(self, t, u_prev, y_prev, y):
        return Health(reconfigure={"alpha_r": TARGET} if 2.0 <= t < 6.0 else {})


def _run(model, backend, honour=True):
    path = waypoint_path([[0.0, 0.0], [60.0, 30.0]])    # heading ~27 deg: azimuths busy
    planner = MPCCPlanner(model, path, 1.0, 0.25, MPCCSettings(
        size=ProblemSize(horizon=20, max_ships=1), backend=backend,
        honour_reconfigure=honour))
    x0 = np.array([0.0, 0.0, 0.0, 0.8, 0.0, 0.0])
    return simulate("reconf", model, x0, path, [], planner,
                    SimConfig(duration_s=9.0, dt_s=0.25), _Requests())


@pytest.mark.parametrize("backend", ["rti", "ipopt"])
def test_requested_azimuth_is_held_then_released(model, backend):
    res = _run(model, backend)
    a_r = res.u[:, 4]
    held = (res.t >= 3.0) & (res.t < 6.0)
    assert np.all(np.abs(a_r[held] - TARGET) < 0.02), np.abs(a_r[held] - TARGET).max()
    assert np.all(np.array(res.logs["reconfigured"])[held] == 1.0)
    # the left azimuth and the rule constraints stay free: the ASV keeps steering
    assert np.ptp(res.u[(res.t >= 2.0) & (res.t < 6.0), 3]) > 0.0
    # before the request the right azimuth was turning the ship, away from the target
    early = res.t < 2.0
    assert np.abs(a_r[early] - TARGET).max() > 0.05
    assert res.logs["reconfigured"][-1] == 0.0


def test_request_ignored_when_the_option_is_off(model):
    res = _run(model, "rti", honour=False)
    assert not any(res.logs["reconfigured"])
    turning = (res.t >= 3.0) & (res.t <= 5.0)
    assert np.abs(res.u[turning, 4] - TARGET).min() > 0.1    # it kept turning with it
