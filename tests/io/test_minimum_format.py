"""Format v1 minimum: a file written by hand with only the required fields processes.

The datasets whose name fixes their unit (``*_s``) may omit ``units``; ``/ldv/velocity``
must still say ``m/s`` and a present but wrong ``units`` is still an error.
"""

from __future__ import annotations

import h5py
import numpy as np
import pytest

from railldv.errors import RecordingError
from railldv.io import read_recording
from railldv.processing.pipeline import process_recording
from railldv.rng import generator

FS_HZ = 5000.0
SPACING_M, WIDTH_M = 0.6, 0.22
SPEED_M_S = 15 / 3.6
OFFSET_S = 0.4  # LDV clock = camera clock + 0.4 s


def _write_minimum(path, *, time_units: str | None = None) -> np.ndarray:
    """The bare minimum of docs/recording-format.md, with h5py (no railldv writer)."""
    rng = generator(5, "minimum-format")
    n = int(6.0 * FS_HZ)
    ldv_centres = 0.5 + np.arange(12) * SPACING_M / SPEED_M_S
    t = np.arange(n) / FS_HZ
    velocity = 1e-4 * rng.standard_normal(n)
    for c in ldv_centres:  # a 180 Hz sleeper vibration while the spot is on the sleeper
        on = np.abs(t - c) <= WIDTH_M / SPEED_M_S / 2
        velocity[on] += 2e-3 * np.sin(2 * np.pi * 180 * t[on])
    refs_ldv = ldv_centres[[1, 5, 10]] + 0.5 * SPACING_M / SPEED_M_S
    with h5py.File(path, "w") as f:
        f.attrs.update(format="railldv-recording", format_version=1, recording_id="minimum")
        ds = f.create_dataset("ldv/velocity", data=velocity)
        ds.attrs.update(units="m/s", fs_hz=FS_HZ)
        f.create_dataset("ldv/reference_times_s", data=refs_ldv)
        f.create_dataset("camera/sleeper_times_s", data=ldv_centres - OFFSET_S)
        f.create_dataset("camera/reference_times_s", data=refs_ldv - OFFSET_S)
        f.create_group("track").attrs.update(sleeper_spacing_m=SPACING_M, sleeper_width_m=WIDTH_M)
        if time_units is not None:
            f["camera/sleeper_times_s"].attrs["units"] = time_units
    return ldv_centres


def test_bare_minimum_file_reads_and_processes(tmp_path):
    path = tmp_path / "minimum.h5"
    ldv_centres = _write_minimum(path)
    rec = read_recording(path)
    assert rec.n_sleepers == 12
    result = process_recording(path, "ballasted", weighting="centre")
    # The clock offset is recovered and the sleeper vibration (2e-3 / sqrt 2 RMS) measured.
    np.testing.assert_allclose(result.sleepers["time_s"], ldv_centres, atol=1e-9)
    np.testing.assert_allclose(result.sleepers["speed_kmh"], 15.0, rtol=1e-9)
    inner = result.sleepers.iloc[1:-1]
    assert np.all(inner["snr_db"] > 10)
    np.testing.assert_allclose(inner["rms_vibration_m_s"], 2e-3 / np.sqrt(2), rtol=0.15)


def test_present_but_wrong_time_units_is_still_an_error(tmp_path):
    path = tmp_path / "minimum-ms.h5"
    _write_minimum(path, time_units="ms")
    with pytest.raises(RecordingError, match=r"/camera/sleeper_times_s: units attribute is "
                                             r"'ms'; must be 's'"):
        read_recording(path)
