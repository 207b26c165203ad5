"""Figures of a recording (Figs. 9c-d, 10, 11b-c, 8 and the synthetic truth) from known data."""

from __future__ import annotations

import itertools
from types import SimpleNamespace

import numpy as np
import pandas as pd
import pytest
from _viz_checks import (
    draws_into_given_axes,
    is_own_figure,
    legend_labels,
    line,
    xy,
)

from railldv import separate
from railldv.config import load_config
from railldv.recording import Channel
from railldv.results import QualityFlag
from railldv.viz.recording import (
    plot_along_line,
    plot_sleeper_details,
    plot_speed_boxplots,
    plot_speed_spectrum,
    plot_synthetic_truth,
    plot_trackside,
    strip_levels,
)

N = 12
SINE_HZ = {3: 140.0, 9: 220.0}  # the vibration of the two detailed sleepers


@pytest.fixture
def sleepers() -> pd.DataFrame:
    rng = np.random.default_rng(3)
    flags = np.zeros(N, dtype=np.int64)
    flags[2], flags[7] = QualityFlag.NO_RESULT, QualityFlag.NEAR_REFERENCE | QualityFlag.EDGE
    frame = pd.DataFrame({"sleeper": np.arange(N), "speed_kmh": np.linspace(11.0, 19.0, N),
                          "dominant_frequency_hz": 150 + 10 * rng.random(N),
                          "rms_vibration_m_s": 1e-3 * (1 + rng.random(N)),
                          "rms_noise_m_s": 2e-4 * (1 + rng.random(N)),
                          "snr_db": 12 + rng.random(N), "flags": flags})
    # The left-out sleepers carry values far outside the others: drawn, they would show.
    frame.loc[[2, 7], ["rms_vibration_m_s", "rms_noise_m_s", "snr_db"]] = 1.0
    return frame


def test_speed_spectrum_levels_in_db_re_1_mm_per_s(sleepers):
    freq = np.linspace(0.0, 500.0, 51)
    spectra = 1e-4 * (1 + np.arange(N)[:, None] + np.arange(51)[None, :])
    spectra[0, 0] = 0.0  # no level: drawn blank, not -inf
    fig = plot_speed_spectrum(sleepers, spectra, freq, 100.0, 300.0, title="rec")
    is_own_figure(fig, (11, 6), 120)
    top, bottom, colourbar = fig.axes
    np.testing.assert_allclose(xy(top.get_lines()[0])[1], sleepers["speed_kmh"])
    level = np.asarray(bottom.images[0].get_array(), float)
    with np.errstate(divide="ignore"):
        expected = 20 * np.log10(spectra * 1e3).T
    assert np.isnan(level[0, 0])
    np.testing.assert_allclose(level[1:, :], expected[1:, :])
    assert colourbar.get_ylabel() == "amplitude of x1 [dB re 1 mm/s]"
    dots = line(bottom, "dominant frequency in [f_L, f_H]")
    np.testing.assert_allclose(xy(dots)[1], sleepers["dominant_frequency_hz"])
    assert sorted(ln.get_ydata()[0] for ln in bottom.get_lines() if ln is not dots) == [100, 300]
    assert legend_labels(bottom) == ["dominant frequency in [f_L, f_H]"]
    assert (top.get_ylabel(), bottom.get_ylabel()) == ("speed [km/h]", "frequency [Hz]")
    assert bottom.get_xlabel() == "sleeper number"
    assert fig.get_suptitle() == "rec"


def test_a_long_strip_is_averaged_to_the_figure_columns():
    # 10 sleepers into 4 columns of 2-3 sleepers: each column is the level of the mean
    # amplitude of its sleepers, those without a spectrum (NaN or 0) left out.
    spectra = np.array([[1.0, 2.0], [3.0, np.nan], [2.0, 0.0], [4.0, 4.0], [6.0, 8.0],
                        [1.0, 1.0], [3.0, 3.0], [np.nan, np.nan], [5.0, 5.0], [7.0, 9.0]],
                       np.float32) * 1e-3
    level = strip_levels(spectra, max_columns=4)
    means = np.array([[2.0, 2.0], [4.0, 6.0], [2.0, 2.0], [6.0, 7.0]])  # edges 0 2 5 7 10
    np.testing.assert_allclose(level, 20 * np.log10(means))
    assert np.all(np.isnan(strip_levels(np.full((5, 3), np.nan, np.float32), max_columns=2)))
    # Up to max_columns sleepers: one column each, the level of its own spectrum.
    short = strip_levels(spectra[:4], max_columns=4)
    with np.errstate(divide="ignore"):
        np.testing.assert_array_equal(short[:2], 20 * np.log10(spectra[:2].astype(float) * 1e3))


