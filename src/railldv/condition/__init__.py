"""Sleeper condition: from per-sleeper results of ``railldv process`` to sleepers to inspect.

:mod:`~.inputs` (the results store read as runs), :mod:`~.features` (per-sleeper features,
normalised for speed), :mod:`~.scores` (robust neighbourhood and population scores, runs
combined, p-values, the naive RMS z-score), :mod:`~.reasons` (why a sleeper stands out),
:mod:`~.assess` (:func:`assess_runs`), :mod:`~.evaluation` (detection quality against a
known truth), :mod:`~.settings`.
"""

from railldv.condition.assess import Condition, assess_runs
from railldv.condition.inputs import RunResults, load_store, run_from_tables
from railldv.condition.settings import ConditionSettings

__all__ = ["Condition", "ConditionSettings", "RunResults", "assess_runs", "load_store",
           "run_from_tables"]
