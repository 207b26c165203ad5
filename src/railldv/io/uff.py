"""Universal File Format dataset 58 source (pyuff): the export of most vibrometer software.

A UFF file holds a sequence of datasets; type 58 is one function (a time record, here)
with its description (record 1, ``id1``), response node and direction, abscissa
spacing and ordinate. Polytec, Siemens Testlab, LMS and most DAQ software export their
channels this way, as text (58) or binary (58b); pyuff reads both, into memory.

Channel names, any of: the description ``id1`` (when unique in the file); the
response ``"node:dir"`` (e.g. ``"12:3"``, direction code as stored); or the dataset's
position among the type-58 sets, ``"#0"``, ``"#1"`` and so on. An evenly spaced record
(abscissa spacing 1) gives its rate ``1 / abscissa_inc`` and start ``abscissa_min``.
Only real time records are read: a complex ordinate (a spectrum or FRF) is refused.
"""

from __future__ import annotations

from collections import Counter
from pathlib import Path
from typing import Any

import numpy as np

from railldv.errors import RecordingError
from railldv.io.base import Source

#: UFF58 function type of a time response (record 6, field 1).
TIME_RESPONSE = 1


class UffSource(Source):
    """A UFF file's type-58 datasets, read with pyuff."""

    format = "uff"

    def __init__(self, path: Path) -> None:
        super().__init__(path)
        import pyuff

        try:
            sets = pyuff.UFF(str(path)).read_sets()
        except Exception as exc:  # pyuff raises many types for a damaged file
            raise RecordingError(f"{path}: cannot read as Universal File Format ({exc})") \
                from None
        sets = [sets] if isinstance(sets, dict) else list(sets)
        self._sets = [s for s in sets if int(s.get("type", 0)) == 58]
        if not self._sets:
            raise RecordingError(f"{path}: no dataset 58 (function at a node) in the file; "
                                 "export the channels as UFF58 time records")
        self._by_name: dict[str, int] = {}
        counts = Counter(str(s.get("id1", "")).strip() for s in self._sets)
        for i, s in enumerate(self._sets):
            label = str(s.get("id1", "")).strip()
            if label and counts[label] == 1:
                self._by_name[label] = i
            self._by_name[f"{s.get('rsp_node', '')}:{s.get('rsp_dir', '')}"] = i
            self._by_name[f"#{i}"] = i

    def names(self) -> list[str]:
        return list(self._by_name)

    def _set(self, name: str, field: str) -> dict[str, Any]:
        if name not in self._by_name:
            raise self.missing(name, field)
        return self._sets[self._by_name[name]]

    def channel(self, name: str, field: str = "channel") -> np.ndarray:
        dataset = self._set(name, field)
        data = np.asarray(dataset.get("data", []))
        if np.iscomplexobj(data):
            raise RecordingError(f"{self.path}: {field}: UFF58 record {name!r} is complex "
                                 "(a spectrum or FRF); export the time record")
        if data.ndim != 1 or data.size == 0:
            raise RecordingError(f"{self.path}: {field}: UFF58 record {name!r} holds no "
                                 "samples")
        return data.astype(np.float64)

    def rate_hint(self, name: str) -> tuple[float | None, float]:
        dataset = self._set(name, "channel")
        start = float(dataset.get("abscissa_min", 0.0) or 0.0)
        increment = dataset.get("abscissa_inc")
        if int(dataset.get("abscissa_spacing", 1)) != 1 or increment is None \
                or not float(increment) > 0:
            return None, start
        return 1.0 / float(increment), start

    def units_label(self, name: str) -> str:
        """The ordinate's axis label as stored (e.g. ``"m/s"``), for messages and checks."""
        return str(self._set(name, "channel").get("ordinate_axis_units_lab", "")).strip()
