"""`brdffit report`: Ngan-style error tables and figures for a set of materials."""

from brdffit.report.build import (  # noqa: F401
    CLASSES,
    FIGURE_CLASSES,
    add_arguments,
    build_report,
    merl_classes,
    run,
)
