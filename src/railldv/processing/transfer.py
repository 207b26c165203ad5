"""Per-sleeper passage spectra of the raw LDV, and force-normalised transfer functions
(after Zeng, Núñez et al. 2023) where the recording has a force proxy.

Passage level. Over each sleeper's passage window (its pitch: the spot within half a
sleeper spacing of the sleeper's centre) the Welch PSD of the recorded LDV velocity, in
the bands of the spectral features. It is the sleeper's vibration plus the speckle noise,
nothing separated; the noise is about the same on every sleeper at one speed, so a
sleeper that vibrates much less than its neighbours (a missing pad: the force reaches it
through a spring 50 times softer) reads lower than them.

Transfer function.
Where a recording has a force proxy (``/train/contact_force_n``, the wheel-rail contact
force on the LDV's samples), the sleeper's vibration can be divided by what drives it.
Over the same window the H1 estimator

    H1(f) = S_FX(f) / S_FF(f),   gamma^2(f) = |S_FX|^2 / (S_FF S_XX)

is formed from Welch-averaged auto- and cross-spectra (Hann segments, half overlapping,
each segment's mean removed, so the static wheel load drops out). X is the LDV velocity,
F the force. H1 is unbiased by noise on X that is uncorrelated with F (speckle noise, the
LDV body's vibration), which only lowers the coherence gamma^2; its normalised random
error is sqrt(1 - gamma^2) / (|gamma| sqrt(2 n_d)) over n_d segments (Bendat & Piersol,
Random Data, Eq. 9.90), reported as the level's 1-sigma in dB.

Per sleeper and band (the spectral features' bands over [f_L, f_H]): the level
10 log10 of the mean |H1|^2 over the band's frequencies [dB re 1 (m/s)/N], the mean
coherence, and the level's uncertainty [dB]. A sleeper whose pad is missing is nearly
decoupled from the rail: the force reaches it through a spring 50 times softer, so its
level drops by tens of dB whatever the wheel load does.

Decimation. The bands end far below an LDV's sampling rate (300 Hz of 100 kHz on
``ballasted``), so each pitch (with the anti-alias filter's half length on each side)
is first decimated by an integer q, as :mod:`railldv.processing.sleeper_levels` does,
to at least ``DECIMATED_RATE_FACTOR`` times the top band edge, and the spectra are
estimated at fs / q. q divides the full-rate segment length, so the segments last as
long and the frequency bins are the same as at the full rate.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np
from scipy.signal import csd, get_window, resample_poly, welch

from railldv.errors import InvalidParameterError
from railldv.processing.sleeper_levels import (
    decimation_factor,
    decimation_filter,
    track_window,
)

#: Segments last this many periods of the band's lowest frequency (bin spacing f_lo / 2).
SEGMENT_PERIODS = 2.0
#: Fewest segments (half overlapping) a passage window must hold for an estimate.
MIN_SEGMENTS = 3


@dataclass(frozen=True, eq=False)
class TransferEstimate:
    """H1 = S_FX / S_FF, its coherence and the number of averaged segments."""

    freq_hz: np.ndarray
    h1: np.ndarray  # complex, response units per N
    coherence: np.ndarray  # gamma^2 in [0, 1]
    n_segments: int

    def level_sigma_db(self) -> np.ndarray:
        """1-sigma of 20 log10 |H1| from the coherence [dB] (Bendat & Piersol)."""
        g2 = np.clip(self.coherence, 1e-12, 1.0)
        eps = np.sqrt(1.0 - g2) / (np.sqrt(g2) * np.sqrt(2.0 * self.n_segments))
        return 20.0 / np.log(10.0) * eps


def _welch_kwargs(fs_hz: float, nperseg: int) -> dict:
    """Hann segments, half overlapping, each segment's mean removed."""
    return {"fs": fs_hz, "window": "hann", "nperseg": nperseg, "noverlap": nperseg // 2,
            "detrend": "constant"}


