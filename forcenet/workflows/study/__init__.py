"""Parameter studies: a TOML study file -> members over levels x seeds -> pooled table.

- :mod:`~forcenet.workflows.study.spec`: the study file format and its validation;
- :mod:`~forcenet.workflows.study.metrics`: the quantities read from each member's tests;
- :mod:`~forcenet.workflows.study.runner`: running the members (locally or on Dask,
  resumable, with a shared cache of prepared packings) and computing their tests;
- :mod:`~forcenet.workflows.study.table`: pooling every metric of every level over the
  seeds into a tidy table;
- :mod:`~forcenet.workflows.study.report`: table files and figures of a finished study.

Command line: ``forcenet study run FILE --out DIR`` and ``forcenet study report DIR``.
"""

from forcenet.workflows.study.metrics import METRICS, Metric, extract
from forcenet.workflows.study.report import report_study
from forcenet.workflows.study.runner import member_tests, run_study, study_status
from forcenet.workflows.study.spec import (
    Factor,
    Level,
    PlannedMember,
    StudySpec,
    load_study,
    parse_study,
)
from forcenet.workflows.study.table import (
    COLUMNS,
    StudyTable,
    pool_level,
    study_table,
    write_table,
)

__all__ = [
    "METRICS",
    "extract",
    "report_study",
    "member_tests",
    "run_study",
    "study_status",
    "Factor",
    "Level",
    "PlannedMember",
    "StudySpec",
    "load_study",
    "parse_study",
    "StudyTable",
    "pool_level",
    "study_table",
    "write_table",
    "Metric",
    "COLUMNS",
]
