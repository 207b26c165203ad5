"""Readers from source formats (CSV, NI TDMS, MATLAB) to the canonical recording."""

from railldv.recordings.io.build import (
    convert_recording,
    import_recording,
    mapped_recording,
    rate_from_time,
)
from railldv.recordings.io.mapping import ImportMapping, load_mapping, parse_mapping

__all__ = [
    "ImportMapping",
    "convert_recording",
    "import_recording",
    "load_mapping",
    "mapped_recording",
    "parse_mapping",
    "rate_from_time",
]
