"""One colour per controller, the same in every figure.

Colours are keyed by the controller's registry name (``quadlaw.registry.CONTROLLERS``), so a
controller keeps its colour across figures, reports and runs. A name that has no entry gets a
deterministic colour from a reserve palette (stable across processes: it depends on the name
only); add an entry here when registering a new controller so that it is also distinct.
"""

from __future__ import annotations

import zlib

__all__ = [
    "CONTROLLER_COLORS",
    "REFERENCE_COLOR",
    "REFERENCE_LINESTYLE",
    "controller_color",
]

# Baseline family in warm colours, feedback linearization in cool ones (tab10 hues).
CONTROLLER_COLORS: dict[str, str] = {
    "pid": "#d62728",  # red
    "pid-lqr": "#ff7f0e",  # orange
    "fl-pd": "#1f77b4",  # blue
    "fl-backstepping": "#2ca02c",  # green
    "fl-smc": "#9467bd",  # purple
    "fl-smc-eq": "#8c564b",  # brown
    "se3": "#17becf",  # cyan
    # the baseline's variants (warm), the paper's literal backstepping and eq. (11)'s ablations
    "pid-ff": "#e377c2",  # pink
    "pid-ff-zero": "#bcbd22",  # olive
    "pid-noclamp": "#c51b7d",  # dark magenta (a dark red read as fl-smc-eq's brown)
    "pid-band": "#e7969c",  # light red
    "pid-tilt": "#5254a3",  # indigo (the colour its figures drew it in before it had an entry)
    "fl-backstepping-c1": "#98df8a",  # light green
    "fl-pd-noA": "#393b79",  # dark blue
    "fl-pd-noRw": "#6baed6",  # light blue
    "fl-pd-nocoriolis": "#7f7f7f",  # grey
}

REFERENCE_COLOR = "#000000"
REFERENCE_LINESTYLE = "--"

_RESERVE = ("#637939", "#8c6d31", "#7b4173", "#ad494a", "#5254a3", "#8ca252", "#bd9e39", "#a55194")


def controller_color(name: str) -> str:
    """Hex colour of controller ``name`` (registry name); deterministic for unknown names."""
    try:
        return CONTROLLER_COLORS[name]
    except KeyError:
        return _RESERVE[zlib.crc32(name.encode()) % len(_RESERVE)]
