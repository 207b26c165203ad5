"""Figure of a track receptance: magnitude and phase against frequency."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from railldv.dynamics.receptance import TrackReceptance
from railldv.viz._axes import panels

if TYPE_CHECKING:
    from matplotlib.figure import Figure

DPI = 120


def plot_receptance(rec: TrackReceptance, *, axes: Any = None, title: str = "") -> Figure:
    """|H| in dB re 1 m/N (top) and its phase in degrees (bottom) on a log frequency axis.

    One line per response position (the point receptance first when x = x_0); the
    pinned-pinned frequency of the rail is marked. ``axes``: two axes (magnitude,
    phase) to draw into instead of a new 8 x 6 in figure; their figure is returned.
    """
    grid = panels(axes, 2, 1, figsize=(8, 6), dpi=DPI, sharex=True, layout="constrained")
    ax_m, ax_p = grid.axes[:, 0]
    f = rec.frequency_hz
    positive = f > 0
    for col, x in enumerate(rec.response_x_m):
        kind = "point" if np.isclose(x, rec.load_x_m) else "transfer"
        label = f"{kind}: response at x = {x:.4g} m"
        ax_m.plot(f[positive], rec.magnitude_db[positive, col], lw=1.0, label=label)
        ax_p.plot(f[positive], np.degrees(rec.phase_rad[positive, col]), lw=1.0)
    for ax in (ax_m, ax_p):
        ax.axvline(rec.pinned_pinned_hz, color="k", ls=":", lw=0.8)
        ax.set_xscale("log")
        ax.grid(True, which="both", alpha=0.3)
    ax_m.text(rec.pinned_pinned_hz, 0.98, " $f_{pp}$", transform=ax_m.get_xaxis_transform(),
              va="top", fontsize="small")
    ax_m.set_ylabel("receptance |H| [dB re 1 m/N]")
    ax_m.legend(loc="lower left", fontsize="small")
    ax_m.set_title(title or f"track receptance, unit force at x = {rec.load_x_m:.4g} m, "
                   f"{rec.n_modes} rail modes")
    ax_p.set_ylabel("phase [deg]")
    ax_p.set_ylim(-185, 185)
    ax_p.set_yticks([-180, -90, 0, 90, 180])
    ax_p.set_xlabel("frequency [Hz]")
    return grid.finish()
