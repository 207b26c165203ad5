"""Test signals for the separation tests: ARIMA series and a sleeper-like LDV signal.

There is no speckle simulator on this branch, so the LDV-like signal is built
here: a damped multi-mode sleeper vibration (260 Hz, 720 Hz, 1.4 kHz; about
1 mm/s) plus speckle-like noise made of sparse, short, heavy-tailed spikes
(log-normal amplitudes, random sign, Gaussian shapes 0.3-2 samples wide) and a
Student-t (3 degrees of freedom) background. Every draw comes from
``railldv.rng.generator``.
"""

from __future__ import annotations

import numpy as np
from scipy import signal

from railldv.rng import generator

FS_HZ = 100e3

REGIMES = {
    # sparse, wider spikes (low train speed)
    "low": {"spikes_per_ms": 1.5, "max_width": 2.0, "spike_mm_s": 3.0, "background_mm_s": 0.15},
    # frequent, narrow, larger spikes (high train speed)
    "high": {"spikes_per_ms": 5.0, "max_width": 1.0, "spike_mm_s": 6.0, "background_mm_s": 0.3},
}


def simulate_arima(ar, ma, d, n, seed, sigma=1.0, burn=500):
    """An ARIMA(p, d, q) series of length n (innovation std ``sigma``)."""
    rng = generator(seed, "arima-test")
    eps = sigma * rng.standard_normal(n + burn)
    w = signal.lfilter(np.r_[1.0, ma], np.r_[1.0, -np.asarray(ar, float)], eps)[burn:]
    for _ in range(d):
        w = np.cumsum(w)
    return w


def sleeper_signal(n, seed, regime="low", fs_hz=FS_HZ):
    """(vibration, noise) in m/s, each of length n."""
    cfg = REGIMES[regime]
    rng = generator(seed, "sleeper-signal", regime, n)
    t = np.arange(n) / fs_hz
    dur = n / fs_hz
    vib = np.zeros(n)
    n_hits = max(2, round(dur / 2e-3))
    for f_hz, zeta, amp in ((260.0, 0.06, 1.0), (720.0, 0.04, 0.6), (1400.0, 0.03, 0.35)):
        w = 2 * np.pi * f_hz
        for _ in range(n_hits):
            tau = t - rng.uniform(-0.2, 1.0) * dur
            env = np.where(tau >= 0, np.exp(-zeta * w * np.clip(tau, 0, None)), 0.0)
            vib += amp * rng.uniform(0.5, 1.0) * env * np.sin(w * tau + rng.uniform(0, 2 * np.pi))
    vib *= 1e-3
    noise = np.zeros(n)
    idx = np.arange(n)
    for centre in rng.uniform(0, n, rng.poisson(cfg["spikes_per_ms"] * dur * 1e3)):
        width = rng.uniform(0.3, cfg["max_width"])
        amp = rng.choice([-1.0, 1.0]) * np.exp(rng.normal(np.log(cfg["spike_mm_s"] * 1e-3), 0.7))
        lo, hi = max(0, int(centre - 8 * width) - 1), min(n, int(centre + 8 * width) + 2)
        noise[lo:hi] += amp * np.exp(-0.5 * ((idx[lo:hi] - centre) / width) ** 2)
    noise += cfg["background_mm_s"] * 1e-3 * rng.standard_t(3, n)
    return vib, noise
