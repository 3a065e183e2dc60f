"""The README cannot drift: every command and Python block runs, every number is recomputed.

* every ```bash and ```python block of README.md runs, in order, in one scratch folder (as a new
  user would run them, one after the other) and must exit with status 0; ``make run`` and
  ``make test`` are the quick start, which CI itself runs (``.ci/run``), so here they are
  checked to exist, not run (running ``make test`` inside ``make test`` would recurse);
* ``docs/readme_numbers.py --check`` recomputes every number tagged in the README;
* the example profiles ``airwayfsi init channel|walls`` ships are what their generator writes.
"""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from airwayfsi.io.inputs import EXAMPLE_PROFILES, _example_profile_text, example_profile

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"
BLOCK = re.compile(r"```(bash|python)\n(.*?)```", re.S)
MAKE_TARGETS = {"make run", "make test"}


def blocks() -> list[tuple[str, str]]:
    """``(language, code)`` of every fenced bash or python block, in order."""
    return [(m.group(1), m.group(2)) for m in BLOCK.finditer(README.read_text("utf-8"))]


def commands(code: str) -> list[str]:
    """The shell commands of a bash block: continuation lines joined, comments dropped."""
    out, current = [], ""
    for raw in code.splitlines():
        line = raw.rstrip()
        if line.endswith("\\"):
            current += line[:-1] + " "
            continue
        current += line
        cmd = current.split("  #")[0].strip()
        current = ""
        if cmd and not cmd.startswith("#"):
            out.append(cmd)
    return out


def test_readme_has_the_two_command_quick_start() -> None:
    first = commands(blocks()[0][1])
    assert first == ["make run", "make test"]
    makefile = (ROOT / "Makefile").read_text()
    assert re.search(r"^run: ", makefile, re.M) and re.search(r"^test: ", makefile, re.M)
    assert "make test" in (ROOT / ".ci" / "run").read_text()


@pytest.mark.slow
def test_every_readme_block_runs(tmp_path: Path) -> None:
    env = {**os.environ, "PATH": f"{Path(sys.executable).parent}{os.pathsep}{os.environ['PATH']}",
           "MPLBACKEND": "Agg"}
    ran = 0
    for lang, code in blocks():
        if lang == "python":
            r = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, env=env,
                               capture_output=True, text=True, timeout=900)
            assert r.returncode == 0, f"README python block failed:\n{code}\n{r.stderr}"
            ran += 1
            continue
        for cmd in commands(code):
            if cmd in MAKE_TARGETS:  # the quick start: see the test above
                continue
            r = subprocess.run(cmd, shell=True, executable="/bin/bash", cwd=tmp_path, env=env,
                               capture_output=True, text=True, timeout=900)
            assert r.returncode == 0, f"README command failed: {cmd}\n{r.stdout}\n{r.stderr}"
            ran += 1
    assert ran >= 15
    for promised in ("out/run/summary.json", "out/sweep/curve.csv", "out/fluid-ns/profile.csv",
                     "out/palate/velum.png", "out/study/study.csv",
                     "results/reproduction/report.html"):
        assert (tmp_path / promised).is_file(), promised


@pytest.mark.slow
def test_readme_numbers_are_computed() -> None:
    r = subprocess.run([sys.executable, str(ROOT / "docs" / "readme_numbers.py"), "--check"],
                       capture_output=True, text=True, timeout=1800)
    assert r.returncode == 0, ("stale README numbers (rewrite them with "
                               f"`python docs/readme_numbers.py --write`):\n{r.stdout}{r.stderr}")


def test_every_tagged_number_has_a_value() -> None:
    text = README.read_text("utf-8")
    tags = re.findall(r"<!--num:([A-Za-z0-9_]+)-->(.*?)<!--/num-->", text)
    assert len(tags) >= 30
    assert all(value.strip() for _, value in tags)
    assert text.count("<!--num:") == len(tags)  # no unclosed tag


@pytest.mark.parametrize("kind", sorted(EXAMPLE_PROFILES))
def test_shipped_example_profiles_match_their_generator(kind: str) -> None:
    """The same header and rows, each value to 1e-14 relative (the generator's ``exp``
    differs in the last digit between NumPy builds)."""
    def split(text: str) -> tuple[list[str], np.ndarray]:
        lines = text.splitlines()
        head = [ln for ln in lines if ln.startswith("#") or ln[:1].isalpha()]
        rows = [[float(v) for v in ln.split(",")] for ln in lines if ln not in head]
        return head, np.array(rows)

    head, rows = split(example_profile(kind))
    head_gen, rows_gen = split(_example_profile_text(kind))
    assert head == head_gen
    assert rows.shape == rows_gen.shape and rows.shape[0] == 301
    np.testing.assert_allclose(rows, rows_gen, rtol=1e-14, atol=0)
