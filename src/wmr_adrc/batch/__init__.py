"""Robustness studies at scale: many scenario variants on the one compiled kernel.

- :mod:`wmr_adrc.batch.study`: study files (TOML), varied parameters, variants.
- :mod:`wmr_adrc.batch.variants`: cheap building of the kernel arrays per variant.
- :mod:`wmr_adrc.batch.engine`: the compiled batch driver, local threads or a Dask
  cluster, chunked Parquet output with resume, summaries.
"""

from wmr_adrc.batch.engine import (
    StudyResult,
    read_results,
    run_study,
    run_variants,
    summary_table,
)
from wmr_adrc.batch.study import BUILTIN_STUDIES, Param, Study, load_study, study_from_table

__all__ = [
    "BUILTIN_STUDIES",
    "Param",
    "Study",
    "StudyResult",
    "load_study",
    "read_results",
    "run_study",
    "run_variants",
    "study_from_table",
    "summary_table",
]
