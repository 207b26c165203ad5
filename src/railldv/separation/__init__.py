"""Vibration-noise separation of train-borne LDV signals (Section 3.1 of the paper).

- :mod:`~railldv.separation.spikes`: Step 1, Haar spike indicators and labels.
- :mod:`~railldv.separation.arima`: Step 2, ARIMA fit and sequential imputation.
- :mod:`~railldv.separation.filters`: Step 3, zero-phase band-pass / high-pass.
- :mod:`~railldv.separation.method`: :func:`separate` (one segment),
  :func:`separate_batch` (a list of them) and :class:`Separation`.
- :mod:`~railldv.separation.robust`: the default method's refinement after Step 2.
- :mod:`~railldv.separation.baselines`: simpler methods with the same call shape.

:data:`METHODS` names the methods of ``SeparationParams.method`` (and "default"), each
a :func:`separate`-like callable ``(x, fs_hz, params=None)``.
"""

from __future__ import annotations

from railldv.separation.method import (
    Separation,
    minimum_length,
    separate,
    separate_batch,
    separate_paper,
    separate_robust,
)

METHODS = {"default": separate, "robust": separate_robust, "paper": separate_paper}

__all__ = ["METHODS", "Separation", "minimum_length", "separate", "separate_batch",
           "separate_paper", "separate_robust"]
