"""Declared layouts of the flat float vectors that compiled code reads.

Compiled code reads a controller's gains, a law's parameters or a disturbance term's
parameters from a flat float64 vector at integer offsets. Here the fields are declared once,
by name, size, unit and a one-line doc; the offsets and the total size are generated, and a
vector is packed from named values (unknown or missing names are errors) and read back as a
dict. Generated offsets are plain Python ints, so module-level constants made from them are
compile-time constants for numba::

    PD = Layout("pd", [Field("kp", 1, "1/s^2", "position gain"), Field("kv", 1, "1/s", "rate gain")])
    KP, KV = PD.offset("kp"), PD.offset("kv")           # 0, 1
    v = PD.pack(kp=4.0, kv=4.0)                         # array([4., 4.])
    PD.unpack(v)                                        # {'kp': 4.0, 'kv': 4.0}
    PD.pack(kp=4.0)                                     # ParameterError: ... 'kv' is missing

A layout may start at an offset (``start=``) to follow another one, e.g. a family's block
after the header every family shares; ``a + b`` joins two adjacent layouts.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Iterable, Mapping
from typing import Any

import numpy as np

from .errors import ParameterError


@dataclasses.dataclass(frozen=True)
class Field:
    """One named field: ``size`` consecutive floats in ``unit`` (``""``: dimensionless or a code)."""

    name: str
    size: int = 1
    unit: str = ""
    doc: str = ""


@dataclasses.dataclass(frozen=True)
class Layout:
    """Fields laid out one after another from ``start``; offsets are absolute.

    ``name`` is used in messages (``"pd parameter 'kv' is missing"``).
    """

    name: str
    fields: tuple[Field, ...]
    start: int = 0

    def __init__(self, name: str, fields: Iterable[Field], start: int = 0) -> None:
        fields = tuple(fields)
        object.__setattr__(self, "name", name)
        object.__setattr__(self, "fields", fields)
        object.__setattr__(self, "start", int(start))
        seen: set[str] = set()
        for f in fields:
            if not isinstance(f, Field):
                raise ParameterError(f"{name} layout: fields must be Field, got {type(f).__name__}")
            if f.name in seen:
                raise ParameterError(f"{name} layout: field {f.name!r} is declared twice")
            if not (isinstance(f.size, int) and f.size >= 1):
                raise ParameterError(f"{name} layout: size of {f.name!r} must be an int >= 1, got {f.size!r}")
            seen.add(f.name)
        offsets, o = {}, self.start
        for f in fields:
            offsets[f.name] = o
            o += f.size
        object.__setattr__(self, "_offsets", offsets)
        object.__setattr__(self, "_stop", o)
        # (name, offset, size) per field and the set of names: pack runs per control sample
        # on the Python-controller path, so it avoids per-call lookups
        object.__setattr__(self, "_slots", tuple((f.name, offsets[f.name], f.size) for f in fields))
        object.__setattr__(self, "_name_set", frozenset(offsets))

    # -- geometry ----------------------------------------------------------------------------
    @property
    def stop(self) -> int:
        """One past the last offset (the length of a vector that holds this layout)."""
        return self._stop  # type: ignore[attr-defined]

    @property
    def size(self) -> int:
        """Number of floats the fields take (``stop - start``)."""
        return self.stop - self.start

    @property
    def names(self) -> tuple[str, ...]:
        """Field names in order."""
        return tuple(f.name for f in self.fields)

    def field(self, name: str) -> Field:
        """The declaration of ``name``."""
        self._check(name)
        return next(f for f in self.fields if f.name == name)

    def offset(self, name: str) -> int:
        """Absolute offset (a plain int) of field ``name``."""
        self._check(name)
        return self._offsets[name]  # type: ignore[attr-defined]

    def offsets(self, *names: str) -> tuple[int, ...]:
        """Offsets of several fields, in the order asked (``KP, KV = layout.offsets("kp", "kv")``)."""
        return tuple(self.offset(n) for n in names)

    def slice(self, name: str) -> slice:
        """Absolute slice of field ``name``."""
        o = self.offset(name)
        return slice(o, o + self.field(name).size)

    def __add__(self, other: Layout) -> Layout:
        """The layout of ``self`` followed by ``other`` (which must start at ``self.stop``)."""
        if other.start != self.stop:
            raise ParameterError(
                f"cannot join layout {other.name!r} (starts at {other.start}) after {self.name!r} "
                f"(stops at {self.stop})"
            )
        return Layout(f"{self.name} + {other.name}", self.fields + other.fields, self.start)

    def _check(self, name: str) -> None:
        if name not in self._offsets:  # type: ignore[attr-defined]
            raise ParameterError(
                f"{self.name} has no parameter {name!r}; known: {', '.join(self.names) or '(none)'}"
            )

    # -- values ------------------------------------------------------------------------------
    def pack(self, values: Mapping[str, Any] | None = None, /, out: np.ndarray | None = None, **kw: Any) -> np.ndarray:
        """Write every field from named values into ``out`` (default: ``np.zeros(stop)``).

        Values come from ``values`` and/or keywords; each is a scalar (repeated over the
        field's size) or exactly ``size`` numbers. Unknown and missing names are errors.
        Returns ``out``.
        """
        if values and kw:
            both = set(values) & set(kw)
            if both:
                raise ParameterError(f"{self.name} parameter(s) given twice: {', '.join(sorted(both))}")
            given = {**values, **kw}
        else:
            given = values or kw
        if given.keys() != self._name_set:  # type: ignore[attr-defined]
            self._refuse(given)
        if out is None:
            out = np.zeros(self.stop)
        elif out.shape[-1] < self.stop:
            raise ParameterError(f"{self.name} needs a vector of length >= {self.stop}, got {out.shape[-1]}")
        flat = out.ndim == 1
        for name, o, n in self._slots:  # type: ignore[attr-defined]
            v = given[name]
            if flat and isinstance(v, (float, int)):  # the common cases first, without conversions
                if n == 1:
                    out[o] = v
                else:
                    out[o : o + n] = v
                continue
            if flat and isinstance(v, np.ndarray) and v.shape == (n,):
                out[o : o + n] = v
                continue
            a = np.asarray(v, dtype=float)
            if a.ndim == 0:
                out[..., o : o + n] = float(a)
            elif a.shape == (n,):
                out[..., o : o + n] = a
            else:
                raise ParameterError(f"{self.name} parameter {name!r} takes {n} value(s), got shape {a.shape}")
        return out

    def _refuse(self, given: Mapping[str, Any]) -> None:
        unknown = [n for n in given if n not in self._name_set]  # type: ignore[attr-defined]
        if unknown:
            raise ParameterError(
                f"{self.name} has no parameter(s) {', '.join(map(repr, unknown))}; known: {', '.join(self.names)}"
            )
        missing = [n for n in self.names if n not in given]
        raise ParameterError(f"{self.name} parameter(s) {', '.join(map(repr, missing))} missing")

    def unpack(self, vector: object) -> dict[str, Any]:
        """The fields of ``vector`` by name: a float for a size-1 field, else an array copy."""
        v = np.asarray(vector, dtype=float)
        if v.shape[-1] < self.stop:
            raise ParameterError(f"{self.name} needs a vector of length >= {self.stop}, got {v.shape[-1]}")
        out: dict[str, Any] = {}
        for f in self.fields:
            o = self.offset(f.name)
            if f.size == 1:
                out[f.name] = float(v[o]) if v.ndim == 1 else v[..., o].copy()
            else:
                out[f.name] = v[..., o : o + f.size].copy()
        return out

    def describe(self) -> str:
        """One line per field: offset, name, size, unit, doc (for docs and debugging)."""
        rows = []
        for f in self.fields:
            unit = f" ({f.unit})" if f.unit else ""
            size = f"[{f.size}]" if f.size > 1 else ""
            rows.append(f"{self.offset(f.name):4d}  {f.name}{size}{unit}: {f.doc}".rstrip(": "))
        return "\n".join(rows)
