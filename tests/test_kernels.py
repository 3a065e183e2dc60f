"""The numba kernels compiled ahead of use (``airwayfsi compile``, run by ``make
install``): a later process loads them from the cache instead of compiling them."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

from typer.testing import CliRunner

from airwayfsi.cli import app
from airwayfsi.kernels import KERNELS, compile_kernels

CHILD = """
import json
from airwayfsi.kernels import compile_kernels
print(json.dumps([k.__dict__ for k in compile_kernels()]))
"""


def _child(cache: Path) -> list[dict[str, object]]:
    import json

    env = dict(os.environ, NUMBA_CACHE_DIR=str(cache))
    out = subprocess.run([sys.executable, "-c", CHILD], env=env, check=True,
                         capture_output=True, text=True).stdout
    return list(json.loads(out.splitlines()[-1]))


def test_compiled_once_then_loaded_from_the_cache(tmp_path: Path) -> None:
    first = _child(tmp_path / "numba")
    second = _child(tmp_path / "numba")
    names = [f"{m}.{a}" for m, a in KERNELS]
    assert [k["name"] for k in first] == names == [k["name"] for k in second]
    assert not any(k["from_cache"] for k in first)  # an empty cache: compiled
    assert all(k["from_cache"] for k in second)  # the next process loads them
    for k in first + second:
        assert str(k["cache_path"]).startswith(str(tmp_path / "numba"))


def test_cli_compile_names_each_kernel_and_its_cache() -> None:
    r = CliRunner().invoke(app, ["compile"])
    assert r.exit_code == 0, r.output
    status = {k.name: k for k in compile_kernels()}
    for name, k in status.items():
        line = next(ln for ln in r.output.splitlines() if ln.startswith(name + ":"))
        assert ("cached in " + k.cache_path) in line if k.cache_path else "not cached" in line
