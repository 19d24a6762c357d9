"""Figures 4.3-4.7 draw from a run and its diagnosis record."""

import numpy as np
import pytest

from seaway.viz.active_fdi import (
    arr_figure,
    diagnosis_series,
    thrust_figure,
    trajectory_events_figure,
)


def test_figures_draw_and_show_the_events(right_fault_run, tmp_path):
    res, diag = right_fault_run
    hist, ev = diag.history, diag.events
    fig = arr_figure(res, hist, ev)
    assert len(fig.axes) == 6
    labels = [t.get_text() for t in fig.axes[0].get_legend().get_texts()]
    assert any(s.startswith("detected") for s in labels)
    assert any(s.startswith("isolated: right") for s in labels)
    fig.savefig(tmp_path / "arr.png")
    fig = thrust_figure(res, hist, ev)
    labels = [t.get_text() for t in fig.axes[0].get_legend().get_texts()]
    assert any("applied" in s for s in labels)          # the faulty tau_r^F is drawn
    fig.savefig(tmp_path / "thrust.png")
    trajectory_events_figure(res, ev).savefig(tmp_path / "traj.png")
    assert all((tmp_path / f).stat().st_size > 10_000 for f in ("arr.png", "thrust.png",
                                                                  "traj.png"))


def test_series_decisions_are_the_latched_violations(right_fault_run):
    res, diag = right_fault_run
    s = diagnosis_series(res, diag.history)
    assert np.all(np.diff(s["D"], axis=0) >= 0)
    first_u = s["t"][np.argmax(s["D"][:, 3])]
    assert first_u == pytest.approx(diag.events["first_violation"]["u"])
    # the loop keeps Health.flags as diag_* logs: the same series without the history
    logged = diagnosis_series(res)
    np.testing.assert_array_equal(logged["D"][1:], s["D"])
    np.testing.assert_allclose(logged["eps"][1:], s["eps"])
