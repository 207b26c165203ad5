"""A recording of a long line with injected support defects, from the track simulator.

A line of ``n_sleepers`` sleepers is too long to simulate as one track (a 200-sleeper
ballasted track needs ~400 rail modes and millions of steps per speed), and a support
defect changes the track only over a few sleepers around it. So the line is built from
*windows*: short tracks of ``window_sleepers`` sleepers (the preset's rail, two Ritz
modes per bay), each one physical track with its own support scatter, irregularity and
the line's defects that fall inside it, simulated by :func:`railldv.simulate_track` at
the run's speed. Line sleeper ``i`` is window ``w = i // usable``'s sleeper
``margin + i % usable``: only the interior sleepers are used, ``margin`` from each end,
so the window's rail ends and start-up transient stay out (for the ``ballasted`` preset
4 sleepers = 2.4 m, about three times the rail's characteristic length on its supports).
What the LDV sees on each line sleeper is that sleeper's simulated velocity while the
spot crosses it, and the ballast between sleepers as in
:mod:`railldv.synthetic.field` (same :func:`~railldv.synthetic.field._pitch_vibration`).
The joins between windows fall between sleepers, on ballast.

Everything else is the field recording's: speckle noise per pitch at the local speed
(heavy-tailed spikes included), the LDV body's vibration and accelerometers, the camera
clock with offset, drift and jitter, reference joints.

A *line* is fixed by ``line_seed`` (supports, irregularity, defects); a *run* over it by
``run_seed`` (speckle, clocks, body) and ``speed_factor`` (the run's speed relative to
the simulated one; the vibration is scaled by it, as ``amplitude_scaling`` does in
:mod:`railldv.synthetic.field`). Two runs over one line therefore see the same sleepers
under independent noise. ``/truth`` lists the defect of every sleeper (``defect_code``:
0 sound, else 1 + the index of its kind in :data:`railldv.config.DEFECT_KINDS`, spelled out
in the attribute ``defect_codes``) beside the field recording's truth.

A force proxy: ``/train/contact_force_n`` is the simulated wheel-rail contact force over
each pitch, from the same window and the same elapsed time as its vibration (templates
from :func:`~railldv.synthetic.field.sleeper_templates` carry it). It is noise-free, as
a simulator gives it; a measured proxy (a load-calibrated axle-box accelerometer) would
add its own noise.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from railldv.config import DEFECT_KINDS, RailLdvConfig
from railldv.errors import InvalidParameterError
from railldv.parallel import Execution, run_tasks
from railldv.recording import FORCE_UNITS, Channel, Recording
from railldv.rng import generator
from railldv.synthetic.field import (
    LEAD_PITCHES,
    SynthSpec,
    TemplateTask,
    _assemble,
    _noise,
    _pitch_vibration,
    sleeper_templates,
)
from railldv.synthetic.parts import passage, speed_profile_m_s
from railldv.units import KMH_PER_MS


@dataclass(frozen=True)
class DefectLine:
    """A line: its sleepers, defects (line sleeper, kind[, gap_m]) and the window tracks."""

    n_sleepers: int = 200
    defects: tuple[tuple, ...] = ()
    line_seed: int = 0
    window_sleepers: int = 19
    margin: int = 4
    void_gap_m: float = 0.5e-3

    @property
    def usable(self) -> int:
        return self.window_sleepers - 2 * self.margin

    @property
    def n_windows(self) -> int:
        return -(-self.n_sleepers // self.usable)

    def check(self) -> None:
        if self.usable < 1:
            raise InvalidParameterError(
                f"window_sleepers ({self.window_sleepers}) must exceed 2 x margin "
                f"({self.margin})")
        if self.n_sleepers < 8:
            raise InvalidParameterError(f"n_sleepers must be >= 8, got {self.n_sleepers}")
        seen = [d[0] for d in self.defects]
        if len(set(seen)) != len(seen) or any(not 0 <= s < self.n_sleepers for s in seen):
            raise InvalidParameterError(
                f"defect sleepers must be distinct and in 0..{self.n_sleepers - 1}, got {seen}")

    def kinds(self) -> np.ndarray:
        """The defect kind of each line sleeper ("" for sound)."""
        out = np.array([""] * self.n_sleepers, dtype=object)
        for d in self.defects:
            out[d[0]] = d[1]
        return out.astype(str)

    def codes(self) -> np.ndarray:
        """The defect of each line sleeper as 1 + its index in DEFECT_KINDS (0: sound)."""
        out = np.zeros(self.n_sleepers, np.int64)
        for d in self.defects:
            out[d[0]] = 1 + DEFECT_KINDS.index(d[1])
        return out

    def window_config(self, config: RailLdvConfig, window: int) -> RailLdvConfig:
        """The track of one window: the preset's, shortened, with its defects."""
        lo = window * self.usable
        defects = []
        for d in self.defects:
            if lo <= d[0] < lo + self.usable:
                entry = {"sleeper": self.margin + d[0] - lo, "kind": d[1]}
                if d[1] == "void":
                    entry["gap_m"] = float(d[2]) if len(d) > 2 else self.void_gap_m
                defects.append(entry)
        return config.with_overrides({
            "track.n_sleepers": self.window_sleepers, "track.defects": defects,
            "rail.n_modes": min(2 * self.window_sleepers, 400),
            "simulation.x_start_m": 0.0, "simulation.x_end_m": None})

    def window_seed(self, window: int) -> int:
        return int(generator(self.line_seed, "defect-line-window", window).integers(2**31))


