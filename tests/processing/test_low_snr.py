"""A quality flag separates usable from unusable sleepers on the default synthetic
recording (issue 14, item 12).

"Usable" is judged against the truth the synthetic recording carries: a sleeper's separated
vibration RMS within 3 dB (a factor sqrt 2) of its true in-band RMS on the sleeper's surface
(``rms_vibration_surface_band``: the true vibration band-passed to the separation's
[f_L, f_H], the part of the motion the method calls vibration, over the samples where the
spot is on the sleeper, which the default adaptive weighting keeps). Before the Wiener
filter became the separation's default the truth was the full-band weighted RMS, 9 dB
above the in-band one on this track: the separation scored "usable" there by the in-band
speckle it kept, which raised its RMS by 4-5 dB. A flag set on every sleeper (as LOW_SNR
at 0 dB was: 580 of 580) or on none carries no information. ``UNCERTAIN_VIBRATION``, the
relative standard error of the separated vibration's mean square by batch means, is an
informative one. Its threshold (0.5) follows from the 3 dB tolerance; the batch count (8
of 4, 8) was chosen on seeds 0-2 (it holds against the in-band truth there:
docs/results-store.md#quality-flags has the table); this test uses seed 3, held out.
"""

from __future__ import annotations

import numpy as np
import pytest

from railldv.config import load_config
from railldv.io import write_recording
from railldv.parallel import Execution
from railldv.processing.pipeline import process_recording
from railldv.processing.quality import SE_BATCHES, vibration_mean_square_se
from railldv.results import QualityFlag
from railldv.results.schema import LOW_SNR_DB, MAX_VIBRATION_SE

#: The vibration RMS of a usable sleeper is within this of the truth [dB].
USABLE_WITHIN_DB = 3.0
#: Not one of the seeds the flag was chosen on (0, 1, 2).
HELD_OUT_SEED = 3


@pytest.fixture(scope="module")
def default_run(tmp_path_factory):
    """``railldv synth-recording``'s defaults (ballasted, 5-30 km/h, 6 simulated speeds),
    seed 3, shortened to 120 sleepers, processed with the default options."""
    from railldv.synthetic.field import SynthSpec, synthetic_recording

    spec = SynthSpec(n_sleepers=120, seed=HELD_OUT_SEED)
    rec = synthetic_recording(load_config("ballasted"), spec, execution=Execution(workers=1))
    path = write_recording(tmp_path_factory.mktemp("uncertain") / "synth.h5", rec)
    result = process_recording(path, "ballasted", execution=Execution(workers=1))
    truth = np.asarray(rec.truth["rms_vibration_surface_band"], float)
    return result.sleepers, truth


@pytest.mark.slow
def test_uncertain_vibration_flags_the_sleepers_whose_vibration_is_off(default_run):
    rows, truth = default_run
    flags = rows["flags"].to_numpy()
    flagged = (flags & QualityFlag.UNCERTAIN_VIBRATION) != 0
    error_db = 20 * np.log10(rows["rms_vibration_m_s"].to_numpy() / truth)
    assert np.all(np.isfinite(error_db))
    unusable = np.abs(error_db) > USABLE_WITHIN_DB
    # neither always on nor always off (measured: 0.43 of the sleepers here)
    assert 0.05 < flagged.mean() < 0.5, flagged.mean()
    # a flagged sleeper is far more often unusable than an unflagged one (measured here:
    # 0.81 vs 0.28; seeds 4, 5: 0.83 vs 0.32, 0.83 vs 0.39)
    assert unusable[flagged].mean() >= 2 * unusable[~flagged].mean()
    assert np.median(np.abs(error_db[flagged])) > np.median(np.abs(error_db[~flagged]))
    # the flag says "too uncertain", not "low": LOW_SNR is a separate bit
    assert not np.array_equal(flagged, (flags & QualityFlag.LOW_SNR) != 0)


def test_one_batch_holding_all_the_energy_has_standard_error_one():
    """m_b = (E, 0, ..., 0): std(ddof=1) = (E / B) sqrt(B), so se = sqrt(B) / sqrt(B) = 1."""
    for n_batches in (2, 4, SE_BATCHES):
        x = np.zeros(40 * n_batches)
        x[3:17] = np.linspace(1.0, 2.0, 14)  # inside the first batch
        assert vibration_mean_square_se(x, n_batches) == pytest.approx(1.0, rel=1e-12)


def test_equal_energy_in_every_batch_has_standard_error_zero_and_scale_does_not_matter():
    t = np.arange(800)
    x = np.sin(2 * np.pi * t / 100)  # one period per batch of 100 samples
    assert vibration_mean_square_se(x) == pytest.approx(0.0, abs=1e-12)
    rng = np.random.default_rng(7)
    y = rng.standard_normal(1000)
    assert vibration_mean_square_se(1e-6 * y) == pytest.approx(vibration_mean_square_se(y),
                                                               rel=1e-12)


def test_white_noise_standard_error_is_that_of_its_mean_square():
    """Gaussian white noise, N samples: var(x^2) = 2 sigma^4, so the mean square's relative
    standard error is sqrt(2 / N); the batch-means estimate of its square is unbiased."""
    n = 4000
    rng = np.random.default_rng(11)
    se2 = [vibration_mean_square_se(rng.standard_normal(n)) ** 2 for _ in range(400)]
    # each estimate has 7 degrees of freedom: the mean of 400 is within ~3.5 % (1 sd)
    assert np.mean(se2) == pytest.approx(2.0 / n, rel=0.15)


def test_too_short_or_zero_gives_nan():
    assert np.isnan(vibration_mean_square_se(np.ones(2 * SE_BATCHES - 1)))
    assert np.isnan(vibration_mean_square_se(np.zeros(100)))
    assert np.isnan(vibration_mean_square_se(np.ones(100), n_batches=1))


def test_the_thresholds_are_options():
    from railldv.processing.options import resolve_options

    opts = resolve_options()
    assert opts.low_snr_db == LOW_SNR_DB == -20.0
    assert opts.max_vibration_se == MAX_VIBRATION_SE == 0.5
    with pytest.raises(Exception, match="low_snr_db"):
        resolve_options({"low_snr_db": "loud"})
    with pytest.raises(Exception, match="max_vibration_se"):
        resolve_options({"max_vibration_se": 0.0})
