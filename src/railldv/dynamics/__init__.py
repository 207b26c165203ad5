"""Train-track-LDV dynamics (Section 2.1, Appendix A of Zeng, Núñez & Li 2024).

A quarter vehicle on a simply supported Euler-Bernoulli rail (Ritz sine
modes) over discretely supported rigid sleepers, coupled by nonlinear Hertz
contact with loss of contact, excited by a filtered-white-noise rail
irregularity, integrated by Newmark-beta from static equilibrium; the
train-borne LDV sees each sleeper while its spot is on it (Eq. 6).

Modules: :mod:`~.model` (matrices, supports, static state),
:mod:`~.irregularity` (rail profile), :mod:`~.newmark` (the step as an affine
map, its diagonalisation), :mod:`~.kernels` (numba), :mod:`~.solver` (the fast
exact integrator), :mod:`~.baseline` (NumPy-per-step reference),
:mod:`~.simulate` (:func:`simulate_track`), :mod:`~.receptance`
(:func:`track_receptance`), :mod:`~.convergence` (rail modes needed),
:mod:`~.run` (:class:`TrackRun`),
:mod:`~.plot` (figure).
"""

from railldv.dynamics.receptance import TrackReceptance, track_receptance
from railldv.dynamics.run import SleeperSignal, TrackRun
from railldv.dynamics.simulate import METHODS, simulate_track

__all__ = [
    "METHODS", "SleeperSignal", "TrackReceptance", "TrackRun", "simulate_track",
    "track_receptance",
]
