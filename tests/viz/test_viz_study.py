"""The study figures: Fig. 7 (tuning), Table 1 as a figure, Fig. 11a, from hand-made tables."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
from _viz_checks import (
    draws_into_given_axes,
    errorbar,
    is_own_figure,
    legend_labels,
    line,
    xy,
)

from railldv.studies.analysis import OptimalSpeed
from railldv.viz.study import plot_performance, plot_speed_characteristics, plot_tuning


@pytest.fixture
def tuning() -> pd.DataFrame:
    rows = []
    for sweep, values in (("spike_percent", (25.0, 10.0, 40.0)), ("ar_order", (20, 5))):
        for i, v in enumerate(values):
            rows.append({"sweep": sweep, "spike_percent": v if sweep == "spike_percent" else 25.0,
                         "ar_order": v if sweep == "ar_order" else 20,
                         "vibration_corr_mean": 0.9 - 0.01 * i, "vibration_corr_std": 0.02,
                         "noise_corr_mean": 0.8 - 0.02 * i, "noise_corr_std": 0.03,
                         "vibration_rms_error_m_s_mean": 1e-4 * (i + 1),
                         "noise_rms_error_m_s_mean": 2e-4 * (i + 1),
                         "cpu_time_s_mean": 3e-3 * (i + 1)})
    return pd.DataFrame(rows)


@pytest.fixture
def performance() -> pd.DataFrame:
    speeds = np.array([5.0, 10.0, 20.0])
    return pd.concat([pd.DataFrame({
        "method": method, "speed_kmh": speeds, "vibration_corr_mean": base - 0.01 * speeds,
        "vibration_corr_std": 0.05, "noise_corr_mean": base - 0.02 * speeds,
        "noise_corr_std": 0.04}) for method, base in (("separation", 0.95), ("raw", 0.5))])


@pytest.fixture
def snr_rows() -> pd.DataFrame:
    rng = np.random.default_rng(1)
    speeds = np.repeat([4.0, 12.0, 20.0], 3)
    return pd.DataFrame({"speed_kmh": speeds, "sleeper": np.tile([0, 1, 2], 3),
                         "rms_vibration_full_m_s": 1e-3 * (1 + rng.random(9)),
                         "rms_vibration_ldv_m_s": 8e-4 * (1 + rng.random(9)),
                         "rms_noise_m_s": 1e-4 * speeds * (1 + 0.1 * rng.random(9)),
                         "snr_db": 10 + rng.random(9), "snr_estimated_db": 9 + rng.random(9)})


def test_tuning_errors_and_cpu_time_in_milliunits(tuning):
    fig = plot_tuning(tuning)
    is_own_figure(fig, (8.8, 8.4), 130)
    grid = np.array(fig.axes).reshape(3, 2)
    for col, sweep in enumerate(("spike_percent", "ar_order")):
        part = tuning[tuning["sweep"] == sweep].sort_values(sweep)
        x, corr, std = errorbar(grid[0, col], "vibration")
        np.testing.assert_array_equal(x, part[sweep])
        np.testing.assert_allclose(corr, part["vibration_corr_mean"])
        np.testing.assert_allclose(std, part["vibration_corr_std"])
        np.testing.assert_allclose(xy(line(grid[1, col], "noise"))[1],
                                   part["noise_rms_error_m_s_mean"] * 1e3)
        np.testing.assert_allclose(xy(line(grid[1, col], "vibration"))[1],
                                   part["vibration_rms_error_m_s_mean"] * 1e3)
        np.testing.assert_allclose(xy(grid[2, col].get_lines()[0])[1],
                                   part["cpu_time_s_mean"] * 1e3)
        assert legend_labels(grid[0, col]) == legend_labels(grid[1, col]) == ["vibration", "noise"]
    assert grid[1, 0].get_ylabel() == "RMS error [mm/s]"
    assert grid[0, 0].get_ylabel() == "correlation [-]"
    assert grid[2, 0].get_ylabel() == "CPU time per segment [ms]"
    assert [ax.get_xlabel() for ax in grid[2]] == ["P% (p_A = 20)", "p_A (P% = 25)"]


def test_equal_rms_errors_are_one_curve_that_says_so(tuning):
    # x0 = x2 + xi: the separation's two errors are equal, drawn once and named
    same = tuning.assign(noise_rms_error_m_s_mean=tuning["vibration_rms_error_m_s_mean"])
    grid = np.array(plot_tuning(same).axes).reshape(3, 2)
    for ax in grid[1]:
        assert legend_labels(ax) == ["vibration = noise\n(x0 = x2 + xi: equal errors)"]
        assert len(ax.get_lines()) == 1


def test_tuning_right_column_labels_clear_the_left_panels(tuning):
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    fig = plot_tuning(tuning)
    canvas = FigureCanvasAgg(fig)
    canvas.draw()
    renderer = canvas.get_renderer()
    grid = np.array(fig.axes).reshape(3, 2)
    for row in grid:
        left_panel = row[0].get_window_extent(renderer)
        label = row[1].yaxis.label.get_window_extent(renderer)
        assert label.x0 > left_panel.x1, (label.x0, left_panel.x1)


def test_performance_per_method_beside_the_paper(performance, table_1):
    fig = plot_performance(performance, table_1)
    is_own_figure(fig, (11, 4.2), 130)
    vib, noise = fig.axes
    ours = performance[performance["method"] == "separation"]
    x, y, std = errorbar(noise, "paper's method (Steps 1-3)")
    np.testing.assert_array_equal(x, ours["speed_kmh"])
    np.testing.assert_allclose(y, ours["noise_corr_mean"])
    np.testing.assert_allclose(std, ours["noise_corr_std"])
    np.testing.assert_allclose(errorbar(vib, "paper, Table 1")[1], table_1["vibration_corr_mean"])
    assert set(legend_labels(noise)) == {"paper's method (Steps 1-3)", "raw", "paper, Table 1"}
    assert vib.get_ylabel() == "Pearson correlation" and vib.get_xlabel() == "speed [km/h]"
    assert noise.get_xlabel() == "speed [km/h]"
    assert [ax.get_title() for ax in fig.axes] == ["vibration vs truth", "noise vs truth"]
    # one series per method plus the paper's, on both panels
    assert all(len([c for c in ax.containers if hasattr(c, "has_yerr")]) == 3 for ax in fig.axes)


def test_speed_characteristics_mean_and_std_in_mm_per_s(snr_rows):
    optimum = OptimalSpeed(optimal_speed_kmh=12.0, median_snr_db=-3.0, band_low_kmh=10.0,
                           band_high_kmh=14.0, band_level=0.9, bootstrap_share_at_optimum=0.6)
    fig = plot_speed_characteristics(snr_rows, optimum=optimum)
    is_own_figure(fig, (9, 6.6), 130)
    grouped = snr_rows.groupby("speed_kmh")
    for ax, column in zip(fig.axes, ("rms_vibration_full_m_s", "rms_vibration_ldv_m_s",
                                     "rms_noise_m_s"), strict=False):
        x, y, half = errorbar(ax, index=0)
        np.testing.assert_array_equal(x, [4.0, 12.0, 20.0])
        np.testing.assert_allclose(y, grouped[column].mean() * 1e3)
        np.testing.assert_allclose(half, grouped[column].std() * 1e3)
        assert ax.get_ylabel() == "RMS velocity [mm/s]"
    assert [ax.get_xlabel() for ax in fig.axes[2:]] == ["speed [km/h]"] * 2
    snr = fig.axes[3]
    assert snr.get_ylabel() == "SNR [dB]"
    np.testing.assert_allclose(errorbar(snr, "true")[1], grouped["snr_db"].mean())
    assert legend_labels(snr) == ["90 % band 10–14 km/h", "optimal speed 12 km/h", "true",
                                  "estimated by separation"]
    np.testing.assert_allclose(errorbar(snr, "estimated by separation")[1],
                               grouped["snr_estimated_db"].mean())
    assert snr.get_xlabel() == "speed [km/h]"
    (span,) = snr.patches
    (x0, _), (x1, _) = snr.transData.inverted().transform(span.get_extents().get_points())
    np.testing.assert_allclose([x0, x1], [10.0, 14.0])
    (best,) = [ln for ln in snr.get_lines() if ln.get_label() == "optimal speed 12 km/h"]
    np.testing.assert_allclose(best.get_xdata(), [12.0, 12.0])


def test_a_band_of_one_speed_still_shows_on_the_plot(snr_rows):
    optimum = OptimalSpeed(optimal_speed_kmh=4.0, median_snr_db=-3.0, band_low_kmh=4.0,
                           band_high_kmh=4.0, band_level=0.9, bootstrap_share_at_optimum=1.0)
    snr = plot_speed_characteristics(snr_rows, optimum=optimum).axes[3]
    labels = legend_labels(snr)
    assert labels[0] == "optimal speed 4 km/h\n(band: this speed only)"
    (best,) = [ln for ln in snr.get_lines() if ln.get_label() == labels[0]]
    np.testing.assert_allclose(best.get_xdata(), [4.0, 4.0])  # drawn where it is


def test_draw_into_given_axes(tuning, performance, snr_rows):
    draws_into_given_axes(lambda **kw: plot_tuning(tuning, **kw), 3, 2)
    draws_into_given_axes(lambda **kw: plot_performance(performance, None, **kw), 1, 2)
    draws_into_given_axes(lambda **kw: plot_speed_characteristics(snr_rows, **kw), 2, 2)
