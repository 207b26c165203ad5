"""Exception types raised by railldv.

Every error a user can cause derives from :class:`RailLdvError`; the CLI turns
these into one clear line and a non-zero exit code. Messages say what is wrong
and how to fix it.
"""

from __future__ import annotations


class RailLdvError(Exception):
    """Base class of every error railldv raises on purpose."""


class ConfigError(RailLdvError, ValueError):
    """A configuration file, preset or override is invalid (unknown key, bad value)."""


class InvalidParameterError(RailLdvError, ValueError):
    """A function argument is out of range (speed <= 0, duration <= 0, ...)."""


class InputSignalError(RailLdvError, ValueError):
    """An input array is unusable (empty, non-finite, too short, wrong shape)."""


class RecordingError(RailLdvError, ValueError):
    """A recording file is missing a field, has a wrong dtype/unit, or is corrupt."""


class SimulationError(RailLdvError, RuntimeError):
    """A simulation failed numerically (non-finite state, no contact solution)."""


class ParallelError(RailLdvError, RuntimeError):
    """A parallel run could not start or a task failed (e.g. unreachable scheduler)."""


class StoreError(RailLdvError, RuntimeError):
    """The results database or an output file could not be written or read."""