def _n_segments(n_samples: int, nperseg: int) -> int:
    """Half-overlapping segments of ``nperseg`` in ``n_samples``."""
    return 1 + (n_samples - nperseg) // (nperseg - nperseg // 2)


def h1_transfer(response: np.ndarray, force: np.ndarray, fs_hz: float,
                nperseg: int, *, response_psd: np.ndarray | None = None) -> TransferEstimate:
    """H1 estimate of the transfer from ``force`` to ``response`` (same samples);
    ``response_psd`` is the response's Welch PSD with these settings, when already known."""
    x = np.asarray(response, float)
    f = np.asarray(force, float)
    if x.shape != f.shape or x.ndim != 1:
        raise InvalidParameterError(f"response {x.shape} and force {f.shape} must be 1-D "
                                    "and of one length")
    if not 8 <= nperseg <= x.size:
        raise InvalidParameterError(f"nperseg must lie in 8..{x.size}, got {nperseg}")
    kw = _welch_kwargs(fs_hz, nperseg)
    freq, s_ff = welch(f, **kw)
    s_xx = welch(x, **kw)[1] if response_psd is None else response_psd
    _, s_fx = csd(f, x, **kw)  # scipy: E[conj(F) X]
    with np.errstate(divide="ignore", invalid="ignore"):
        h1 = s_fx / s_ff
        coherence = np.clip(np.abs(s_fx) ** 2 / (s_ff * s_xx), 0.0, 1.0)
    return TransferEstimate(freq, h1, coherence, _n_segments(x.size, nperseg))


@dataclass(frozen=True, eq=False)
class SleeperTransfer:
    """Per sleeper (rows) and band (columns): the LDV velocity's level over the pitch
    [dB re 1 (m/s)^2/Hz] and, with a force, the transfer level [dB re 1 (m/s)/N], its
    coherence and uncertainty [dB]; NaN where the window was too short or outside the
    record (the transfer arrays also where there was no force)."""

    edges_hz: np.ndarray
    ldv_db: np.ndarray
    level_db: np.ndarray
    coherence: np.ndarray
    sigma_db: np.ndarray
    n_segments: np.ndarray


def segment_samples(fs_hz: float, f_low_hz: float) -> int:
    """Welch segment length: :data:`SEGMENT_PERIODS` periods of ``f_low_hz`` [samples]."""
    return max(8, round(SEGMENT_PERIODS * fs_hz / f_low_hz))