def test_a_long_recording_draws_a_point_per_column_not_per_sleeper():
    # 5000 sleepers > 2048 columns: per column (edges of linspace(0, 5000, 2049)) the mean
    # speed, its range, the median dominant frequency, at the column's middle sleeper.
    n = 5000
    rng = np.random.default_rng(5)
    frame = pd.DataFrame({"sleeper": np.arange(n), "speed_kmh": 10 + 10 * rng.random(n),
                          "dominant_frequency_hz": 100 + 100 * rng.random(n)})
    frame.loc[:1, "dominant_frequency_hz"] = np.nan  # the first column (0, 1) has none
    frame.loc[3, "dominant_frequency_hz"] = np.nan  # one of the second (2, 3): left out
    fig = plot_speed_spectrum(frame, np.full((2048, 5), 1e-3), np.linspace(0, 500, 5),
                              100.0, 300.0)
    top, bottom, _ = fig.axes
    x, speed = xy(top.get_lines()[0])
    edges = np.linspace(0, n, 2049).astype(int)
    columns = [slice(a, b) for a, b in itertools.pairwise(edges)]
    values = frame["speed_kmh"].to_numpy()
    np.testing.assert_allclose(x, [(c.start + c.stop - 1) / 2 for c in columns])
    np.testing.assert_allclose(speed, [values[c].mean() for c in columns], rtol=1e-12)
    band = top.collections[0].get_paths()[0].vertices[:, 1]
    assert band.min() == pytest.approx(values.min()) and band.max() == pytest.approx(values.max())
    dots = line(bottom, "dominant frequency in [f_L, f_H] (median per column)")
    dominant = frame["dominant_frequency_hz"].to_numpy()
    assert np.isnan(xy(dots)[1][0])
    np.testing.assert_allclose(xy(dots)[1][1:], [np.nanmedian(dominant[c]) for c in columns[1:]])


def test_boxplots_leave_out_flagged_sleepers_and_show_mm_per_s(sleepers):
    fig = plot_speed_boxplots(sleepers, 4.0)
    is_own_figure(fig, (12.5, 4), 120)
    usable = sleepers.drop(index=[2, 7])
    centres = np.unique((np.floor(usable["speed_kmh"] / 4.0) + 0.5) * 4.0)
    for ax, (column, scale) in zip(fig.axes, (("rms_vibration_m_s", 1e3), ("rms_noise_m_s", 1e3),
                                              ("snr_db", 1.0)), strict=True):
        # the key's proxy artists carry no data
        drawn = np.concatenate([xy(ln)[1] for ln in ax.get_lines() if len(ln.get_ydata())])
        values = usable[column].to_numpy() * scale
        # whiskers and fliers reach the extreme values of the sleepers shown
        np.testing.assert_allclose([drawn.min(), drawn.max()], [values.min(), values.max()])
        # caps and medians: horizontal segments centred on each bin
        flat = [xy(ln) for ln in ax.get_lines() if len(ln.get_ydata()) == 2]
        positions = {round(float(x.mean()), 6) for x, y in flat if y[0] == y[1]}
        assert positions == set(centres)
        assert ax.get_xlabel() == "speed [km/h]"
    assert [ax.get_title() for ax in fig.axes] == [
        "RMS sleeper vibration", "RMS speckle noise", "SNR (Eq. 13)"]
    assert [ax.get_ylabel() for ax in fig.axes] == [
        "RMS velocity [mm/s]", "RMS velocity [mm/s]", "SNR [dB]"]


def test_boxplots_key_their_marks_and_count_every_sleeper(sleepers):
    fig = plot_speed_boxplots(sleepers, 4.0)
    labels = legend_labels(fig.axes[0])
    assert labels[:2] == ["median", "mean"] and "box: quartiles; whiskers: 1.5 IQR" in labels
    # the key's marks are the drawn ones: median line colour, mean marker
    ax = fig.axes[0]
    key = {h.get_label(): h for h in ax.get_legend().legend_handles}
    medians = [ln for ln in ax.get_lines() if ln.get_color() == key["median"].get_color()
               and len(ln.get_xdata()) == 2]
    means = [ln for ln in ax.get_lines() if ln.get_marker() == key["mean"].get_marker()
             and len(ln.get_xdata()) == 1]
    assert medians and means
    usable = len(sleepers) - 2
    assert (f"{usable} of {len(sleepers)} sleepers (2 without a result or near a reference "
            "object left out), 4 km/h bins") in fig.get_suptitle()


