"""Reason strings: why a sleeper stands out, in the units people inspect track in."""

from __future__ import annotations

import math

import numpy as np

from railldv.condition.features import feature_unit

#: Features listed in a reason: those with |z| at least this, at most MAX_LISTED of them.
LIST_Z = 2.0
MAX_LISTED = 3


#: Labels of the features named by a fixed name (``shape_*`` are labelled by their band).
LABELS = {
    "vibration_db": "vibration",
    "dominant_frequency": "dominant frequency",
    "centroid_frequency": "spectral centroid",
    "passage_db": "LDV level over the pitch",
    "sleeper_db": "LDV level on the sleeper",
    "transfer_db": "force-normalised response",
    "quasi_static_m_s": "quasi-static velocity on the sleeper",
}


def feature_label(name: str) -> str:
    """``vibration``, ``dominant frequency``, ``spectral centroid``, ``80-111 Hz band share``."""
    if name in LABELS:
        return LABELS[name]
    if name.startswith("shape_"):
        lo, hi = name.removeprefix("shape_").removesuffix("hz").split("_")
        return f"{lo}-{hi} Hz band share"
    return name


def describe(name: str, difference: float) -> str:
    """One feature's difference to the neighbours, e.g. "vibration 7.0 dB above neighbours"."""
    label = feature_label(name)
    if feature_unit(name) == "ratio":
        pct = 100.0 * math.expm1(difference)
        return f"{label} {abs(pct):.0f} % {'higher' if pct >= 0 else 'lower'} than neighbours"
    if feature_unit(name) == "m/s":
        side = "above" if difference >= 0 else "below"
        return f"{label} {1e3 * abs(difference):.2f} mm/s {side} neighbours"
    return f"{label} {abs(difference):.1f} dB {'above' if difference >= 0 else 'below'} neighbours"


def reason(names: tuple[str, ...], residual: np.ndarray, z: np.ndarray, z_population: float,
           seen: int, n_recordings: int, snr_db: float, deciding: int) -> str:
    """The reason of one position (its row of residuals and z)."""
    if deciding < 0 or not np.isfinite(z).any():
        return "no usable result"
    order = [int(f) for f in np.argsort(-np.nan_to_num(np.abs(z), nan=-1.0))]
    listed = [f for f in order if np.isfinite(z[f]) and abs(z[f]) >= LIST_Z][:MAX_LISTED]
    if not listed:
        listed = [deciding]
    parts = [describe(names[f], float(residual[f])) + f" (z {z[f]:+.1f})" for f in listed]
    text = ", ".join(parts)
    if np.isfinite(z_population):
        text += f"; {z_population:+.1f} sigma against the line's population"
    text += f"; seen in {seen} of {n_recordings} run{'s' if n_recordings != 1 else ''}"
    if np.isfinite(snr_db):
        text += f" (SNR {snr_db:.0f} dB)"
    return text
