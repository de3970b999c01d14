"""quadlaw._jit off the beaten path: the compile cache's fallback directory is private or not
used, no POSIX-only call without a fallback, a numba that refuses the private ``_nrt``."""

from __future__ import annotations

import os
import stat
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from quadlaw import _jit

ROOT = Path(__file__).resolve().parents[1]


def test_fallback_is_made_private(tmp_path, capsys):
    path = _jit.fallback_cache_dir("numba-x", tmp=str(tmp_path))
    root = tmp_path / f"quadlaw-{_jit.user_id()}"
    assert path == str(root / "numba-x") and os.path.isdir(path)
    if os.name == "posix":
        assert stat.S_IMODE(root.stat().st_mode) == 0o700
    assert capsys.readouterr().err == ""


@pytest.mark.skipif(os.name != "posix", reason="POSIX modes and owners")
@pytest.mark.parametrize("problem", ["group-writable", "world-writable", "another user's", "a symlink"])
def test_an_unsafe_fallback_is_refused_with_one_line(tmp_path, capsys, problem):
    root = tmp_path / f"quadlaw-{_jit.user_id()}"
    if problem == "a symlink":
        (tmp_path / "elsewhere").mkdir(mode=0o700)
        root.symlink_to(tmp_path / "elsewhere")
    else:
        root.mkdir(mode=0o700)
        if problem == "another user's":
            if os.geteuid() != 0:
                pytest.skip("making a directory of another user's needs root")
            os.chown(root, os.getuid() + 4242, -1)
        else:
            os.chmod(root, 0o770 if problem == "group-writable" else 0o707)
    assert _jit.fallback_cache_dir("numba-x", tmp=str(tmp_path)) is None
    lines = capsys.readouterr().err.splitlines()
    assert len(lines) == 1 and lines[0].startswith("quadlaw: warning: not using the compile cache"), lines
    assert "not cached on disk" in lines[0]
    assert not (root / "numba-x").exists()


def test_user_id_without_getuid(monkeypatch):
    import getpass

    monkeypatch.delattr(os, "getuid", raising=False)
    monkeypatch.setattr(getpass, "getuser", lambda: "Jane Doe\\x")
    assert _jit.user_id() == "Jane_Doe_x"

    def no_name():
        raise OSError("no login name")

    monkeypatch.setattr(getpass, "getuser", no_name)
    assert _jit.user_id() == "user"


def test_private_dir_problem_without_getuid(tmp_path, monkeypatch):
    monkeypatch.delattr(os, "getuid", raising=False)
    (tmp_path / "d").mkdir(mode=0o700)
    assert _jit.private_dir_problem(str(tmp_path / "d")) is None


def test_accepts_tells_a_refused_option():
    assert _jit.accepts({"_nrt": False, "nogil": True})
    assert not _jit.accepts({"_no_such_option": True})


def test_a_numba_that_refuses_nrt_gets_plain_njit(monkeypatch):
    seen = []

    def refuses_nrt(options):
        seen.append(dict(options))
        return "_nrt" not in options

    monkeypatch.setattr(_jit, "accepts", refuses_nrt)
    decorate = _jit.decorator(_nrt=False, no_cfunc_wrapper=True)
    assert seen and seen[0]["_nrt"] is False

    def total(a):
        s = 0.0
        for x in a:
            s += x
        return s

    compiled = decorate(total)
    if hasattr(compiled, "targetoptions"):  # not under NUMBA_DISABLE_JIT
        assert "_nrt" not in compiled.targetoptions and compiled.targetoptions["no_cfunc_wrapper"] is True
    assert compiled(np.arange(4.0)) == 6.0


def test_no_usable_cache_compiles_without_one(tmp_path):
    """A fresh process with an unwritable cache root and an unsafe fallback: one warning line,
    no disk cache, and compiled code still runs."""
    blocker = tmp_path / "file"
    blocker.write_text("x")
    tmp = tmp_path / "tmp"
    tmp.mkdir()
    uid = os.getuid() if hasattr(os, "getuid") else None
    if uid is None:
        pytest.skip("POSIX user ids")
    (tmp / f"quadlaw-{uid}").mkdir(mode=0o777)
    os.chmod(tmp / f"quadlaw-{uid}", 0o777)
    env = dict(os.environ, QUADLAW_CACHE_DIR=str(blocker / "cache"), TMPDIR=str(tmp))
    env["PYTHONPATH"] = os.pathsep.join([str(ROOT / "src"), env.get("PYTHONPATH", "")]).rstrip(os.pathsep)
    code = ("import numpy as np\nfrom quadlaw import _jit\n@_jit.njit_borrow\ndef f(a):\n    return a[0] + 1.0\n"
            "print(_jit.CACHE, _jit.CACHE_DIR, f(np.ones(2)))")
    p = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=120)
    assert p.returncode == 0, p.stderr
    assert p.stdout.split() == ["False", "None", "2.0"]
    lines = p.stderr.splitlines()
    assert len(lines) == 1 and "group or others may write to it" in lines[0], p.stderr
