"""The run figure: four labelled panels with units, the series it shows."""

from __future__ import annotations

import io

import numpy as np
from matplotlib.figure import Figure

from flatbrake.experiments.run import run_scenario
from flatbrake.report.plots import plot_result


def test_plot_result_panels_and_data() -> None:
    r = run_scenario("emergency-dry", overrides=["initial_speed_kmh=40"])
    fig = plot_result(r)
    assert isinstance(fig, Figure)
    axes = fig.axes
    assert len(axes) == 4
    assert [a.get_ylabel() for a in axes] == ["speed (m/s)", "slip (-)", "brake torque (N m)",
                                             "deceleration (m/s$^2$)"]
    assert axes[-1].get_xlabel() == "time (s)"
    vx_line = axes[0].get_lines()[0]
    np.testing.assert_array_equal(vx_line.get_ydata(), r.vehicle["vx"])
    np.testing.assert_array_equal(axes[2].get_lines()[0].get_ydata(), r.wheels["brake_torque"][:, 0])
    assert "emergency-dry" in fig.get_suptitle()
    buf = io.BytesIO()
    fig.savefig(buf, format="png")   # renders without a display (no pyplot involved)
    assert buf.getvalue()[:4] == b"\x89PNG"


def test_decimate_keeps_every_extreme_per_pixel_column() -> None:
    from flatbrake.report.plots import decimate

    t = np.linspace(0.0, 10.0, 20001)
    noisy = np.sin(t) + np.where(np.arange(t.size) % 997 == 0, 5.0, 0.0)   # isolated spikes
    ramp = t.copy()
    td, (nd, rd) = decimate(t, [noisy, ramp], 500)
    assert len(td) <= 4 * 500 + 2 and td[0] == t[0] and td[-1] == t[-1]
    assert np.all(np.diff(td) > 0)
    assert set(np.flatnonzero(noisy == 5.0 + np.sin(t))) <= set(np.searchsorted(t, td))   # every spike kept
    assert nd.max() == noisy.max() and nd.min() == noisy.min()
    np.testing.assert_array_equal(rd, td)                  # columns stay aligned with the times
    short_t, (short,) = decimate(t[:800], [noisy[:800]], 500)
    assert short_t is t[:800] or np.array_equal(short_t, t[:800])
    assert np.array_equal(short, noisy[:800])
