"""Vibration-noise separation of train-borne LDV signals (Section 3.1 of the paper).

- :mod:`~railldv.separation.spikes`: Step 1, Haar spike indicators and labels.
- :mod:`~railldv.separation.arima`: Step 2, ARIMA fit and sequential imputation.
- :mod:`~railldv.separation.filters`: Step 3, zero-phase band-pass / high-pass.
- :mod:`~railldv.separation.method`: :func:`separate` (one segment),
  :func:`separate_batch` (a list of them) and :class:`Separation`.
- :mod:`~railldv.separation.baselines`: simpler methods with the same call shape.
"""

from __future__ import annotations

from railldv.separation.method import Separation, minimum_length, separate, separate_batch

__all__ = ["Separation", "minimum_length", "separate", "separate_batch"]
