"""What every built-in controller family shares: the gains header, the diagnostics, the registry.

A built-in controller is data: a gains vector whose first fields (:data:`HEADER`) say which
family runs it and with which control period and explicit limits; the family's own block
follows the header (every family's block starts at ``HEADER.stop``, so the blocks of different
families overlap: a vector holds one family). Each family module declares its block by name
and provides its compiled step (``entry``, which the simulator calls through a function
pointer: :meth:`Family.step_function`); the registry is the one dispatch point.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Iterator, Mapping
from typing import Any

import numpy as np

from ...errors import ParameterError, UnknownNameError
from ...layout import Field, Layout

HEADER = Layout(
    "gains header",
    [
        Field("family", 1, "", "family code (FAMILIES)"),
        Field("dt", 1, "s", "control period"),
        Field("vert_min", 1, "m/s^2", "explicit limit: u_z >= this"),
        Field("tilt_max", 1, "", "explicit limit: tan(tilt_max) of the commanded attitude"),
        Field("accel_max", 1, "m/s^2", "explicit limit: |u + g e3| <= this (thrust limit / nominal mass)"),
    ],
)
G_FAMILY = HEADER.offset("family")
G_DT = HEADER.offset("dt")
G_VERT_MIN = HEADER.offset("vert_min")
G_TILT_MAX = HEADER.offset("tilt_max")
G_ACCEL_MAX = HEADER.offset("accel_max")

AUX = Layout(
    "controller diagnostics",
    [
        Field("phi_c", 1, "rad", "commanded roll"),
        Field("theta_c", 1, "rad", "commanded pitch"),
        Field("psi_c", 1, "rad", "commanded yaw"),
        Field("flags", 1, "", "active explicit limits (LIMIT_* bits)"),
    ],
)
"""Per-call diagnostics a controller step writes."""
AUX_PHI_C = AUX.offset("phi_c")
AUX_THETA_C = AUX.offset("theta_c")
AUX_PSI_C = AUX.offset("psi_c")
AUX_FLAGS = AUX.offset("flags")
AUX_SIZE = AUX.size

FAMILY_EXTERNAL = 3
"""Not a compiled family: a user's Python controller, whose wrench the loop applies as given."""

NO_STATE = Layout("no controller state", [])


@dataclasses.dataclass(frozen=True)
class Family:
    """One registered family: ``code`` (the header's ``family`` field), ``name``, the layout of
    its whole gains vector (``HEADER`` + its block), of its per-vehicle state, and its step."""

    code: int
    name: str
    gains: Layout
    state: Layout
    step: Callable[..., None]
    summary: str = ""
    entry: Callable[..., None] | None = None
    """The family's step as the loop calls it (:data:`quadlaw.control.step.LOOP_SIGNATURE`),
    through a function pointer; None: the family cannot be flown."""
    variants: Mapping[str, Callable[..., None]] = dataclasses.field(default_factory=dict)
    """Further entries by name, each compiled only for the flights that need it (the fl
    family's Remark-1 ablations: a first flight of the whole law compiles none of them)."""
    variant_of: Callable[[np.ndarray], str] | None = None
    """Which entry a gains vector or a batch's gains rows need: "" (``entry``) or a name in
    ``variants``; None: always ``entry``."""

    def step_function(self, gains: np.ndarray | None = None, *, variant: str = "") -> Any:
        """An entry as the loop takes it (:class:`quadlaw.control.step.StepFunction`), one per
        family, variant and process: the one these gains need (``variant_of``), else the named
        ``variant`` ("": ``entry``). None if the family has no entry."""
        if self.entry is None:
            return None
        if gains is not None and self.variant_of is not None:
            variant = self.variant_of(gains)
        fn = _STEP_FUNCTIONS.get((self.code, variant))
        if fn is None:
            from ..step import StepFunction

            try:
                entry = self.variants[variant] if variant else self.entry
            except KeyError:
                raise UnknownNameError(
                    f"controller family {self.name!r} has no variant {variant!r}; known: {sorted(self.variants)}"
                ) from None
            what = f"the {self.name} controller step" + (f" ({variant})" if variant else "")
            fn = StepFunction(entry, what, family=self.code, variant=variant)
            _STEP_FUNCTIONS[(self.code, variant)] = fn
        return fn


_STEP_FUNCTIONS: dict[tuple[int, str], Any] = {}


class FamilyRegistry:
    """Families by code; a code or name registered twice is an error."""

    def __init__(self) -> None:
        self._by_code: dict[int, Family] = {}

    def register(self, family: Family) -> Family:
        if family.code in self._by_code or family.code == FAMILY_EXTERNAL:
            raise ParameterError(f"controller family code {family.code} is taken")
        if any(f.name == family.name for f in self._by_code.values()):
            raise ParameterError(f"controller family {family.name!r} is already registered")
        if family.gains.start != 0 or family.gains.fields[: len(HEADER.fields)] != HEADER.fields:
            raise ParameterError(f"controller family {family.name!r}: its gains must start with HEADER")
        self._by_code[family.code] = family
        return family

    def __iter__(self) -> Iterator[Family]:
        return iter(sorted(self._by_code.values(), key=lambda f: f.code))

    def by_code(self, code: int) -> Family:
        try:
            return self._by_code[int(code)]
        except KeyError:
            raise UnknownNameError(f"unknown controller family code {code!r}; known: {sorted(self._by_code)}") from None

    def by_name(self, name: str) -> Family:
        for f in self._by_code.values():
            if f.name == name:
                return f
        raise UnknownNameError(f"unknown controller family {name!r}; known: {', '.join(f.name for f in self)}")


FAMILIES = FamilyRegistry()
"""Every compiled family, registered by its module on import of :mod:`quadlaw.control.families`."""