def welch_decimation(fs_hz: float, nperseg: int, top_edge_hz: float) -> int:
    """The largest divisor q of the full-rate segment length ``nperseg`` with fs / q at
    least the rate :func:`decimation_factor` allows for ``top_edge_hz`` (1: none), and
    at least 8 samples a segment."""
    limit = min(decimation_factor(fs_hz, top_edge_hz), nperseg // 8)
    return max(q for q in range(1, max(limit, 1) + 1) if nperseg % q == 0)


def welch_psd(x: np.ndarray, fs_hz: float, nperseg: int) -> tuple[np.ndarray, np.ndarray]:
    """``scipy.signal.welch(x, **_welch_kwargs(fs_hz, nperseg))`` (one-sided density,
    Hann segments half overlapping, each segment's mean removed) in a few numpy calls:
    on a pitch of about a hundred decimated samples scipy's general machinery cost
    more than the spectrum itself."""
    window = get_window("hann", nperseg)
    step = nperseg - nperseg // 2
    segments = np.lib.stride_tricks.sliding_window_view(x, nperseg)[::step]
    segments = segments - segments.mean(axis=1, keepdims=True)
    psd = np.mean(np.abs(np.fft.rfft(segments * window, axis=1)) ** 2, axis=0)
    psd /= fs_hz * float(window @ window)
    psd[1: None if nperseg % 2 else -1] *= 2.0  # one-sided: not DC, not an even Nyquist
    return np.fft.rfftfreq(nperseg, 1.0 / fs_hz), psd


def _decimated(signal: np.ndarray, a: int, b: int, q: int,
               fir: np.ndarray | None) -> np.ndarray:
    """Samples a:b of ``signal``, decimated by q: sample j is the filtered sample a + j q
    (the filter's half length read on each side, where the record has it)."""
    if fir is None:
        return np.asarray(signal[a:b], float)
    half = fir.size // 2
    lo, hi = max(a - half, 0), min(b + half, int(signal.shape[0]))
    x = resample_poly(np.asarray(signal[lo:hi], float), 1, q, window=fir)
    first = -(-(a - lo) // q)  # the first decimated sample at or after a
    return x[first: first + (b - a) // q]


def sleeper_transfer(velocity: np.ndarray, force: np.ndarray | None, fs_hz: float,
                     t0_s: float, centre_times_s: np.ndarray, speeds_m_s: np.ndarray,
                     spacing_m: float, edges_hz: np.ndarray) -> SleeperTransfer:
    """Welch spectra over each sleeper's pitch (centre +- spacing / 2 / speed), in bands
    ``edges_hz``: the LDV velocity's PSD level and, with ``force``, H1 and its coherence.

    ``velocity`` and ``force`` are the recording's samples (numpy arrays or lazy views
    that slice); ``centre_times_s`` and ``speeds_m_s`` each sleeper's centre time on their
    clock and speed.
    """
    edges = np.asarray(edges_hz, float)
    n, n_bands = len(centre_times_s), len(edges) - 1
    out = {k: np.full((n, n_bands), np.nan) for k in ("ldv", "level", "coh", "sigma")}
    n_seg = np.zeros(n, np.int64)
    nperseg = segment_samples(fs_hz, edges[0])
    q = welch_decimation(fs_hz, nperseg, float(edges[-1]))
    fir = decimation_filter(q) if q > 1 else None
    bands: list[np.ndarray] | None = None  # the same bins for every sleeper (one nperseg)
    total = int(velocity.shape[0])
    for i, (tc, v) in enumerate(zip(centre_times_s, speeds_m_s, strict=True)):
        window = track_window(tc, v, spacing_m, t0_s, fs_hz)
        if window is None:
            continue
        a, b = window
        if a < 0 or b > total or b - a < nperseg * (MIN_SEGMENTS + 1) // 2:
            continue
        x = _decimated(velocity, a, b, q, fir)
        freq, s_xx = welch_psd(x, fs_hz / q, nperseg // q)
        if bands is None:
            bands = [(freq >= lo) & (freq <= hi) for lo, hi in itertools.pairwise(edges)]
        with np.errstate(divide="ignore"):
            out["ldv"][i] = [10.0 * np.log10(s_xx[m].mean()) if m.any() else np.nan
                             for m in bands]
        n_seg[i] = _n_segments(x.size, nperseg // q)
        if force is not None:
            est = h1_transfer(x, _decimated(force, a, b, q, fir), fs_hz / q, nperseg // q,
                              response_psd=s_xx)
            _band_transfer(est, bands, out, i)
    return SleeperTransfer(edges, out["ldv"], out["level"], out["coh"], out["sigma"], n_seg)


def _band_transfer(est: TransferEstimate, bands: list[np.ndarray], out: dict, i: int) -> None:
    """Row ``i`` of the band transfer levels, coherences and uncertainties."""
    sigma = est.level_sigma_db()
    for k, inside in enumerate(bands):
        gain = np.abs(est.h1[inside]) ** 2
        if inside.any() and np.all(np.isfinite(gain)) and gain.mean() > 0:
            out["level"][i, k] = 10.0 * np.log10(gain.mean())
            out["coh"][i, k] = est.coherence[inside].mean()
            # the bins' errors are about independent: the band mean's 1-sigma
            out["sigma"][i, k] = float(np.sqrt(np.mean(sigma[inside] ** 2) / inside.sum()))
