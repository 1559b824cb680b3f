"""[Dual-task]'s comparisons and [DetSMRF]'s Table 2 as runnable, restartable studies.

=====================  ===================================================================
``catalog``            :data:`STUDIES`: each a table of rows read from trained cells, with
                       the paper's figures
``budget``             :class:`Budget` (data and training of every cell), :data:`BUDGETS`
                       (``small`` for 2 CPU cores, ``paper`` for a GPU)
``runner``             :func:`run_studies` / :class:`StudyRunner`: data, cached cells,
                       predictions on the test split
``tables``             scores from the saved predictions, JSON and Markdown tables
=====================  ===================================================================

>>> from hybrid.studies import STUDIES
>>> STUDIES["rules"].source
'[Dual-task] Tables 8-9'
>>> run_studies(["scene", "rules"], "studies", budget=get_budget("small"))  # doctest: +SKIP

The command line is ``hybrid study``; docs/studies.md lists the studies, the budgets and
their cost.
"""

from hybrid.studies.budget import BUDGETS, Budget, get_budget
from hybrid.studies.catalog import STUDIES, Cell, Row, Study, get_studies
from hybrid.studies.runner import StudyRunner, run_studies
from hybrid.studies.tables import build_table, row_scores, to_markdown, write_table

__all__ = ["BUDGETS", "Budget", "get_budget", "STUDIES", "Cell", "Row", "Study", "get_studies",
           "StudyRunner", "run_studies", "build_table", "row_scores", "to_markdown",
           "write_table"]