def _trackside() -> pd.DataFrame:
    return pd.DataFrame({"speed_kmh": [10.0, 15.0, 20.0], "correlation": [0.9, 0.8, 0.7],
                         "correlation_weighted": [0.92, 0.85, 0.75],
                         "rms_trackside_velocity": [1e-3, 2e-3, 3e-3],
                         "rms_vibration_centre": [1.1e-3, 1.9e-3, 3.2e-3]})


def test_trackside_rms_in_mm_per_s():
    trackside = _trackside()
    fig = plot_trackside(trackside)
    is_own_figure(fig, (12, 4), 120)
    left, right = fig.axes
    np.testing.assert_allclose(xy(line(left, "centre segment"))[1], trackside["correlation"])
    assert legend_labels(left) == ["centre segment", "weighted over offset segments"]
    np.testing.assert_allclose(xy(line(left, "weighted over offset segments"))[1],
                               trackside["correlation_weighted"])
    assert (left.get_xlabel(), left.get_ylabel()) == ("speed [km/h]", "Pearson correlation")
    assert len(right.get_lines()) == 2  # the sleepers and the 1:1 line
    x, y = xy(right.get_lines()[0])
    np.testing.assert_allclose(x, trackside["rms_trackside_velocity"] * 1e3)
    np.testing.assert_allclose(y, trackside["rms_vibration_centre"] * 1e3)
    np.testing.assert_allclose(xy(right.get_lines()[1])[1], [0, 3.2])  # the 1:1 line
    assert right.get_xlabel().endswith("[mm/s]") and right.get_ylabel().endswith("[mm/s]")


@pytest.fixture(scope="module")
def details():
    fs = 20e3
    params = load_config("ballasted").separation
    out = []
    for sleeper, speed in ((3, 11.0), (9, 19.0)):
        t = 2.0 + np.arange(600) / fs
        noise = 1e-4 * np.random.default_rng(sleeper).standard_normal(t.size)
        x = 1e-3 * np.sin(2 * np.pi * SINE_HZ[sleeper] * t) + noise
        out.append({"sleeper": sleeper, "speed_kmh": speed, "time_s": t,
                    "separation": separate(x, fs, params)})
    return out


def test_sleeper_details_in_mm_per_s_over_ms(details):
    fig = plot_sleeper_details(details)
    is_own_figure(fig, (12, 6.8), 120)
    grid = np.array(fig.axes).reshape(2, 3)
    for (ax_t, ax_v, ax_f), item in zip(grid, details, strict=True):
        sep, t = item["separation"], item["time_s"]
        for ax, name, label in ((ax_t, "raw", "raw x0"), (ax_t, "noise", "noise xi"),
                                (ax_v, "imputed", "imputed x1"),
                                (ax_v, "vibration", "vibration x2")):
            x, y = xy(line(ax, label))
            np.testing.assert_allclose(x, (t - t[0]) * 1e3)
            np.testing.assert_allclose(y, getattr(sep, name) * 1e3)
        # the vibration has a panel of its own, not under the noise; every signal its colour
        assert legend_labels(ax_t) == ["raw x0", "noise xi"]
        assert legend_labels(ax_v) == ["imputed x1", "vibration x2"]
        colours = {ln.get_label(): ln.get_color() for ln in ax_f.get_lines()
                   if not ln.get_label().startswith("_")}
        assert len(set(colours.values())) == 4, colours
        assert ax_v.get_ylabel() == "velocity [mm/s]"
        f, a = xy(line(ax_f, "vibration x2"))
        assert f.max() <= 2.5 * sep.params.f_high_hz
        # the 1 mm/s sine: its frequency and amplitude, in mm/s
        assert abs(f[np.argmax(a)] - SINE_HZ[item["sleeper"]]) < 5
        assert 0.7 < a.max() < 1.1
        assert ax_t.get_ylabel() == "velocity [mm/s]" and ax_f.get_ylabel() == "amplitude [mm/s]"
        assert ax_t.get_title().startswith(
            f"sleeper {item['sleeper']} at {item['speed_kmh']:.1f} km/h")


def _synthetic():
    fs = 1e3
    n_sleepers = 6
    truth = {"speed_kmh": np.linspace(10, 20, n_sleepers),
             "rms_vibration": np.linspace(1e-3, 2e-3, n_sleepers),
             "rms_noise": np.linspace(1e-4, 3e-4, n_sleepers),
             "snr_db": np.linspace(10, 15, n_sleepers), "snr_db_weighted": np.linspace(11, 16, 6),
             "ldv_sleeper_times_s": np.linspace(1.0, 2.0, n_sleepers)}
    velocity = 1e-3 * np.sin(np.arange(3000) / 10)
    return SimpleNamespace(truth=truth, recording_id="syn", ldv_velocity=Channel(
        velocity, fs, "m/s", t0_s=0.5))


