"""Long synthetic field recordings (hours at 100 kHz), generated lazily chunk by chunk.

:func:`long_field_recording` returns a :class:`~railldv.recording.Recording`
whose LDV channel is a :class:`GeneratedSignal`: an array-like that computes the
samples of any slice on demand from the slice's fixed-size chunks (each chunk
from its own ``railldv.rng.generator(seed, ..., chunk)``), so the same samples
come out in any read order and :func:`~railldv.io.write_recording`
streams an hour of signal to disk in bounded memory. Used by the scale tests
and ``railldv bench scale``; :mod:`railldv.synthetic.simple` is the
one with a known per-sleeper truth.

Content: speed v(t) = v_mean + v_swing sin(2 pi t / T); on each sleeper (width
d around its centre) a sine of the sleeper's own frequency, amplitude and
phase; between sleepers a weaker 60 Hz ballast motion; speckle noise from one
``simulate_speckle`` bank at v_mean, read from a random offset per chunk and
scaled by v(t) / v_mean; a camera clock with offset and drift; reference
objects at a few sleeper midpoints. No body or trackside channels. With
``scattering`` the sleeper/ballast scattering of :mod:`railldv.speckle.surface`
adds dropout spikes (per chunk, from the chunk's own stream) and the signal
level is a second generated channel (``/ldv/signal_level``); ``camera=False``
leaves out the camera and the references.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from railldv.config import PROCESS_PRESET, load_config
from railldv.errors import InvalidParameterError
from railldv.recording import (
    LEVEL_UNITS,
    SAMPLE_CHUNK_ROWS,
    Channel,
    Recording,
    TrackGeometry,
)
from railldv.rng import generator
from railldv.speckle.surface import SurfaceScattering
from railldv.units import KMH_PER_MS

#: Sleepers of lead-in before the first camera sleeper.
LEAD_SLEEPERS = 2


@dataclass(frozen=True)
class LongFieldSpec:
    """Parameters of :func:`long_field_recording` (SI units, speeds in km/h)."""

    duration_s: float = 3600.0
    fs_hz: float = 100e3
    speed_mean_kmh: float = 20.0
    speed_swing_kmh: float = 8.0
    speed_period_s: float = 120.0
    sleeper_spacing_m: float = 0.6
    sleeper_width_m: float = 0.22
    vibration_rms_m_s: float = 8e-3
    frequency_range_hz: tuple[float, float] = (110.0, 250.0)
    noise_bank_s: float = 1.0
    clock_offset_s: float = 0.35
    clock_drift: float = 150e-6
    n_references: int = 5
    camera_jitter_s: float = 2e-4
    reference_jitter_s: float = 1e-4
    chainage_start_m: float | None = None
    direction: int = 1
    recording_id: str = "long-field"
    seed: int = 0
    scattering: SurfaceScattering | None = None
    camera: bool = True

    def __post_init__(self) -> None:
        if not (math.isfinite(self.duration_s) and self.duration_s >= 5.0):
            raise InvalidParameterError(f"duration_s must be >= 5 s, got {self.duration_s}")
        if not 0 <= self.speed_swing_kmh < self.speed_mean_kmh:
            raise InvalidParameterError("need 0 <= speed_swing_kmh < speed_mean_kmh")
        if not (self.camera_jitter_s >= 0 and self.reference_jitter_s >= 0):
            raise InvalidParameterError("clock jitter must be >= 0")


class _Motion:
    """Spot position x(t) = v0 t + a T / (2 pi) (1 - cos(2 pi t / T)) and its inverse."""

    def __init__(self, spec: LongFieldSpec) -> None:
        self.v0 = spec.speed_mean_kmh / KMH_PER_MS
        self.a = spec.speed_swing_kmh / KMH_PER_MS
        self.w = 2 * math.pi / spec.speed_period_s

    def x(self, t: np.ndarray) -> np.ndarray:
        return self.v0 * t + self.a / self.w * (1.0 - np.cos(self.w * t))

    def v(self, t: np.ndarray) -> np.ndarray:
        return self.v0 + self.a * np.sin(self.w * t)

    def time_at(self, x: np.ndarray) -> np.ndarray:
        t = np.asarray(x, float) / self.v0
        for _ in range(30):  # Newton; x(t) is strictly increasing (v > 0)
            t = t - (self.x(t) - x) / self.v(t)
        return t


class GeneratedSignal:
    """Read-only array-like (shape, dtype, slicing) of the LDV samples, made on demand."""

    def __init__(self, spec: LongFieldSpec) -> None:
        self.spec = spec
        self.motion = _Motion(spec)
        self.shape = (int(spec.duration_s * spec.fs_hz),)
        self.dtype = np.dtype(np.float32)
        self.ndim = 1
        length = self.motion.x(np.array(spec.duration_s))
        self.n_sleepers = int(length / spec.sleeper_spacing_m) - 2 * LEAD_SLEEPERS
        rng = generator(spec.seed, "long-field", "sleepers")
        self.freq = rng.uniform(*spec.frequency_range_hz, self.n_sleepers)
        self.amp = spec.vibration_rms_m_s * math.sqrt(2) * np.exp(
            0.5 * rng.standard_normal(self.n_sleepers))
        self.phase = rng.uniform(0, 2 * math.pi, self.n_sleepers)
        self._bank: np.ndarray | None = None
        self._cached: tuple[int, np.ndarray, np.ndarray | None] | None = None

    def __len__(self) -> int:
        return self.shape[0]

    def _noise_bank(self) -> np.ndarray:
        if self._bank is None:
            from railldv.speckle import simulate_speckle

            spec = self.spec
            self._bank = np.asarray(simulate_speckle(
                load_config(PROCESS_PRESET), spec.speed_mean_kmh, spec.noise_bank_s,
                fs_hz=spec.fs_hz, seed=spec.seed, task="long-field-bank"), float)
        return self._bank

    def chunk(self, c: int) -> np.ndarray:
        """Samples of generation chunk ``c`` (``SAMPLE_CHUNK_ROWS`` rows, the last shorter)."""
        return self._chunk(c)[0]

    def level_chunk(self, c: int) -> np.ndarray:
        """Signal level of generation chunk ``c`` (needs ``spec.scattering``)."""
        level = self._chunk(c)[1]
        if level is None:
            raise InvalidParameterError("this long recording has no scattering model")
        return level

    def _chunk(self, c: int) -> tuple[np.ndarray, np.ndarray | None]:
        if self._cached is not None and self._cached[0] == c:
            return self._cached[1], self._cached[2]
        spec, m = self.spec, self.motion
        lo = c * SAMPLE_CHUNK_ROWS
        hi = min(lo + SAMPLE_CHUNK_ROWS, self.shape[0])
        t = np.arange(lo, hi) / spec.fs_hz
        x = m.x(t) / spec.sleeper_spacing_m
        nearest = np.rint(x).astype(np.int64)
        k = nearest - LEAD_SLEEPERS
        on = ((np.abs(x - nearest) * spec.sleeper_spacing_m <= spec.sleeper_width_m / 2)
              & (k >= 0) & (k < self.n_sleepers))
        kk = np.clip(k, 0, self.n_sleepers - 1)
        out = np.where(on, self.amp[kk] * np.sin(2 * math.pi * self.freq[kk] * t
                                                 + self.phase[kk]),
                       0.25 * spec.vibration_rms_m_s * np.sin(2 * math.pi * 60.0 * t))
        bank = self._noise_bank()
        start = int(generator(spec.seed, "long-field", "noise", c).integers(0, bank.size))
        out += bank[(start + np.arange(hi - lo)) % bank.size] * (m.v(t) / m.v0)
        level = None
        if spec.scattering is not None:
            from railldv.synthetic.parts import ldv_surface

            surface = ldv_surface(m.x(t), m.v(t), spec.fs_hz, spec.sleeper_spacing_m,
                                  spec.sleeper_width_m, load_config(PROCESS_PRESET).speckle,
                                  spec.scattering, spec.seed, "long-field", c)
            out += surface.spikes_m_s
            level = surface.level
        data = out.astype(np.float32)
        self._cached = (c, data, level)
        return data, level

    def __getitem__(self, key: Any) -> np.ndarray:
        return _slice(self.chunk, self.shape[0], self.dtype, key)


def _slice(chunk: Any, n: int, dtype: np.dtype, key: Any) -> np.ndarray:
    """Samples ``key`` (a unit-step slice) from the generation chunks ``chunk(c)``."""
    if not isinstance(key, slice):
        raise TypeError("generated channels support slices only")
    lo, hi, step = key.indices(n)
    if step != 1:
        raise TypeError("generated channels support unit-step slices only")
    if hi <= lo:
        return np.zeros(0, dtype)
    first, last = lo // SAMPLE_CHUNK_ROWS, (hi - 1) // SAMPLE_CHUNK_ROWS
    pieces = [chunk(c) for c in range(first, last + 1)]
    whole = pieces[0] if len(pieces) == 1 else np.concatenate(pieces)
    off = first * SAMPLE_CHUNK_ROWS
    return whole[lo - off: hi - off]


class GeneratedLevel:
    """The signal level of a :class:`GeneratedSignal` as a read-only array-like."""

    def __init__(self, signal: GeneratedSignal) -> None:
        self.signal = signal
        self.shape = signal.shape
        self.dtype = np.dtype(np.float32)
        self.ndim = 1

    def __len__(self) -> int:
        return self.shape[0]

    def __getitem__(self, key: Any) -> np.ndarray:
        return _slice(self.signal.level_chunk, self.shape[0], self.dtype, key)


def long_field_recording(spec: LongFieldSpec | None = None) -> Recording:
    """A field recording of ``spec.duration_s`` whose samples are generated on demand."""
    spec = spec or LongFieldSpec()
    signal = GeneratedSignal(spec)
    m, d_s = signal.motion, spec.sleeper_spacing_m
    centres = m.time_at((np.arange(signal.n_sleepers) + LEAD_SLEEPERS) * d_s)
    pick = np.linspace(1, signal.n_sleepers - 3, spec.n_references).astype(int)
    refs = m.time_at((pick + LEAD_SLEEPERS + 0.5) * d_s)
    rng = generator(spec.seed, "long-field", "camera")
    to_camera = lambda t: (t - spec.clock_offset_s) / (1 + spec.clock_drift)  # noqa: E731
    rec = Recording(
        recording_id=spec.recording_id,
        ldv_velocity=Channel(signal, spec.fs_hz, "m/s"),
        track=TrackGeometry(d_s, spec.sleeper_width_m, spec.chainage_start_m, spec.direction),
        camera_sleeper_times_s=to_camera(centres)
        + spec.camera_jitter_s * rng.standard_normal(centres.size),
        camera_reference_times_s=to_camera(refs)
        + spec.reference_jitter_s * rng.standard_normal(refs.size),
        ldv_reference_times_s=refs,
        metadata={"synthetic": "railldv.synthetic.long", "seed": spec.seed},
        truth={"ldv_sleeper_times_s": centres},
    )
    if spec.scattering is not None:
        rec.signal_level = Channel(GeneratedLevel(signal), spec.fs_hz, LEVEL_UNITS)
    if not spec.camera:
        rec.camera_sleeper_times_s = rec.camera_reference_times_s = None
        rec.ldv_reference_times_s = None
    return rec
