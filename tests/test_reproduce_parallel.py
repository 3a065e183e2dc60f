"""The reproduction's second process (the setup-as-built section's variants, the scan over E):
the same comparison as in this one, its partial results in order, what it raises raised here,
nothing left running when this one stops, and the same report as from one process."""

from __future__ import annotations

import json
import math
from collections.abc import Callable
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from airwayfsi.reproduce import _start, _start_setup, reproduce
from airwayfsi.reproduce.runs import QUICK
from airwayfsi.reproduce.setup import setup_job

ARGS = ({"mesh": dict(QUICK.mesh)}, (1.0, 5.0, 20.0), False, False)


def test_the_second_process_gives_the_same_comparison() -> None:
    here = setup_job(*ARGS)
    job = _start_setup(ARGS)
    if job is None:
        pytest.skip("no second process on this machine (one CPU)")
    there = job.result()
    assert here.error == there.error == "" and here.result is not None
    assert there.result is not None
    assert [m for _, m in there.messages] == [m for _, m in here.messages]
    for a, b in zip(here.result.variants, there.result.variants, strict=True):
        assert a.label == b.label and a.outcomes == b.outcomes
        np.testing.assert_allclose(b.narrowing, a.narrowing, rtol=1e-12)
    assert there.result.effective_modulus_Pa == pytest.approx(here.result.effective_modulus_Pa,
                                                             rel=1e-12)


def test_what_the_second_process_raises_is_raised_here() -> None:
    job = _start_setup(({}, (1.0, 2.0), False, False))  # 5 Pa, the matching Δp, is missing
    if job is None:
        pytest.skip("no second process on this machine (one CPU)")
    with pytest.raises(ValueError, match="match_Pa = 5 Pa must be one of the pressure drops"):
        job.result()


def test_stopping_ends_the_second_process() -> None:
    job = _start_setup(({}, (1.0, 5.0, 600.0), True, True))  # the 3D tube: many seconds
    if job is None:
        pytest.skip("no second process on this machine (one CPU)")
    job.stop()
    assert not job._proc.is_alive() and job._proc.exitcode is not None


def _parts_then(n: int, fail: bool, emit: Callable[[object], None]) -> str:
    for i in range(n):
        emit(i)
    if fail:
        raise ValueError("after the parts")
    return "end"


def test_parts_arrive_in_order_before_the_result() -> None:
    """The second process's partial results (what the setup section's variants use) arrive
    in order while it goes on; the result comes after them, and ``result()`` skips the parts
    not asked for; an error after the parts is raised here."""
    job = _start(_parts_then, (3, False), parts=True)
    if job is None:
        pytest.skip("no second process on this machine (one CPU)")
    assert [job.part(), job.part()] == [0, 1]
    assert job.result() == "end"  # part 2 skipped
    assert job.part() is None
    job = _start(_parts_then, (1, True), parts=True)
    assert job is not None
    assert job.part() == 0
    with pytest.raises(ValueError, match="after the parts"):
        job.result()
    job = _start(_parts_then, (0, False), parts=True)
    assert job is not None
    assert job.part() is None and job.result() == "end"  # no part: the result


def _numbers(tree: object, path: str = "") -> dict[str, float]:
    """Every number of a JSON tree by its path."""
    out: dict[str, float] = {}
    if isinstance(tree, dict):
        for k, v in tree.items():
            out.update(_numbers(v, f"{path}/{k}"))
    elif isinstance(tree, list):
        for i, v in enumerate(tree):
            out.update(_numbers(v, f"{path}[{i}]"))
    elif isinstance(tree, (int, float)) and not isinstance(tree, bool):
        out[path] = float(tree)
    return out


@pytest.mark.slow
def test_one_process_and_two_write_the_same_report(tmp_path: Path) -> None:
    """The quick reproduction in one process and in two (the setup section's variants and
    the scan over E in the second, the rest of the setup section and the figures here): the
    same figures and CSV files, the same report sections, and numbers.json to 1e-9 relative
    (the two processes' BLAS on one thread against two here: round-off; measured ≤ 2e-14
    on the full run) but for the run time."""
    one = tmp_path / "one"
    two = tmp_path / "two"
    reproduce(one, replace(QUICK, parallel=False))
    reproduce(two, QUICK)
    files = sorted(p.relative_to(one) for p in one.rglob("*") if p.is_file())
    assert files == sorted(p.relative_to(two) for p in two.rglob("*") if p.is_file())
    heads = [[ln for ln in (d / "report.md").read_text().splitlines() if ln.startswith("#")]
             for d in (one, two)]
    assert heads[0] == heads[1]
    a = _numbers(json.loads((one / "numbers.json").read_text()))
    b = _numbers(json.loads((two / "numbers.json").read_text()))
    assert a.keys() == b.keys()
    for k in a:
        if math.isnan(a[k]):
            assert math.isnan(b[k]), k
        else:
            assert b[k] == pytest.approx(a[k], rel=1e-9, abs=1e-300), k
