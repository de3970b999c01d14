"""Deprecated: the checkers moved to :mod:`quadlaw.checks` (they fly the controller, so they
sit above the simulator). ``quadlaw.check_controller`` and ``quadlaw.checks.check_controller``
are the supported names; importing them from here still works and warns.
"""

from __future__ import annotations

import warnings

_MOVED = ("check_controller", "ControllerCheckError")


def __getattr__(name: str):
    if name in _MOVED:
        warnings.warn(
            f"quadlaw.control.check.{name} moved to quadlaw.checks.{name} (also quadlaw.{name})",
            DeprecationWarning,
            stacklevel=2,
        )
        from .. import checks

        return getattr(checks, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
