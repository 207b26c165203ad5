"""Speed studies: separation performance (Table 1), tuning (Fig. 7), SNR vs speed (Fig. 11a)."""

from railldv.studies.runner import StudyResult, compute_study
from railldv.studies.settings import StudySettings, parse_speeds, quick_settings

__all__ = [
    "StudyResult",
    "StudySettings",
    "compute_study",
    "parse_speeds",
    "quick_settings",
]
