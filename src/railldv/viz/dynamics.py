"""Figure of a pass: contact force and the middle sleeper's velocity with what the LDV sees."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from railldv.dynamics.run import TrackRun
from railldv.viz._axes import panels

if TYPE_CHECKING:
    from matplotlib.figure import Figure

#: Resolution of the PNG ``railldv simulate`` writes (``run.png``).
DPI = 120


def plot_run(run: TrackRun, *, axes: Any = None) -> Figure:
    """F_c(t) against the static load (top), and the middle sleeper's velocity (bottom).

    The sleeper's full response is drawn with the fragment the LDV measures on it
    (Eq. 6) on top. ``axes``: two axes (force, velocity) to draw into instead of a new
    9 x 6 in figure; their figure is returned.
    """
    grid = panels(axes, 2, 1, figsize=(9, 6), dpi=DPI, sharex=True, layout="constrained")
    ax_f, ax_v = grid.axes[:, 0]
    middle = run.sleeper_positions.size // 2
    ax_f.plot(run.t, run.contact_force / 1e3, lw=0.8, label="contact force $F_c$")
    ax_f.axhline(run.config.vehicle.static_load_n / 1e3, color="k", ls="--", lw=0.8,
                 label="static wheel load $W$")
    ax_f.set_ylabel("force [kN]")
    ax_f.legend(loc="upper right", fontsize="small")
    name = run.config.preset or "custom"
    ax_f.set_title(f"{name} track, {run.speed_kmh:g} km/h, seed {run.seed}")
    if middle in run.recorded_sleepers:
        ax_v.plot(run.t, run.sleeper_velocity[:, run.column(middle)] * 1e3, lw=0.8,
                  label=f"sleeper {middle} velocity")
    fragment = run.fragment(middle)
    ax_v.plot(fragment.t, fragment.velocity * 1e3, ".", ms=2, color="C3",
              label="measured by the LDV (Eq. 6)")
    ax_v.set_xlabel("time [s]")
    ax_v.set_ylabel("velocity [mm/s]")
    ax_v.legend(loc="upper right", fontsize="small")
    if fragment.t.size == 0:
        ax_v.text(0.02, 0.9, "the LDV spot never reached this sleeper", transform=ax_v.transAxes)
    return grid.finish()
