"""The quasi-static sleeper velocity: window means against closed forms, body removed."""

from __future__ import annotations

import numpy as np
import pytest

from railldv.processing import quasi_static
from railldv.processing.quasi_static import block_means, body_velocity, sleeper_mean_velocity
from railldv.rng import generator

FS = 20_000.0
SPEED = 20.0 / 3.6
WIDTH, SPACING = 0.22, 0.6
BODY_HZ, BODY_M_S = 11.0, 2.5e-3  # the simulated LDV head's strongest motion


def _line(n_sleepers: int):
    centres = (np.arange(n_sleepers) + 3) * SPACING / SPEED
    t = np.arange(int((n_sleepers + 6) * SPACING / SPEED * FS)) / FS
    return centres, t


def _on_sleeper(t, centres, values):
    """values[i] while the spot is on sleeper i (|t - t_i| <= d / 2v), 0 elsewhere."""
    out = np.zeros_like(t)
    for tc, v in zip(centres, values, strict=True):
        out[np.abs(t - tc) <= WIDTH / 2 / SPEED] = v
    return out


def test_block_means_over_chunks_are_the_plain_means(monkeypatch):
    rng = generator(1, "test-qs-blocks")
    x = rng.standard_normal((1003, 2))
    monkeypatch.setattr(quasi_static, "CHUNK_ROWS", 64)  # chunks of 60 rows: 17 of them
    np.testing.assert_allclose(block_means(x, 10), x[:1000].mean(axis=1).reshape(-1, 10)
                               .mean(axis=1), rtol=0, atol=1e-15)


def test_body_velocity_is_the_integral_of_its_acceleration():
    t = np.arange(int(20 * FS)) / FS
    w = 2 * np.pi * BODY_HZ
    acc = np.column_stack([BODY_M_S * w * np.cos(w * t)] * 2)
    vel, rate = body_velocity(acc, FS)
    assert rate == pytest.approx(1000.0)
    expect = block_means(BODY_M_S * np.sin(w * t), int(FS // 1000))
    inner = slice(int(2 * rate), int(18 * rate))  # the FFT integration's ends left out
    np.testing.assert_allclose(vel[inner], expect[inner], atol=0.01 * BODY_M_S)


def test_window_mean_reads_each_sleepers_velocity_and_removes_the_body():
    """Sleeper i moves at u_i while the spot is on it, the ballast at 0.3 u_i (a different
    value just outside the window: a window one sample too wide or the pitch reads it),
    under speckle-like noise and an 11 Hz head motion that the accelerometers see."""
    n = 30
    centres, t = _line(n)
    rng = generator(2, "test-qs-window")
    u = 1e-3 * (1.2 + 0.2 * rng.standard_normal(n))
    u[12] = 1e-4  # a missing pad hardly moves
    ballast = 0.3 * np.interp(t, centres, u)
    on = _on_sleeper(t, centres, np.ones(n)) > 0
    w = 2 * np.pi * BODY_HZ
    head = BODY_M_S * np.sin(w * t + 0.4)
    noise = 2e-3 * rng.standard_normal(t.size)
    ldv = np.where(on, _on_sleeper(t, centres, u), ballast) + head + noise
    acc = BODY_M_S * w * np.cos(w * t + 0.4)[:, None] + 0.01 * rng.standard_normal((t.size, 2))
    body = (*body_velocity(acc, FS), 0.0)
    speeds = np.full(n, SPEED)
    got = sleeper_mean_velocity(ldv, FS, 0.0, centres, speeds, WIDTH, body)
    window = int(WIDTH / SPEED * FS)
    tolerance = 4 * 2e-3 / np.sqrt(window)  # the noise's mean over the window, 4 sigma
    np.testing.assert_allclose(got, u, atol=tolerance)
    assert np.argmin(got) == 12
    # without the body's velocity the head motion biases the means by up to its amplitude
    raw = sleeper_mean_velocity(ldv, FS, 0.0, centres, speeds, WIDTH)
    assert np.max(np.abs(raw - u)) > 5 * tolerance


def test_windows_outside_the_record_or_without_speed_are_nan():
    centres, t = _line(5)
    x = np.ones(t.size)
    centres = centres.copy()
    centres[0] = -1.0
    speeds = np.array([SPEED, np.nan, SPEED, 0.0, SPEED])
    got = sleeper_mean_velocity(x, FS, 0.0, centres, speeds, WIDTH)
    assert np.isnan(got[[0, 1, 3]]).all()
    np.testing.assert_allclose(got[[2, 4]], 1.0)


@pytest.mark.parametrize("columns", [1, 2, 3, 7, 8, 11])
def test_block_means_of_several_sensors_are_numpys_to_the_last_bit(columns):
    x = generator(8, "rows").standard_normal((4000, columns))
    x *= 10.0 ** generator(9, "rows").uniform(-3, 3, x.shape)
    x[:10] = -0.0  # numpy's row mean of -0.0 is +0.0
    expect = x.mean(axis=1).reshape(-1, 10).mean(axis=1)
    np.testing.assert_array_equal(block_means(x, 10).view(np.uint64), expect.view(np.uint64))
