"""`brdffit report`: Ngan-style error tables and figures for a set of materials.

build (the steps: fit, table, score, figures, files), table (the numbers and every statistic of them),
scoring (JAX scoring on the standard set), classes (material classes), figures (PNG figures), document
(the sections, from one ReportContent), markup (Markdown / HTML writer), prose (sentences computed from the
tables), numbers (formatting). The command line is `brdffit.cli.report`.
"""

from brdffit.report.build import build_report  # noqa: F401
from brdffit.report.classes import CLASSES, FIGURE_CLASSES, merl_classes  # noqa: F401
