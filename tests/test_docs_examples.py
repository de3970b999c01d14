"""Every ```python block of docs/ runs.

The blocks of one page run in order, as one script (a page builds on its earlier blocks, as a
reader does), each page in its own namespace and its own fresh working directory. All pages
run in one subprocess, so quadlaw is imported once. A block that is intentionally not
runnable is preceded by a line ``<!-- not run: why -->``; keep those rare.
"""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
from pathlib import Path

DOCS = Path(__file__).resolve().parents[1] / "docs"
FENCE = re.compile(r"^```python[^\n]*\n(.*?)^```", re.S | re.M)
SKIP = re.compile(r"<!--\s*not run:[^>]*-->\s*$")

RUNNER = r'''
import json, os, sys, traceback
import matplotlib
matplotlib.use("Agg")
pages = json.load(open(sys.argv[1]))
failed = []
for k, (name, source) in enumerate(pages):
    work = os.path.join(sys.argv[2], f"page{k}")
    os.makedirs(work)
    os.chdir(work)
    try:
        exec(compile(source, f"docs/{name}", "exec"), {"__name__": "__main__"})
    except BaseException:
        failed.append(name)
        print(f"FAILED docs/{name}:\n{traceback.format_exc()}", file=sys.stderr)
print(json.dumps(failed))
'''


def blocks(page: Path) -> list[str]:
    """The runnable python blocks of one page, in order."""
    text = page.read_text()
    out = []
    for m in FENCE.finditer(text):
        before = text[: m.start()].rstrip("\n").rsplit("\n", 1)[-1]
        if not SKIP.search(before):
            out.append(m.group(1))
    return out


def test_the_extractor_sees_the_marker(tmp_path):
    page = tmp_path / "p.md"
    page.write_text("x\n```python\na = 1\n```\n<!-- not run: needs a file -->\n```python\nimport nothing\n```\n")
    assert blocks(page) == ["a = 1\n"]


def test_every_docs_example_runs(tmp_path):
    pages = [(p.relative_to(DOCS).as_posix(), "\n\n".join(blocks(p))) for p in sorted(DOCS.rglob("*.md")) if blocks(p)]
    assert len(pages) >= 8  # getting started, controllers, simulator, extending, gym, report, studies
    (tmp_path / "pages.json").write_text(json.dumps(pages))
    (tmp_path / "runner.py").write_text(RUNNER)
    (tmp_path / "work").mkdir()
    proc = subprocess.run(
        [sys.executable, str(tmp_path / "runner.py"), str(tmp_path / "pages.json"), str(tmp_path / "work")],
        env={**os.environ, "MPLBACKEND": "Agg"}, capture_output=True, text=True, timeout=600,
    )
    assert proc.returncode == 0, proc.stderr[-4000:]
    failed = json.loads(proc.stdout.strip().splitlines()[-1])
    assert failed == [], proc.stderr[-6000:]
