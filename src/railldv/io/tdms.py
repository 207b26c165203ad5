"""NI TDMS source (npTDMS): channels named ``"group/channel"``, read lazily.

The file is opened in streaming mode, so a long channel is read slice by slice
while it is converted. DAQmx scaling stored in the file is applied by npTDMS;
``wf_increment`` / ``wf_start_offset`` give the sampling rate and start time.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
from nptdms import TdmsFile

from railldv.errors import RecordingError
from railldv.io.base import Source


class _LazyTdmsChannel:
    def __init__(self, channel: Any) -> None:
        self._channel = channel
        self.shape = (len(channel),)
        self.dtype = np.dtype(np.float64)

    def __getitem__(self, key: Any) -> np.ndarray:
        if key == () or key is Ellipsis:
            key = slice(None)
        return np.asarray(self._channel[key], np.float64)


class TdmsSource(Source):
    """A TDMS file opened for streaming reads."""

    format = "tdms"

    def __init__(self, path: Path) -> None:
        super().__init__(path)
        try:
            self.file = TdmsFile.open(path)
        except Exception as exc:  # npTDMS raises many types for a damaged file
            raise RecordingError(f"{path}: cannot read as NI TDMS ({exc})") from None

    def names(self) -> list[str]:
        return [f"{g.name}/{c.name}" for g in self.file.groups() for c in g.channels()]

    def _lookup(self, name: str, field: str) -> Any:
        group, sep, channel = name.partition("/")
        if not sep:
            raise RecordingError(f"{self.path}: {field}: TDMS channels are named "
                                 f"'group/channel', got {name!r}")
        try:
            return self.file[group][channel]
        except KeyError:
            raise self.missing(name, field) from None

    def channel(self, name: str, field: str = "channel") -> _LazyTdmsChannel:
        channel = self._lookup(name, field)
        if np.dtype(channel.dtype).kind not in "fiub":
            raise RecordingError(
                f"{self.path}: {field}: channel {name!r} holds {channel.dtype} values, not "
                "numbers (for a timestamp channel give fs_hz, or rely on wf_increment)"
            )
        return _LazyTdmsChannel(channel)

    def rate_hint(self, name: str) -> tuple[float | None, float]:
        props = self._lookup(name, "channel").properties
        increment = props.get("wf_increment")
        start = float(props.get("wf_start_offset", 0.0))
        if increment is None or not float(increment) > 0:
            return None, start
        return 1.0 / float(increment), start

    def close(self) -> None:
        self.file.close()
