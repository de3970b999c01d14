"""quadlaw's decorators build each function's disk cache on first use, not on import, and
still cache: a second process loads what the first compiled."""

from __future__ import annotations

import os
import subprocess
import sys

import pytest

from quadlaw import _jit

JIT_OFF = os.environ.get("NUMBA_DISABLE_JIT", "0") not in ("", "0")

MODULE = '''
from quadlaw._jit import njit_shared

@njit_shared
def twice(x: float) -> float:
    return 2.0 * x
'''

CHILD = r"""
import sys
sys.path.insert(0, sys.argv[1])
import numba.core.caching as caching
import probe_module
built_on_import = isinstance(probe_module.twice._cache, caching.FunctionCache)
assert probe_module.twice(1.5) == 3.0
print(built_on_import, probe_module.twice.stats.cache_hits.get(probe_module.twice.signatures[0], 0))
"""


@pytest.mark.skipif(JIT_OFF, reason="nothing is compiled with NUMBA_DISABLE_JIT=1")
def test_disk_cache_built_on_first_use_and_loaded_by_the_next_process(tmp_path):
    (tmp_path / "probe_module.py").write_text(MODULE)
    env = dict(os.environ, QUADLAW_CACHE_DIR=str(tmp_path / "cache"))
    runs = [
        subprocess.run([sys.executable, "-c", CHILD, str(tmp_path)], env=env, capture_output=True, text=True, check=True)
        for _ in range(2)
    ]
    assert [r.stdout.split() for r in runs] == [["False", "0"], ["False", "1"]], [r.stderr for r in runs]


@pytest.mark.skipif(JIT_OFF, reason="nothing is compiled with NUMBA_DISABLE_JIT=1")
def test_the_stand_in_becomes_numbas_cache():
    import numba.core.caching as caching

    @_jit.njit_borrow
    def local(x: float) -> float:
        return x + 1.0

    assert isinstance(local._cache, _jit._DiskCacheOnFirstUse)
    assert local._cache.cache_path.startswith(_jit.CACHE_DIR)
    assert isinstance(local._cache, caching.FunctionCache)
