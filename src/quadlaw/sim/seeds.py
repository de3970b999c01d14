"""Per-vehicle random streams: one SeedSequence child per vehicle, made only when needed."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from ..errors import ParameterError


class Seeds(Sequence):
    """Per-vehicle SeedSequences, made only when asked for (a batch of 100 000 would spend a
    second spawning them). Child i equals ``SeedSequence(seed).spawn(n)[i]``."""

    def __init__(self, seed: Any, n: int) -> None:
        self.n = n
        self.explicit: list[np.random.SeedSequence] | None = None
        if isinstance(seed, (list, tuple)):
            seqs = list(seed)
            if len(seqs) != n or not all(isinstance(q, np.random.SeedSequence) for q in seqs):
                raise ParameterError(f"seed as a list must hold N = {n} SeedSequence objects")
            self.explicit = seqs
            self.entropy = int(seqs[0].entropy)
            return
        if isinstance(seed, np.random.SeedSequence):
            if n == 1 and seed.spawn_key:
                self.explicit, self.entropy = [seed], int(seed.entropy)
                return
            root = seed
        elif seed is None or (isinstance(seed, (int, np.integer)) and not isinstance(seed, (bool, np.bool_))):
            if seed is not None and seed < 0:
                raise ParameterError(f"seed must be an int >= 0, got {seed!r}")
            root = np.random.SeedSequence(seed)
        else:
            raise ParameterError(f"seed must be an int, a SeedSequence or a list of them, got {type(seed).__name__}")
        self.entropy = int(root.entropy)
        self.base = tuple(root.spawn_key)
        self.first = root.n_children_spawned

    def __len__(self) -> int:
        return self.n

    def __getitem__(self, i: int) -> np.random.SeedSequence:  # type: ignore[override]
        if isinstance(i, slice):
            return [self[j] for j in range(*i.indices(self.n))]
        if self.explicit is not None:
            return self.explicit[i]
        return np.random.SeedSequence(self.entropy, spawn_key=self.base + (self.first + i,))

    def spawn_keys(self) -> np.ndarray:
        if self.explicit is not None:
            return np.array([q.spawn_key for q in self.explicit], dtype=np.int64).reshape(self.n, -1)
        idx = self.first + np.arange(self.n, dtype=np.int64)[:, None]
        return np.hstack([np.tile(np.array(self.base, dtype=np.int64), (self.n, 1)), idx])


class Generators(Sequence):
    """One numpy Generator per vehicle, created on first use."""

    def __init__(self, seeds: Seeds) -> None:
        self.seeds = seeds
        self.cache: dict[int, np.random.Generator] = {}

    def __len__(self) -> int:
        return len(self.seeds)

    def __getitem__(self, i: int) -> np.random.Generator:  # type: ignore[override]
        if isinstance(i, slice):
            return [self[j] for j in range(*i.indices(len(self)))]
        if i not in self.cache:
            self.cache[i] = np.random.default_rng(self.seeds[i])
        return self.cache[i]
