"""Figures: functions that return a matplotlib Figure and never touch global state.

Each ``plot_*`` function draws with matplotlib's object API (no pyplot, no backend
switch, nothing left in pyplot's figure manager) and returns the Figure; multi-panel
figures take ``axes=`` to draw into a caller's axes instead and then return their
figure. :func:`save_figure` writes any of them as a PNG atomically: it is how every
PNG of railldv is written.

- :mod:`railldv.viz.dynamics`: :func:`~railldv.viz.dynamics.plot_run`
- :mod:`railldv.viz.receptance`: :func:`~railldv.viz.receptance.plot_receptance`
- :mod:`railldv.viz.speckle`: :func:`~railldv.viz.speckle.plot_speckle_noise`
- :mod:`railldv.viz.separation`: :func:`~railldv.viz.separation.plot_separation`
- :mod:`railldv.viz.recording`: the figures of a processed or synthetic recording
- :mod:`railldv.viz.study`: the figures of a speed study
- :mod:`railldv.viz.validation`: the figures of a validation run

The submodules are not imported here, so ``import railldv.viz`` loads no matplotlib.
"""

from railldv.viz._save import save_figure

__all__ = ["save_figure"]
