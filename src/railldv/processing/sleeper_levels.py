"""The raw LDV level while the spot is on each sleeper, per band (the Eq. 6 windows).

The passage level of :mod:`railldv.processing.transfer` averages the LDV velocity's PSD
over the whole pitch (one sleeper spacing). The sleeper's own vibration is seen only
while the spot is on its top surface, the width d of a spacing d_s (0.22 of 0.6 m for
the ``ballasted`` preset); between sleepers the spot is on ballast, which moves much
less, while the speckle noise is the same everywhere. So over the pitch about two
thirds of the samples are noise with little vibration, and they dilute exactly the
difference that marks a missing rail pad: a sleeper that barely moves (measured in
the simulator at 20 km/h, in the sleeper windows of a development line: in 80-111 Hz
the sound sleepers' vibration stands 2.6 dB above the noise and a missing pad's 20 dB
below its neighbours').

Here each band's level is the mean square of the band-passed LDV velocity over the
sleeper window only, |t - t_c| <= d / (2 v) (Eq. 6's window of the sleeper), as a mean
PSD over the band (mean square / the filter's noise bandwidth, so white noise reads its
PSD) so it reads like the passage bands [dB re 1 (m/s)^2/Hz]. The band-pass is a
4th-order Butterworth run forwards and backwards (zero phase, so the window is not
shifted), over the sleeper's pitch with one
more pitch on each side (at least 0.1 s), so that the filter's start-up has died out
inside the window.
A mean square rather than a Welch PSD: the window is only about two periods of the
lowest band edge long (40 ms at 20 km/h), too short to average segments.

The bands end far below an LDV's sampling rate (300 Hz of 100 kHz on ``ballasted``), so
each sleeper's stretch is first decimated by an integer factor q to at least
:data:`DECIMATED_RATE_FACTOR` times the top band edge (a zero-phase polyphase FIR,
``resample_poly``, flat in the bands), and the band-passes run at fs / q. The window's
mean square is then over every q-th sample of a signal band-limited far below the
decimated Nyquist frequency. On the bench recording (580 sleepers, 100 kHz) this made
the levels 6x cheaper (4.0 s to 0.6 s of CPU), so that ``railldv process`` no longer
doubles its time for them.
"""

from __future__ import annotations

import itertools

import numpy as np
from scipy.signal import butter, firwin, resample_poly, sosfilt_zi, sosfreqz

from railldv.separation.filters import sosfiltfilt_odd

#: Order of the Butterworth band-passes (forwards and backwards: twice this, zero phase).
BAND_ORDER = 4
#: Fewest samples of a sleeper window for a level [samples].
MIN_WINDOW_SAMPLES = 16
#: Least signal filtered on each side of a window [s], so that at high speed, where a
#: pitch is short, the filters' start-up still has time to die out. Not complete in the
#: narrowest band: against filtering a whole run of sleepers at once, the 80-111 Hz
#: level differed by 0.014 dB (median), 0.08 dB (95 %), 0.44 dB (worst of 240) on a
#: development recording at 20 km/h; the other bands by < 0.007 dB (95 %).
SETTLE_S = 0.1
#: The band-passes run at a rate of at least this multiple of the top band edge [-].
DECIMATED_RATE_FACTOR = 10.0


