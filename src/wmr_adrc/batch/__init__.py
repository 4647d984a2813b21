"""Robustness studies at scale: many scenario variants on the one compiled kernel.

Bottom to top (each imports only those above it):

- :mod:`wmr_adrc.batch.overrides`: dotted scenario keys, variants as overrides of a
  validated base scenario.
- :mod:`wmr_adrc.batch.params`: varied parameters (grids, random draws).
- :mod:`wmr_adrc.batch.bounds`: bounds on a study's size and work.
- :mod:`wmr_adrc.batch.study`: study files (TOML), :class:`Study` and its variants.
- :mod:`wmr_adrc.batch.variants`: cheap building of the kernel arrays per variant.
- :mod:`wmr_adrc.batch.driver`: the compiled batch driver.
- :mod:`wmr_adrc.batch.chunk`: one chunk run into a table of one row per run.
- :mod:`wmr_adrc.batch.store`: the output directory, chunked Parquet with resume.
- :mod:`wmr_adrc.batch.executors`: local threads or a Dask cluster.
- :mod:`wmr_adrc.batch.summary`: the text summary of the results.
- :mod:`wmr_adrc.batch.engine`: :func:`run_study` and :func:`run_variants`.

Its dependencies (pyarrow, tqdm, Dask) are the ``batch`` extra: ``pip install "wmr-adrc[batch]"``.
"""

from wmr_adrc.extras import require

require("pyarrow", "robustness studies (wmr_adrc.batch)")  # before the modules below import it

from wmr_adrc.batch.engine import StudyResult, run_study, run_variants  # noqa: E402
from wmr_adrc.batch.params import Param  # noqa: E402
from wmr_adrc.batch.store import read_results  # noqa: E402
from wmr_adrc.batch.study import BUILTIN_STUDIES, Study, load_study, study_from_table  # noqa: E402
from wmr_adrc.batch.summary import summary_table  # noqa: E402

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