def line_templates(config: RailLdvConfig, line: DefectLine, speed_kmh: float, *,
                   execution: Execution | None = None,
                   progress: Callable[[int, int], None] | None = None,
                   ) -> list[tuple[np.ndarray, ...]]:
    """Each line sleeper's template (t_rel, v_before, v_on, v_after) at ``speed_kmh``.

    The expensive part (one simulation per window); cache it per (line, speed) and build
    any number of runs from it with :func:`defect_line_recording`.
    """
    line.check()
    v = speed_kmh / KMH_PER_MS
    half = 0.6 * config.track.sleeper_spacing_m / v * 1.1  # covers speed_factor up to 1.2
    tasks = []
    for w in range(line.n_windows):
        n_here = min(line.usable, line.n_sleepers - w * line.usable)
        js = tuple(range(line.margin, line.margin + n_here))
        tasks.append(TemplateTask(line.window_config(config, w), float(speed_kmh),
                                  line.window_seed(w), js, half, neighbours_only=True))
    found = run_tasks(sleeper_templates, tasks, execution or Execution(workers=1),
                      progress=progress)
    out = []
    for w, bank in enumerate(found):
        for j in tasks[w].sleepers:
            out.append(bank[j])
    return out[: line.n_sleepers]


def defect_line_recording(config: RailLdvConfig, line: DefectLine,
                          templates: list[tuple[np.ndarray, ...]], simulated_speed_kmh: float,
                          *, run_seed: int = 0, speed_factor: float = 1.0,
                          recording_id: str | None = None,
                          execution: Execution | None = None) -> Recording:
    """One run over ``line`` at ``speed_factor`` x the simulated speed (see the module)."""
    if len(templates) != line.n_sleepers:
        raise InvalidParameterError(
            f"{len(templates)} templates for a line of {line.n_sleepers} sleepers")
    if not 0.8 <= speed_factor <= 1.2:
        raise InvalidParameterError(f"speed_factor must lie in 0.8..1.2, got {speed_factor}")
    speed = simulated_speed_kmh * speed_factor
    spec = SynthSpec(n_sleepers=line.n_sleepers, speed_min_kmh=speed, speed_max_kmh=speed,
                     n_simulated_speeds=1, seed=run_seed,
                     recording_id=recording_id or f"line{line.line_seed}-run{run_seed}")
    rng = generator(run_seed, "defect-line-run")
    d_s, d = config.track.sleeper_spacing_m, config.track.sleeper_width_m
    fs = config.ldv.sampling_rate_hz
    run = passage(speed, speed, line.n_sleepers, d_s, LEAD_PITCHES)
    pitches = np.arange(-LEAD_PITCHES, line.n_sleepers + LEAD_PITCHES)
    pitch_v = speed_profile_m_s(speed, speed, pitches * d_s, 1.0)
    n = int(run.duration_s * fs)
    t = np.arange(n) / fs
    x = run.position_at(t)
    bounds = np.searchsorted(x, (pitches - 0.5) * d_s)
    bounds = np.append(bounds[1:], n)
    starts = np.concatenate([[0], bounds[:-1]])
    noise_tasks = [(config, float(pitch_v[p] * KMH_PER_MS), max(int(b - a), 1) / fs, fs,
                    run_seed, f"defect-line-{line.line_seed}-{int(pitches[p])}")
                   for p, (a, b) in enumerate(zip(starts, bounds, strict=True))]
    pieces = run_tasks(_noise, noise_tasks, execution or Execution(workers=1))
    # lead pitches (before the first and after the last sleeper) reuse the end templates
    index = np.clip(pitches, 0, line.n_sleepers - 1)
    vib = np.zeros(n)
    noise = np.zeros(n)
    with_force = all(len(tpl) > 4 for tpl in templates)
    force = np.zeros(n) if with_force else None
    for p, (a, b) in enumerate(zip(starts, bounds, strict=True)):
        if b <= a:
            continue
        noise[a:b] = pieces[p][: b - a]
        elapsed = t[a:b] - run.time_at(pitches[p] * d_s)
        vib[a:b] = speed_factor * _pitch_vibration(
            templates[index[p]], x[a:b] - pitches[p] * d_s, elapsed, d, d_s,
            spec.ballast_factor)
        if force is not None:
            force[a:b] = _pitch_force(templates[index[p]], elapsed, speed_factor)
    rec = _assemble(spec, config, rng, run, t, vib, noise, np.array([simulated_speed_kmh]),
                    np.zeros(pitches.size, np.int64), index, x)
    if force is not None:
        rec.contact_force = Channel(force.astype(np.float32), fs, FORCE_UNITS)
    rec.truth["defect_code"] = line.codes()
    rec.truth_attrs["defect_codes"] = ", ".join(
        f"{i + 1}={k}" for i, k in enumerate(DEFECT_KINDS))
    rec.truth_attrs["line_seed"] = line.line_seed
    rec.metadata["synthetic"] = "railldv.synthetic.defects"
    return rec


def _pitch_force(template: tuple[np.ndarray, ...], elapsed_s: np.ndarray,
                 speed_factor: float) -> np.ndarray:
    """The contact force over one pitch [N]: the template's static part (its median) and
    its dynamic part scaled by ``speed_factor`` like the vibration, so the sleeper's
    force-normalised transfer function is the simulated one."""
    t_rel, force = template[0], template[4].astype(np.float64)
    static = float(np.median(force))
    return static + speed_factor * (np.interp(elapsed_s, t_rel, force) - static)
