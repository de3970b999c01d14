"""Generic report helpers: controller colours, tracking figures, markdown tables, atomic files.

Nothing here knows about the paper's figures; ``experiments/`` (``quadlaw_experiments``)
builds the paper's report on top of these.
"""

from .colors import CONTROLLER_COLORS, REFERENCE_COLOR, REFERENCE_LINESTYLE, controller_color
from .figures import new_figure, plot_tracking, save_figure
from .plots import SIGNALS, compare, plot_result
from .files import atomic_path, atomic_write, write_bytes_atomic, write_text_atomic
from .tables import NA, format_cell, markdown_table

__all__ = [
    "CONTROLLER_COLORS",
    "NA",
    "SIGNALS",
    "REFERENCE_COLOR",
    "REFERENCE_LINESTYLE",
    "atomic_path",
    "atomic_write",
    "compare",
    "controller_color",
    "format_cell",
    "markdown_table",
    "new_figure",
    "plot_result",
    "plot_tracking",
    "save_figure",
    "write_bytes_atomic",
    "write_text_atomic",
]