def decimation_factor(fs_hz: float, top_edge_hz: float) -> int:
    """The integer q with fs / q >= DECIMATED_RATE_FACTOR x the top band edge (1: none)."""
    return max(1, int(fs_hz // (DECIMATED_RATE_FACTOR * top_edge_hz)))


def decimation_filter(q: int) -> np.ndarray:
    """``resample_poly``'s own anti-alias FIR for a factor q (Kaiser, beta 5, 20 q + 1
    taps), designed once instead of at every sleeper."""
    return firwin(20 * q + 1, 1.0 / q, window=("kaiser", 5.0))


def band_filters(fs_hz: float, edges_hz: np.ndarray) -> list[np.ndarray]:
    """Second-order sections of each band's Butterworth band-pass."""
    return [butter(BAND_ORDER, [lo, hi], "bandpass", fs=fs_hz, output="sos")
            for lo, hi in itertools.pairwise(np.asarray(edges_hz, float))]


def _edge(sos: np.ndarray) -> int:
    """sosfiltfilt's default odd extension: 3 x its taps (2 n_sections + 1, less the
    zero coefficients at the sections' ends) [samples]."""
    return 3 * (2 * sos.shape[0] + 1 - min(int((sos[:, 2] == 0).sum()),
                                           int((sos[:, 5] == 0).sum())))


def zero_phase(sos: np.ndarray, zi: np.ndarray, x: np.ndarray,
               edge: int | None = None) -> np.ndarray:
    """``scipy.signal.sosfiltfilt(sos, x)`` (odd extension of 3 (2 n_sections + 1)
    samples, steady-state start), with its start state ``zi = sosfilt_zi(sos)`` computed
    once per band rather than at every sleeper; the filtering itself is the separation's
    :func:`~railldv.separation.filters.sosfiltfilt_odd` (scipy's recursion, the same to the
    last bit, without ``sosfilt``'s per-call checks). ``x`` must be longer than the odd
    extension (``edge`` samples, :func:`_edge` of ``sos`` unless given), as sosfiltfilt's
    padding requires."""
    edge = _edge(sos) if edge is None else edge
    if np.size(x) <= edge:
        raise ValueError(f"zero_phase: the signal must be longer than the edge ({edge} "
                         "samples of odd extension)")
    return sosfiltfilt_odd(sos, zi, np.ascontiguousarray(x, float), edge)


def equivalent_bandwidth_hz(sos: np.ndarray, fs_hz: float) -> float:
    """Noise bandwidth of ``sos`` run forwards and backwards: the integral of |H(f)|^4
    over 0..fs/2 [Hz] (white noise of PSD S comes out with mean square S x this)."""
    freq, h = sosfreqz(sos, worN=1 << 16, fs=fs_hz)
    return float(np.trapezoid(np.abs(h) ** 4, freq))


def track_window(centre_s: float, speed_m_s: float, length_m: float, t0_s: float,
                 fs_hz: float) -> tuple[int, int] | None:
    """The samples of the ``length_m`` of track centred on a sleeper passing at
    ``centre_s`` at ``speed_m_s``: (the first sample at or after its start, the last at
    or before its end) on a channel starting at ``t0_s``; None when the centre or the
    speed is unknown."""
    if not (np.isfinite(centre_s) and np.isfinite(speed_m_s) and speed_m_s > 0):
        return None
    half_s = length_m / 2.0 / speed_m_s
    return (int(np.ceil((centre_s - half_s - t0_s) * fs_hz)),
            int(np.floor((centre_s + half_s - t0_s) * fs_hz)))


def sleeper_window_levels(velocity: np.ndarray, fs_hz: float, t0_s: float,
                          centre_times_s: np.ndarray, speeds_m_s: np.ndarray,
                          width_m: float, spacing_m: float,
                          edges_hz: np.ndarray) -> np.ndarray:
    """Per sleeper (rows) and band (columns): the signal's mean PSD over the band while
    the spot is on the sleeper [dB re 1 unit^2/Hz]; NaN where the window is outside the
    record, too short, or the centre or speed is unknown.

    ``velocity`` is the recording's samples (a numpy array or a lazy view that slices);
    ``centre_times_s`` and ``speeds_m_s`` each sleeper's centre time on its clock and
    speed; ``width_m`` the sleeper's top width d, ``spacing_m`` d_s.
    """
    return window_levels(velocity, fs_hz, t0_s, centre_times_s, speeds_m_s, width_m,
                         spacing_m, edges_hz)[0]


def window_levels(signal: np.ndarray, fs_hz: float, t0_s: float,
                  centre_times_s: np.ndarray, speeds_m_s: np.ndarray, width_m: float,
                  spacing_m: float, edges_hz: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The band levels of :func:`sleeper_window_levels` on the sleeper, and over the
    ballast of the same pitch (d / 2 < |x - x_c| <= d_s / 2), each (n, n_bands)."""
    edges = np.asarray(edges_hz, float)
    q = decimation_factor(fs_hz, float(edges[-1]))
    sos = band_filters(fs_hz / q, edges)
    fir = decimation_filter(q) if q > 1 else None
    starts = [sosfilt_zi(sections) for sections in sos]
    width_hz = [equivalent_bandwidth_hz(sections, fs_hz / q) for sections in sos]
    edge = [_edge(sections) for sections in sos]
    on = np.full((len(centre_times_s), edges.size - 1), np.nan)
    off = on.copy()
    total = int(signal.shape[0])
    for i, (tc, v) in enumerate(zip(centre_times_s, speeds_m_s, strict=True)):
        if not (np.isfinite(tc) and np.isfinite(v) and v > 0):
            continue
        centre = (tc - t0_s) * fs_hz
        half_on = width_m / 2.0 / v * fs_hz
        half_pitch = spacing_m / 2.0 / v * fs_hz
        # the pitch and one more on each side, and at least SETTLE_S
        reach = max(1.5 * spacing_m / v, SETTLE_S) * fs_hz
        lo, hi = int(np.floor(centre - reach)), int(np.ceil(centre + reach))
        a, b = int(np.ceil(centre - half_on)), int(np.floor(centre + half_on)) + 1
        pa, pb = int(np.ceil(centre - half_pitch)), int(np.floor(centre + half_pitch)) + 1
        if lo < 0 or hi > total or b - a < MIN_WINDOW_SAMPLES:
            continue
        x = np.asarray(signal[lo:hi], float)
        x = x - x.mean()
        if q > 1:  # sample j of the decimated stretch is sample lo + j q
            x = resample_poly(x, 1, q, window=fir)
        # the windows' samples on the decimated grid (the first at or after each start)
        on_at = slice(-(-(a - lo) // q), -(-(b - lo) // q))
        ballast_at = np.r_[-(-(pa - lo) // q):on_at.start, on_at.stop:-(-(pb - lo) // q)]
        if x.size <= max(edge):
            continue  # shorter than the filters' edge (an LDV far below 10x the band)
        x = np.ascontiguousarray(x)
        for k, sections in enumerate(sos):
            y2 = zero_phase(sections, starts[k], x, edge[k]) ** 2
            with np.errstate(divide="ignore", invalid="ignore"):
                on[i, k] = 10.0 * np.log10(np.mean(y2[on_at]) / width_hz[k])
                off[i, k] = 10.0 * np.log10(np.mean(y2[ballast_at]) / width_hz[k])
    return on, off