def test_synthetic_truth_in_mm_per_s():
    rec = _synthetic()
    fig = plot_synthetic_truth(rec, excerpt_s=0.5)
    is_own_figure(fig, (11, 9), 120)
    speed, rms, snr, excerpt = fig.axes
    np.testing.assert_allclose(xy(speed.get_lines()[0])[1], rec.truth["speed_kmh"])
    np.testing.assert_allclose(xy(line(rms, "sleeper vibration"))[1],
                               rec.truth["rms_vibration"] * 1e3)
    np.testing.assert_allclose(xy(line(rms, "speckle noise"))[1], rec.truth["rms_noise"] * 1e3)
    assert legend_labels(rms) == ["sleeper vibration", "speckle noise"]
    assert len(legend_labels(snr)) == 2
    t, v = xy(excerpt.get_lines()[0])
    # 0.5 s around the middle sleeper (t = 1.6 s) on the LDV clock that starts at 0.5 s
    lo = int((1.6 - 0.25 - 0.5) * 1e3)
    np.testing.assert_allclose(t, 0.5 + np.arange(lo, lo + 500) / 1e3)
    np.testing.assert_allclose(v, rec.ldv_velocity.data[lo:lo + 500] * 1e3)
    assert rms.get_ylabel().endswith("[mm/s]") and excerpt.get_ylabel() == "LDV velocity [mm/s]"
    assert (speed.get_ylabel(), snr.get_ylabel()) == ("speed [km/h]", "true SNR [dB]")
    assert (snr.get_xlabel(), excerpt.get_xlabel()) == ("sleeper number", "time, LDV clock [s]")
    np.testing.assert_allclose(xy(line(snr, "centre segment"))[1], rec.truth["snr_db"])


def test_draw_into_given_axes(sleepers, details):
    spectra = np.full((N, 5), 1e-3)
    fig = draws_into_given_axes(lambda **kw: plot_speed_spectrum(
        sleepers, spectra, np.arange(5.0), 1.0, 3.0, **kw), 2, 1, extra_axes=1)
    assert fig.axes[-1].get_ylabel() == "amplitude of x1 [dB re 1 mm/s]"  # the colour bar
    draws_into_given_axes(lambda **kw: plot_speed_boxplots(sleepers, 4.0, **kw), 1, 3)
    draws_into_given_axes(lambda **kw: plot_trackside(_trackside(), **kw), 1, 2)
    draws_into_given_axes(lambda **kw: plot_sleeper_details(details, **kw), 2, 3)
    draws_into_given_axes(lambda **kw: plot_synthetic_truth(_synthetic(), **kw), 4, 1)


def test_along_line_is_drawn_against_chainage_in_km(sleepers):
    down = sleepers.assign(chainage_m=12_345.0 - 0.6 * sleepers["sleeper"],  # direction -1
                           position_uncertainty_m=np.linspace(0.001, 0.004, N),
                           weight_width_m=np.linspace(0.0008, 0.0035, N))
    fig = plot_along_line(down, title="rec")
    is_own_figure(fig, (11, 5), 120)
    top, bottom = fig.axes
    ok = np.setdiff1d(np.arange(N), [2, 7])  # flagged sleepers drawn grey, apart
    x, y = xy(top.get_lines()[0])
    np.testing.assert_allclose(x, (12_345.0 - 0.6 * ok) / 1e3)
    np.testing.assert_allclose(y, down["snr_db"].to_numpy()[ok])
    np.testing.assert_allclose(xy(top.get_lines()[1])[0], (12_345.0 - 0.6 * np.array([2, 7]))
                               / 1e3)
    assert bottom.get_xlabel() == "position along the line, chainage [km]"
    np.testing.assert_allclose(xy(bottom.get_lines()[0])[1], np.linspace(1.0, 4.0, N))
    np.testing.assert_allclose(xy(bottom.get_lines()[1])[1], np.linspace(0.8, 3.5, N))
    assert bottom.get_ylabel() == "along track [mm]"
    # Without a chainage the sleeper number is the axis, and says so.
    blind = down.assign(chainage_m=np.nan)
    assert plot_along_line(blind).axes[1].get_xlabel() == "sleeper number (no chainage given)"
    draws_into_given_axes(lambda **kw: plot_along_line(down, **kw), 2, 1)
