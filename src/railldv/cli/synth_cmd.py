"""``railldv synth-recording``: a field-like recording with ground truth, from the simulators."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from railldv.cli._common import (
    ConfigOption,
    SetOption,
    WorkersOption,
    console,
    execution_from,
    resolve_config,
    work_bar,
)
from railldv.config import PROCESS_PRESET


def _speed_range(text: str) -> tuple[float, float]:
    from railldv.errors import InvalidParameterError

    lo, sep, hi = text.partition(":")
    try:
        out = (float(lo), float(hi if sep else lo))
    except ValueError:
        raise InvalidParameterError(f"--speeds must look like 5:30 (km/h), got {text!r}") from None
    return out


def true_snr_summary(truth) -> str:
    """Both true SNRs of a synthetic recording, each named: the centre segment's (Section 4)
    the Gaussian-weighted one over the offset segments (Section 5.3, what ``weighting =
    "paper"`` estimates) and, where the truth has it, the one over the samples with the spot
    on the sleeper (what the default adaptive weighting measures)."""
    import numpy as np

    def span(name: str) -> str:
        values = np.asarray(truth[name], float)
        return (f"{values.min():.1f} to {values.max():.1f} dB (median "
                f"{np.median(values):.1f})")

    text = (f"true SNR, centre segment {span('snr_db')}; weighted over the paper's offset "
            f"segments {span('snr_db_weighted')}")
    if "snr_db_surface" in truth:  # what the default adaptive weighting measures
        text += f"; on the sleeper surface {span('snr_db_surface')}"
    return text


def synth_recording(
    out: Annotated[Path, typer.Option("--out", "-o", help="Output recording (.h5).")],
    sleepers: Annotated[int, typer.Option("--sleepers", help="Sleepers in the run.")] = 580,
    speeds: Annotated[str, typer.Option(
        "--speeds", help="Speed range min:max \\[km/h] of the smooth profile.")] = "5:30",
    config: ConfigOption = PROCESS_PRESET,
    overrides: SetOption = None,
    seed: Annotated[int, typer.Option(help="Seed of the track, noise, clocks and draws.")] = 0,
    sim_speeds: Annotated[int, typer.Option(
        "--sim-speeds", help="Speeds simulated by the track dynamics, spread over the range.")
    ] = 6,
    recording_id: Annotated[str | None, typer.Option(
        "--id", help="Recording id (default synth-<seed>).")] = None,
    jitter_ms: Annotated[float, typer.Option(
        "--jitter-ms", help="Camera detection jitter of each sleeper time \\[ms].")] = 0.2,
    reference_jitter_ms: Annotated[float, typer.Option(
        "--reference-jitter-ms",
        help="Jitter of the reference objects in each clock \\[ms].")] = 0.1,
    chainage_start_m: Annotated[float | None, typer.Option(
        "--chainage-start-m",
        help="Chainage of the first sleeper \\[m] (/track attr; default: none).")] = None,
    direction: Annotated[int, typer.Option(
        "--direction", help="+1: chainage grows along the run, -1: falls.")] = 1,
    profile: Annotated[str, typer.Option(
        "--profile", help="Speed along the run: smooth (slow-fast-slow) or ramp "
        "(accelerating from min to max).")] = "smooth",
    no_camera: Annotated[bool, typer.Option(
        "--no-camera", help="Leave out /camera and the reference objects (camera-free "
        "processing finds the sleepers in the LDV signal).")] = False,
    no_scattering: Annotated[bool, typer.Option(
        "--no-scattering", help="No sleeper/ballast scattering difference (signal level, "
        "dropouts): the speckle noise alone.")] = False,
    no_signal_level: Annotated[bool, typer.Option(
        "--no-signal-level", help="Do not write /ldv/signal_level.")] = False,
    noise_scale: Annotated[float, typer.Option(
        "--noise-scale", help="Speckle noise (and its spikes) times this: the true SNR moves "
        "by -20 log10 of it \\[dB].")] = 1.0,
    workers: WorkersOption = 1,
    force: Annotated[bool, typer.Option("--force", help="Replace an existing output.")] = False,
) -> None:
    """Synthetic field recording: track dynamics + speckle + LDV body vibration + clocks + truth."""
    from railldv.errors import StoreError
    from railldv.io import write_recording
    from railldv.speckle.surface import SurfaceScattering
    from railldv.synthetic.field import SynthSpec, synthetic_recording
    from railldv.viz import save_figure
    from railldv.viz.recording import plot_synthetic_truth

    if out.exists() and not force:
        raise StoreError(f"{out} exists; choose another --out or pass --force")
    cfg = resolve_config(config, overrides)
    lo, hi = _speed_range(speeds)
    spec = SynthSpec(n_sleepers=sleepers, speed_min_kmh=lo, speed_max_kmh=hi,
                     n_simulated_speeds=sim_speeds, seed=seed, recording_id=recording_id,
                     camera_jitter_s=jitter_ms * 1e-3,
                     reference_jitter_s=reference_jitter_ms * 1e-3,
                     chainage_start_m=chainage_start_m, direction=direction,
                     camera=not no_camera, speed_profile=profile,
                     scattering=None if no_scattering else SurfaceScattering(),
                     signal_level=not no_signal_level, noise_scale=noise_scale)
    spec.check()
    execution = execution_from(workers)
    with work_bar("simulating track and speckle", None) as update:
        rec = synthetic_recording(cfg, spec, execution=execution, progress=update)
    write_recording(out, rec, overwrite=force)
    # cropped tight, as this figure always was
    figure = save_figure(plot_synthetic_truth(rec), out.with_suffix(".png"), tight=True)
    truth = rec.truth
    console.print(
        f"{out}: {sleepers} sleepers, {lo:g}-{hi:g} km/h, {rec.ldv_velocity.duration_s:.1f} s at "
        f"{rec.ldv_velocity.fs_hz / 1e3:g} kHz; simulated speeds "
        f"{rec.truth_attrs['simulated_speeds_kmh']} km/h; {true_snr_summary(truth)}; "
        f"{'camera' if rec.has_camera else 'no camera'}"
        f"{', signal level' if rec.signal_level is not None else ''}; figure {figure}",
        highlight=False, soft_wrap=True)
